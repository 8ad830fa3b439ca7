"""A resting piece whose fit reads below the measured table is planned as resting on it (`grounded`): fault seed
101235's V, dropped beside the fixture, was fitted 5 deg tilted with its lowest cube 3.4 mm low, and the planned
pick put a finger 1.3 mm into the fixture's top (14 contacts in three blocked descents)."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.base import cell_of
from skills.nodes.cell import Cell
from skills.nodes.flip_plan import FlipScene, pick_is_clear
from skills.nodes.geometry import GROUND_TOLERANCE, RestingGrid, grounded, plan_transfers, resting_grid
from skills.nodes.steps import at_height, joint_goal
from trees.engine import Status
from trees.wiring import build_run
from world_model.state import PieceEstimate, PieceLocation, PlacementChoice

MISSION = Path(__file__).parents[1] / "missions" / "place_one.yaml"
S = 0.025


@given(st.floats(-0.02, 0.02), st.floats(-0.01, 0.01), st.floats(-np.pi, np.pi))
def test_a_grounded_grid_never_reads_below_the_table_and_keeps_its_shape(bottom, table_z, yaw):
    grid = RestingGrid(yaw, np.array([0.4, 0.1, bottom + S / 2]), ((0, 0, 0), (1, 0, 0), (0, 1, 1)), S)
    out = grounded(grid, table_z)
    assert float(out.origin[2]) - S / 2 >= table_z - GROUND_TOLERANCE - 1e-12
    assert out.cells == grid.cells and out.yaw == grid.yaw and out.cube_size == grid.cube_size
    assert np.array_equal(out.origin[:2], grid.origin[:2])
    if bottom >= table_z - GROUND_TOLERANCE:
        assert out is grid  # within the scatter of the fits the piece's own reading stands
    else:
        assert float(out.origin[2]) - S / 2 == pytest.approx(table_z)
    assert grounded(grid, None) is grid


def _v_beside_the_fixture(low: float, tilt: float) -> np.ndarray:
    """101235's V lying flat in the assembly corner, its run along x 6 mm from the fixture's x wall, as fitted:
    the whole piece `low` m too low and turned `tilt` rad about its y-run."""
    corner = np.array([0.4684, 0.0090, S / 2])
    cubes = corner + S * np.array([[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    cubes[:, 2] += (cubes[:, 0] - corner[0]) * np.sin(tilt) - low
    return cubes


def _planned_pick(v: np.ndarray):
    run = build_run(MISSION)
    node = next(n for n in run.mission.tree if type(n).__name__ == "PlanGrasp")
    world = run.world
    world.pieces.estimates = {"V": PieceEstimate("V", v, np.eye(6) * 1e-6, 0.0, PieceLocation.ON_TABLE, S)}
    world.map.table_z = 0.0  # as the other pieces measured it
    world.plan.placement = PlacementChoice("V", ((0, 0, 0), (1, 0, 0), (0, 1, 0)), "exact")
    assert node.execute() is Status.SUCCESS
    return cell_of(node), world.plan.grasp


@pytest.mark.parametrize("low, tilt", [(0.0034, 0.0), (0.0018, -0.07)])
def test_a_pick_of_a_piece_fitted_low_keeps_the_fingers_off_the_real_fixture(low, tilt):
    cell, grasp = _planned_pick(_v_beside_the_fixture(low, tilt))
    # The fit's error is not the table's: the pads come down at the height of a piece resting on the table.
    assert grasp.pick_tcp[2, 3] == pytest.approx(_planned_pick(_v_beside_the_fixture(0.0, 0.0))[1].pick_tcp[2, 3],
                                                 abs=1.5e-3)
    half_open = grasp.width / 2 + cell.motion.finger_clearance
    assert pick_is_clear(cell, grasp.pick_tcp, grasp.pick_joints, half_open, FlipScene({}, np.zeros((0, 3)), 0.0))


def _x_run_pick_is_clear(grid: RestingGrid, cell) -> bool:
    """Whether the open gripper at the transfer that closes across the x-run (a finger between the piece and the
    fixture's x wall, the pick 101235 took) keeps clear of the fixture on the real table (z = 0)."""
    transfers = [t for t in plan_transfers(grid, ((0, 0, 0), (1, 0, 0), (0, 1, 0)), frozenset(), cell.layout)
                 if abs(t.pick_tcp[0, 0]) > 0.99]
    assert transfers
    pick = transfers[0].pick_tcp
    q_above, _ = joint_goal(cell, at_height(pick, 0.15), np.deg2rad([0.0, 0.0, 90.0, 0.0, 90.0, 0.0]))
    half_open = transfers[0].width / 2 + cell.motion.finger_clearance
    return pick_is_clear(cell, pick, q_above, half_open, FlipScene({}, np.zeros((0, 3)), 0.0))


def test_the_pick_beside_the_fixture_touches_it_as_fitted_and_clears_it_grounded():
    cell = Cell(arm=None, gripper=None, camera=None, observer=None)
    fitted = resting_grid(_v_beside_the_fixture(0.0034, 0.0), S, 0.0)
    assert not _x_run_pick_is_clear(fitted, cell)
    assert _x_run_pick_is_clear(grounded(fitted, 0.0), cell)
