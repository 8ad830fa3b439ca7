"""The grasp runs at a target leave the RG2 housing clear of the pieces already placed, checked against the fcl
collision scene (an independent model of the gripper), and PlanGrasp's whole-transfer check finds the housing
coming down on a placed piece."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from skills.nodes.geometry import _FIXTURE, assembly_point, grasp_runs, top_down_pose
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.figure import CUBE
from world_model.puzzle.solver import first_solution
from world_model.robot.collision_scene import CollisionScene
from world_model.robot.kinematics import M0609Kinematics

S = DEFAULT_LAYOUT.cube_size


@lru_cache(maxsize=1)
def _scene() -> CollisionScene:
    return CollisionScene(M0609Kinematics(), DEFAULT_LAYOUT)


@lru_cache(maxsize=1)
def _solution():
    return first_solution(CUBE.cells)


def _release_contacts(target, placed_cells, run) -> list:
    """fcl contacts of the closed gripper holding the piece at its seat (the release pose)."""
    scene = _scene()
    kin = scene.kin
    cubes = [assembly_point(DEFAULT_LAYOUT, c) for c in placed_cells]
    scene.set_cell_contents({}, cubes)
    centre = assembly_point(DEFAULT_LAYOUT, run.centre) + [0.0, 0.0, run.lift]
    tcp = top_down_pose(centre, 0.0 if run.axis == 0 else math.pi / 2)
    held = np.array([assembly_point(DEFAULT_LAYOUT, c) for c in target]) - centre
    scene.set_held(held @ tcp[:3, :3])
    # The home branch (shoulder in front, elbow up, wrist not flipped), the one the cell works in.
    solutions = kin.ik(tcp, reference_q=np.deg2rad([0.0, 0.0, 90.0, 0.0, 90.0, 0.0]), branches=(2,))
    assert solutions
    return scene.inspect(solutions[0].q, run.width / 2)[0]


def test_a_tall_neighbour_beside_the_run_blocks_the_housing():
    # A flat 2-cube run on the floor; a three-high column right beside the run (across the closing axis): the
    # housing's underside is 55 mm above the TCP (67.5 mm over the floor) and the column reaches 75 mm.
    target = ((0, 0, 0), (1, 0, 0))
    column = frozenset({(0, 1, 0), (0, 1, 1), (0, 1, 2)})
    along_x = [r for r in grasp_runs(target, S, column) if r.axis == 0]
    assert along_x == []
    low_column = frozenset({(0, 1, 0), (0, 1, 1)})  # 50 mm: the housing passes over it
    assert [r for r in grasp_runs(target, S, low_column) if r.axis == 0]
    # The same column two cells across is outside the housing's 36 mm depth.
    far = frozenset({(0, 2, 0), (0, 2, 1), (0, 2, 2)})
    assert [r for r in grasp_runs(target, S, far) if r.axis == 0]


@given(st.permutations(range(7)), st.integers(0, 6))
def test_every_run_at_the_target_leaves_the_gripper_clear_of_the_assembly(order, k):
    solution = _solution()
    placed = [solution[i] for i in order[:k]]
    target = solution[order[k]].cells
    placed_cells = frozenset(c for p in placed for c in p.cells)
    # Only states a straight-down insertion can reach: nothing placed above a target cell.
    assume(not any((x, y, z2) in placed_cells for x, y, z in target for z2 in range(z + 1, 3)))
    for run in grasp_runs(target, S, placed_cells, _FIXTURE):
        hits = [c for c in _release_contacts(target, placed_cells, run) if c.other.startswith("assembly")]
        assert hits == [], (target, sorted(placed_cells), run)


def _transfer(column: bool):
    from skills.nodes.cell import Cell
    from skills.nodes.flip_plan import FlipScene
    from skills.nodes.transfer_check import TransferMotion, check_transfer

    cell = Cell(arm=None, gripper=None, camera=None, observer=None)
    kin = cell.kin()
    home = np.deg2rad([0.0, 0.0, 90.0, 0.0, 90.0, 0.0])
    piece = np.array([[0.30, 0.30, S / 2], [0.30 + S, 0.30, S / 2]])  # a flat 2-cube run on the table
    pick = top_down_pose(piece.mean(axis=0), 0.0)
    seat = np.array([assembly_point(DEFAULT_LAYOUT, c) for c in ((1, 1, 0), (2, 1, 0))])
    release = top_down_pose(seat.mean(axis=0) + [0.0, 0.0, 0.002], 0.0)
    high = 0.16

    def above(pose):
        out = pose.copy()
        out[2, 3] = high
        return out

    q_pick = kin.ik(above(pick), reference_q=home, branches=(2,))[0].q
    q_place = kin.ik(above(release), reference_q=q_pick, branches=(2,))[0].q
    cubes = [assembly_point(DEFAULT_LAYOUT, (1, 2, z)) for z in range(3)] if column else []
    motion = TransferMotion(home, q_pick, pick, q_place, release, S + 0.012, S, (piece - pick[:3, 3]) @ pick[:3, :3],
                            seat, high)
    return check_transfer(cell, motion, FlipScene({}, np.array(cubes).reshape(-1, 3), 0.0))


def test_the_transfer_check_finds_the_housing_on_a_placed_column():
    assert _transfer(column=False).free
    found = _transfer(column=True)
    assert not found.free
    assert found.phase == "lower" and "rg2_body" in found.contact
