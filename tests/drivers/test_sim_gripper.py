"""The simulated RG2: open, grip with the paper's force law, width, force and object detection."""

import numpy as np
import pytest

from drivers.interfaces import MotionStatus
from world_model.robot.tooling import FORCE_LAW, RG2


def test_force_law_matches_the_paper():
    assert FORCE_LAW.command(0.0) == pytest.approx(12.5)
    assert FORCE_LAW.command(15.0) == pytest.approx(5.0)
    assert FORCE_LAW.command(-100.0) == pytest.approx(20.0)  # capped at 20 N


def test_open_reaches_the_full_stroke_and_reports_done(sim, run_until):
    sim.gripper.open(0.04)
    assert sim.gripper.status() == MotionStatus.MOVING
    assert run_until(sim, lambda: sim.gripper.status() == MotionStatus.DONE, 2.0)
    assert sim.gripper.width() == pytest.approx(0.04, abs=5e-4)
    sim.gripper.open()
    run_until(sim, lambda: sim.gripper.status() == MotionStatus.DONE, 2.0)
    assert sim.gripper.width() == pytest.approx(RG2.stroke_max, abs=5e-4)
    assert not sim.gripper.object_detected()


def test_grip_on_nothing_closes_to_the_target_and_detects_no_object(sim, run_until):
    sim.gripper.grip(0.02, 15.0)
    assert run_until(sim, lambda: sim.gripper.status() == MotionStatus.DONE, 3.0)
    assert sim.gripper.width() == pytest.approx(0.02, abs=1e-3)
    assert sim.gripper.force() == pytest.approx(0.0, abs=1e-6)
    assert not sim.gripper.object_detected()


def test_grip_on_a_piece_holds_it_by_friction_with_the_law_force(bench):
    from drivers.sim import make_sim

    backend = make_sim(seed=2, randomize=False)
    harness = bench.Harness(backend)
    holding, _ = harness.pick("V")
    gt = backend.ground_truth()
    assert holding and backend.gripper.object_detected()
    assert gt.held_pieces == ("V",)
    # The paper's law settles where F = F_base + Kp (F_target - F): (5 + 0.5 * 15) / 1.5 = 8.33 N.
    assert backend.gripper.force() == pytest.approx(25.0 / 3.0, rel=0.03)
    run_len = backend.gripper.width()
    assert run_len == pytest.approx(gt.domain.pieces["V"].cube_size * np.round(run_len / 0.025), abs=1.5e-3)
    # Lifted off the table: the piece hangs in the fingers, above the table.
    assert gt.piece_poses["V"][2, 3] > gt.table_z + 0.05
    backend.gripper.open()
    harness.wait(lambda: backend.ground_truth().piece_speeds["V"] < 1e-3
                 and backend.clock.now() > gt.time + 0.5, 3.0)
    assert backend.ground_truth().held_pieces == ()
    assert backend.ground_truth().piece_poses["V"][2, 3] < gt.table_z + 0.05  # it fell back down
    backend.close()


def test_the_benchmark_harness_places_a_piece_at_its_target(bench):
    from drivers.sim import make_sim

    backend = make_sim(seed=4)
    harness = bench.Harness(backend)
    target = bench.episode_targets(backend.ground_truth(), np.random.default_rng(0))["T"]
    holding, in_tool = harness.pick("T")
    assert holding
    harness.place("T", target, in_tool)
    assert harness.placed_within_tolerance("T", target)
    assert backend.ground_truth().held_pieces == ()
    backend.close()


def test_a_firm_grip_reads_as_holding_on_every_tick(bench):
    # Seed 5016's V (50 mm grip, randomised cell): with a 2 mm/s "stopped" threshold the force law's own
    # corrections made 10 of 235 held ticks read as empty, and a trial's settle step failed on one of them.
    from drivers.sim import make_sim

    backend = make_sim(seed=5016)
    harness = bench.Harness(backend)
    gt = backend.ground_truth()
    grasp = bench.plan_top_grasp("V", gt.piece_poses["V"], gt.domain.pieces["V"].cube_size,
                                 bench.other_cubes(gt, "V"))
    backend.gripper.open(grasp.width + 2 * bench.FINGER_CLEARANCE)
    assert harness.move_to(harness.at_travel_height(grasp.tcp))
    down = backend.arm.tcp_pose()
    down[2, 3] = grasp.tcp[2, 3]
    assert harness.line_to(down)
    backend.gripper.grip(grasp.width - 0.015, 15.0)
    harness.wait(lambda: backend.gripper.status() is MotionStatus.DONE, 1.0)
    readings = []
    for _ in range(150):
        backend.step(0.01)
        readings.append(("V" in backend.ground_truth().held_pieces, backend.gripper.object_detected()))
    backend.arm.move_line([harness.at_travel_height(down)], 0.2)
    while backend.arm.status() is MotionStatus.MOVING:
        backend.step(0.01)
        readings.append(("V" in backend.ground_truth().held_pieces, backend.gripper.object_detected()))
    assert all(held for held, _ in readings)
    assert all(detected for _, detected in readings)
    # Released, the fingers close on nothing: no object.
    backend.gripper.open()
    harness.wait(lambda: backend.gripper.status() is MotionStatus.DONE, 1.0)
    backend.gripper.grip(0.01, 15.0)
    harness.wait(lambda: backend.gripper.status() is MotionStatus.DONE, 2.0)
    assert not backend.gripper.object_detected()
    backend.close()
