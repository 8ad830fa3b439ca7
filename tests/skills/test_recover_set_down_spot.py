"""Recover sets a held piece down only where the open gripper keeps clear of the other pieces: the staging spot
farthest from every cube put the housing onto a T standing 86 mm away (seed 91251)."""

from pathlib import Path

import numpy as np
import pytest

from skills.nodes.base import cell_of
from trees.wiring import build_run
from world_model.state import PieceEstimate, PieceLocation

MISSION = Path(__file__).parents[1] / "missions" / "place_one.yaml"


@pytest.fixture(scope="module")
def recover_beside_a_tower():
    run = build_run(MISSION)
    node = next(n for n in run.mission.tree if type(n).__name__ == "Recover")
    cell = cell_of(node)
    layout = cell.layout
    cx, cy = layout.staging.center
    s = layout.cube_size
    tower = np.array([[cx, cy, layout.table_height + s / 2 + k * s] for k in range(3)])  # a piece standing tall
    run.world.pieces.estimates["T"] = PieceEstimate("T", tower, np.eye(6) * 1e-6, 0.0, PieceLocation.ON_TABLE, s)
    return node, cell, (cx, cy)


def _release(node, cell, spots):
    layout, m = cell.layout, cell.motion
    release_z = layout.table_height + layout.cube_size / 2 + m.release_clearance
    high = layout.table_height + m.transport_height
    pose, _ = node._clear_set_down(cell, spots, None, release_z, 0.0, high, 0.02, layout.table_height)
    return float(pose[0, 3]), float(pose[1, 3])


def test_a_spot_where_the_housing_meets_a_standing_piece_is_passed_over(recover_beside_a_tower):
    node, cell, (cx, cy) = recover_beside_a_tower
    near, far = (cx + 0.06, cy), (cx + 0.12, cy)
    assert _release(node, cell, [near, far]) == pytest.approx(far)
    assert _release(node, cell, [far, near]) == pytest.approx(far)


def test_with_no_clear_spot_the_first_is_taken(recover_beside_a_tower):
    node, cell, (cx, cy) = recover_beside_a_tower
    assert _release(node, cell, [(cx + 0.06, cy), (cx + 0.05, cy)]) == pytest.approx((cx + 0.06, cy))
