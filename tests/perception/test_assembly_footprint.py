"""A piece knocked or slipped into the assembly's footprint (beside the built part, not on top of it) is found:
the camera observer leaves out only the fixture and the placed pieces' planned cubes, not the whole footprint.
Rendered by the simulator (its fixture, noise and randomisation); ground truth only sets the scene up and scores."""

import numpy as np
import pytest
from sim_harness import SimCell, orbit_poses

from skills.nodes.cell import View
from skills.nodes.geometry import assembly_point
from skills.nodes.observers import CameraObserver, planned_pose
from skills.perception.piece_models import piece_model
from skills.perception.rigid import make_transform
from world_model.cell_layout import DEFAULT_LAYOUT

PLACED = {"L": ((0, 0, 0), (0, 1, 0), (0, 2, 0), (1, 2, 0)), "V": ((0, 1, 1), (0, 2, 1), (1, 2, 1))}
LOOSE = "Z"


class _Frame:
    def __init__(self, view):
        self.depth, self.rgb = view.depth, view.rgb


@pytest.fixture(scope="module")
def scene():
    """L and V (on L) placed in their planned cells; Z lying flat in the free cells of the footprint beside
    them, 3 mm off those cells and yawed 2 deg; views of the assembly from above and two sides."""
    sim = SimCell.create(seed=21)
    truth = sim.sim.ground_truth()
    layout, table_z = DEFAULT_LAYOUT, truth.table_z
    centres = {}
    for letter, cells in {**PLACED, LOOSE: ((1, 0, 0), (1, 1, 0), (2, 1, 0), (2, 2, 0))}.items():
        size = truth.domain.pieces[letter].cube_size
        model = piece_model(letter)
        targets = np.array([assembly_point(layout, c, table_z) for c in cells])
        pose = planned_pose(model.cell_centers() * size / model.cube_size, targets)
        assert pose is not None, letter
        if letter == LOOSE:
            yaw = np.radians(2.0)
            turn = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
            pose = make_transform(turn @ pose[:3, :3], pose[:3, 3] + [0.003, 0.0, 0.0003])
        else:
            pose[2, 3] += 0.0003
        sim.set_piece_pose(letter, pose)
        centres[letter] = (pose[:3, :3] @ (model.cell_centers() * size / model.cube_size).T + pose[:3, 3:4]).T
    centre = np.array([*layout.cell_center((1, 1, 0))[:2], table_z])
    mounting = sim.true_mounting()
    views = sim.views(orbit_poses(centre, 3, 0.5, 30.0, azimuths=(200.0, 260.0)), mounting)
    placed = np.concatenate([[assembly_point(layout, c, table_z) for c in PLACED[k]] for k in PLACED])
    yield [View(_Frame(v), v.camera_to_base, v.intrinsics) for v in views], centres, placed
    sim.close()


def test_a_piece_beside_the_built_part_inside_the_footprint_is_found(scene):
    views, centres, placed = scene
    assert len(views) == 3
    letters = tuple(k for k in "ABLPTVZ" if k not in PLACED)
    top = float(placed[:, 2].max()) + DEFAULT_LAYOUT.cube_size / 2
    found = {o.letter: o for o in CameraObserver(DEFAULT_LAYOUT).observe(views, letters, assembly_top=top,
                                                                          placed_centres=placed)}
    assert LOOSE in found
    got, true = found[LOOSE].cube_centres, centres[LOOSE]
    assert np.max(np.min(np.linalg.norm(true[:, None] - got[None], axis=2), axis=1)) < 0.003
    # Nothing of the placed pieces is taken for a piece still to place.
    footprint_low = np.array(DEFAULT_LAYOUT.assembly_origin[:2]) - 0.02
    inside = [k for k, o in found.items() if k != LOOSE and np.all(o.cube_centres[:, :2].mean(0) > footprint_low)
              and np.all(o.cube_centres[:, :2].mean(0) < footprint_low + 0.12)]
    assert inside == []


def test_the_search_above_the_assembly_alone_leaves_it_out(scene):
    # The previous masking (the footprint's whole column below the assembly's top) cannot see it: the reason
    # for the placed pieces' geometry.
    views, _, placed = scene
    letters = tuple(k for k in "ABLPTVZ" if k not in PLACED)
    top = float(placed[:, 2].max()) + DEFAULT_LAYOUT.cube_size / 2
    found = {o.letter for o in CameraObserver(DEFAULT_LAYOUT).observe(views, letters, assembly_top=top)}
    assert LOOSE not in found
