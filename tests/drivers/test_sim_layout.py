"""Random initial layouts: stable resting poses in the staging area, apart, and physically at rest."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.sim import make_sim
from drivers.sim.layouts import MIN_CUBE_GAP, cube_centres, random_layout, stable_rotations
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import PIECE_LETTERS


def test_every_piece_has_stable_resting_orientations():
    counts = {letter: len(stable_rotations(letter)) for letter in PIECE_LETTERS}
    assert all(n > 0 for n in counts.values())
    # The flat V, T and P rest on any face; the Z standing on one end tips over (its centre of mass lies on
    # the edge of its single-cube support), so it has fewer.
    assert counts["V"] == 24 and counts["Z"] < 24


@settings(max_examples=20)
@given(st.integers(min_value=0, max_value=10_000))
def test_layouts_lie_in_the_staging_area_apart(seed):
    sizes = {k: 0.025 for k in PIECE_LETTERS}
    poses = random_layout(np.random.default_rng(seed), DEFAULT_LAYOUT.staging, sizes, 0.0)
    cubes = {k: cube_centres(k, pose, 0.025) for k, pose in poses.items()}
    for k, c in cubes.items():
        assert all(DEFAULT_LAYOUT.staging.contains(x, y) for x, y, _ in c)
        assert np.allclose(c[:, 2].min(), 0.0125, atol=1e-3)  # resting on the table
        for other, oc in cubes.items():
            if other != k:
                gap = np.min(np.linalg.norm(c[:, None, :2] - oc[None, :, :2], axis=2))
                assert gap >= 0.025 * np.sqrt(2) + MIN_CUBE_GAP - 1e-9


def test_initial_layout_is_at_rest_in_the_physics():
    sim = make_sim(seed=8)
    before = sim.ground_truth()
    for _ in range(100):
        sim.step(0.01)
    after = sim.ground_truth()
    for k in PIECE_LETTERS:
        assert np.linalg.norm(after.piece_poses[k][:3, 3] - before.piece_poses[k][:3, 3]) < 5e-4
        assert after.piece_speeds[k] < 1e-3
    sim.close()


def test_same_seed_same_layout():
    a, b = make_sim(seed=5).ground_truth(), make_sim(seed=5).ground_truth()
    c = make_sim(seed=6).ground_truth()
    assert all(np.array_equal(a.piece_poses[k], b.piece_poses[k]) for k in PIECE_LETTERS)
    assert not all(np.allclose(a.piece_poses[k], c.piece_poses[k]) for k in PIECE_LETTERS)
