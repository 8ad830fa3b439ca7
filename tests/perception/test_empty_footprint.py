"""Before the first placement the assembly's footprint is searched too (only the fixture walls are left out): a
piece mistaken for another and set down there is found again (trial seed 7004: V, read as B, lay in B's cells
and stayed unseen). Rendered by the simulator; ground truth only sets the scene up and scores."""

import numpy as np
import pytest
from sim_harness import SimCell, orbit_poses

from skills.nodes.cell import View
from skills.nodes.geometry import assembly_point
from skills.nodes.observers import CameraObserver, planned_pose
from skills.perception.piece_models import piece_model
from world_model.cell_layout import DEFAULT_LAYOUT

LOOSE, CELLS = "V", ((1, 1, 0), (2, 1, 0), (1, 2, 0))
NOTHING_PLACED = np.empty((0, 3))


class _Frame:
    def __init__(self, view):
        self.depth, self.rgb = view.depth, view.rgb


@pytest.fixture(scope="module")
def scene():
    """V lying flat in cells of the empty assembly, 2 mm off them; views of the assembly from above and two sides."""
    sim = SimCell.create(seed=33)
    truth = sim.sim.ground_truth()
    layout, table_z = DEFAULT_LAYOUT, truth.table_z
    size = truth.domain.pieces[LOOSE].cube_size
    model = piece_model(LOOSE)
    targets = np.array([assembly_point(layout, c, table_z) for c in CELLS])
    pose = planned_pose(model.cell_centers() * size / model.cube_size, targets)
    assert pose is not None
    pose[:3, 3] += [0.002, -0.002, 0.0003]
    sim.set_piece_pose(LOOSE, pose)
    true = (pose[:3, :3] @ (model.cell_centers() * size / model.cube_size).T + pose[:3, 3:4]).T
    centre = np.array([*layout.cell_center((1, 1, 0))[:2], table_z])
    views = sim.views(orbit_poses(centre, 3, 0.5, 30.0, azimuths=(200.0, 260.0)), sim.true_mounting())
    yield [View(_Frame(v), v.camera_to_base, v.intrinsics) for v in views], true
    sim.close()


def _inside_footprint(observation) -> bool:
    low = np.array(DEFAULT_LAYOUT.assembly_origin[:2]) - 0.02
    mean = observation.cube_centres[:, :2].mean(0)
    return bool(np.all(mean > low) and np.all(mean < low + 0.12))


def test_a_piece_in_the_empty_footprint_is_found_and_the_fixture_is_not_taken_for_a_piece(scene):
    views, true = scene
    found = CameraObserver(DEFAULT_LAYOUT).observe(views, tuple("ABLPTVZ"), placed_centres=NOTHING_PLACED)
    inside = [o for o in found if _inside_footprint(o)]
    assert [o.letter for o in inside] == [LOOSE]
    got = inside[0].cube_centres
    assert np.max(np.min(np.linalg.norm(true[:, None] - got[None], axis=2), axis=1)) < 0.003


def test_the_default_call_leaves_the_whole_footprint_out(scene):
    # The masking Perceive used before the first placement: the reason for passing no placed centres.
    views, _ = scene
    found = CameraObserver(DEFAULT_LAYOUT).observe(views, tuple("ABLPTVZ"))
    assert not any(_inside_footprint(o) for o in found)
