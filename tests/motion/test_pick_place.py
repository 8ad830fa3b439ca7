"""The pick-and-place planner end to end on a few hand-picked tasks over the real cell layout."""

import numpy as np
import pytest

from skills.motion.grasps import CUBE, rest_classes, stable_classes
from skills.motion.pick_place import (
    PickPlacePlanner,
    PickPlaceTask,
    PieceOnTable,
    cube_centers_in,
    piece_pose_at_target,
    piece_pose_on_table,
    plan_naive,
    target_rotations,
)
from skills.motion.regrasp import minimum_regrasps, target_classes
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.placements import placements
from world_model.robot.joint_limits import DEFAULT_LIMITS
from world_model.robot.kinematics import M0609Kinematics

CUBE_FIGURE = [(x, y, z) for x in range(3) for y in range(3) for z in range(3)]
HOME = np.deg2rad([0, 0, 90, 0, 90, 0])
PLANNER = PickPlacePlanner()


def _target_centres(placement):
    origin = np.asarray(DEFAULT_LAYOUT.assembly_origin)
    return np.array(sorted(tuple(origin + (np.asarray(c, float) + 0.5) * CUBE) for c in placement.cells))


def _final_centres(plan, letter):
    last = plan.transfers[-1]
    return np.array(sorted(tuple(c) for c in cube_centers_in(last.place_pose @ np.linalg.inv(last.tcp_in_piece),
                                                             letter)))


def test_piece_frames_put_cubes_on_the_table_and_into_the_target_cells():
    piece = PieceOnTable("L", rest_classes("L")[(0, 0, -1)][1], (0.25, 0.30), 0.7)
    cubes = cube_centers_in(piece_pose_on_table(piece), "L")
    assert cubes[:, 2].min() == pytest.approx(CUBE / 2)
    target = placements("L", CUBE_FIGURE)[40]
    for rotation in target_rotations("L", target.orientation):
        got = np.array(sorted(tuple(c) for c in cube_centers_in(piece_pose_at_target("L", rotation, target.anchor),
                                                                "L")))
        np.testing.assert_allclose(got, _target_centres(target), atol=1e-12)


def test_direct_task_plans_without_regrasp_and_lands_in_the_target_cells():
    target = placements("T", CUBE_FIGURE)[0]
    key = next(iter(target_classes("T", target.orientation) & set(stable_classes("T"))))
    piece = PieceOnTable("T", rest_classes("T")[key][2], (0.22, 0.27), 0.4)
    plan = PLANNER.plan(PickPlaceTask(piece, target, (), HOME))
    assert plan.ok, plan.reason
    assert plan.regrasps == 0 and len(plan.transfers) == 1
    np.testing.assert_allclose(_final_centres(plan, "T"), _target_centres(target), atol=1e-6)
    assert plan.segments[-1].trajectory.positions[-1] is not None
    for seg in plan.segments:
        assert seg.trajectory.velocity_ratio <= 1 + 1e-6 and seg.trajectory.acceleration_ratio <= 1 + 1e-6
        assert DEFAULT_LIMITS.within_soft(seg.trajectory.positions.min(axis=0), 1e-9)
        assert DEFAULT_LIMITS.within_soft(seg.trajectory.positions.max(axis=0), 1e-9)
    kin = M0609Kinematics()
    insert = plan.segments[4]  # straight down into the assembly: TCP x, y fixed, z decreasing
    tcp = np.array([kin.fk(q)[:3, 3] for q in insert.trajectory.positions])
    assert np.ptp(tcp[:, 0]) < 2e-3 and np.ptp(tcp[:, 1]) < 2e-3 and tcp[-1, 2] < tcp[0, 2] - 0.07


def test_regrasp_task_uses_the_graph_minimum():
    start_key = (0, 0, -1)
    target = next(p for p in placements("V", CUBE_FIGURE) if minimum_regrasps("V", start_key, p.orientation) == 1)
    piece = PieceOnTable("V", rest_classes("V")[start_key][0], (0.25, 0.28), 0.3)
    task = PickPlaceTask(piece, target, (), HOME)
    plan = PLANNER.plan(task)
    assert plan.ok, plan.reason
    assert plan.regrasps == minimum_regrasps("V", start_key, target.orientation) == 1
    assert len(plan.transfers) == 2 and not plan.transfers[0].insertion and plan.transfers[1].insertion
    assert any(d.action.value == "regrasp" for d in plan.decisions)
    np.testing.assert_allclose(_final_centres(plan, "V"), _target_centres(target), atol=1e-6)
    naive = plan_naive(task, M0609Kinematics())
    assert not naive.ok and "regrasp" in naive.reason


def test_target_resting_only_in_an_unstable_class_is_refused_with_a_reason():
    letter = "Z"
    unstable = [p for p in placements(letter, CUBE_FIGURE)
                if not target_classes(letter, p.orientation) & set(stable_classes(letter))]
    assert unstable
    piece = PieceOnTable(letter, rest_classes(letter)[stable_classes(letter)[0]][0], (0.25, 0.28))
    plan = PLANNER.plan(PickPlaceTask(piece, unstable[0], (), HOME))
    assert not plan.ok and plan.reason
