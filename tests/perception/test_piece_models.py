"""Piece models: symmetry groups, footprints consistent with the puzzle's orientations, outward normals."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from skills.perception.piece_models import all_piece_models, piece_model, symmetric_rotation_error
from world_model.puzzle.rotations import orientations

MODELS = all_piece_models()


def test_symmetry_group_sizes_match_orientation_counts():
    # |orbit| x |stabiliser| = 24 for every piece; orientation counts are 12, 24, 12, 12, 12, 12, 8.
    for letter, model in MODELS.items():
        assert len(model.symmetries) * len(orientations(model.cells)) == 24, letter
    assert {k: len(m.symmetries) for k, m in MODELS.items()} == {"V": 2, "L": 1, "T": 2, "Z": 2, "A": 2, "B": 2, "P": 3}


def test_footprints_put_cube_centres_on_their_orientation_cells():
    for model in MODELS.values():
        for footprint, cells in zip(model.footprints, orientations(model.cells), strict=True):
            t = footprint.model_in_lattice
            centres = model.cell_centers() @ t[:3, :3].T + t[:3, 3]
            assert sorted(map(tuple, np.floor(centres / model.cube_size + 1e-9).astype(int).tolist())) == list(cells)
            top = np.zeros_like(footprint.heights)
            for x, y, z in cells:
                top[x, y] = max(top[x, y], z + 1)
            np.testing.assert_array_equal(top, footprint.heights)


def _in_piece(model, points):
    centres = model.cell_centers()
    return np.any(np.all(np.abs(points[:, None] - centres[None]) < model.cube_size / 2, axis=2), axis=1)


def test_surface_normals_point_out_of_the_piece():
    for model in MODELS.values():
        step = 0.3 * model.cube_size * model.normals
        assert not _in_piece(model, model.surface + step).any()
        assert _in_piece(model, model.surface - step).all()


@given(st.sampled_from(list(MODELS)), st.integers(0, 2), st.integers(0, 2**31 - 1))
def test_orientation_error_is_zero_between_symmetric_equivalents(letter, which, seed):
    model = piece_model(letter)
    rotation = Rotation.random(random_state=seed).as_matrix()
    symmetry = model.symmetries[which % len(model.symmetries)]
    assert symmetric_rotation_error(model, rotation, rotation @ symmetry) < 1e-6
    small = Rotation.from_rotvec([0.0, 0.0, 0.05]).as_matrix()
    assert abs(symmetric_rotation_error(model, rotation, rotation @ small @ symmetry) - 0.05) < 1e-6
