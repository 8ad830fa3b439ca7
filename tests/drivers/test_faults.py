"""Every fault kind, injected through the wrappers into the simulated cell, and reported to observers."""

from dataclasses import dataclass

import numpy as np
import pytest

from drivers.faults import FaultInjector, FaultPlan, inject
from drivers.interfaces import DriverError, IKError, JointTrajectory, MotionStatus, OperatorStopError
from drivers.sim import make_sim
from world_model.failures import FaultEvent


class Recorder:
    """An observer that keeps every FaultEvent."""

    def __init__(self):
        self.events: list[FaultEvent] = []

    def on_fault(self, event: FaultEvent) -> None:
        self.events.append(event)


@pytest.fixture
def cell():
    backend = make_sim(seed=2, randomize=False)
    yield backend
    backend.close()


def faulty(backend, *entries):
    drivers = inject(backend, FaultPlan.of(*entries), seed=1)
    recorder = Recorder()
    drivers.injector.add_observer(recorder)
    return drivers, recorder


def _move(q0, dq, duration=1.0):
    return JointTrajectory(np.array([0.0, duration]), np.stack([q0, q0 + dq]))


def test_grasp_slip_during_transport_drops_the_piece(cell, bench):
    drivers, rec = faulty(cell, {"when": {"event": "transport", "delay": 0.3}, "fault": "grasp_slip"})
    harness = bench.Harness(cell, arm=drivers.arm, gripper=drivers.gripper)
    harness.pick("V")
    harness.wait(lambda: cell.ground_truth().piece_speeds["V"] < 1e-3, 1.0)
    gt = cell.ground_truth()
    assert "V" not in gt.held_pieces and not drivers.gripper.object_detected()
    assert gt.piece_poses["V"][2, 3] < gt.table_z + 0.05
    assert [(e.fault, e.target) for e in rec.events] == [("grasp_slip", "gripper")]
    assert rec.events[0].time > 0 and "loosened" in rec.events[0].detail


def test_failed_grasp_leaves_the_piece_on_the_table(cell, bench):
    drivers, rec = faulty(cell, {"when": "grip", "fault": "failed_grasp"})
    harness = bench.Harness(cell, arm=drivers.arm, gripper=drivers.gripper)
    before = cell.ground_truth().piece_poses["L"]
    holding, _ = harness.pick("L")
    assert not holding and cell.ground_truth().held_pieces == ()
    assert np.linalg.norm(cell.ground_truth().piece_poses["L"][:3, 3] - before[:3, 3]) < 2e-3
    assert [e.fault for e in rec.events] == ["failed_grasp"]


def test_camera_blackout_gives_empty_frames_for_its_duration(cell):
    drivers, rec = faulty(cell, {"when": 0.1, "fault": "camera_blackout", "params": {"duration": 0.5}})
    assert drivers.camera.capture().rgb.any()
    cell.step(0.2)
    dark = drivers.camera.capture()
    assert not dark.rgb.any() and not dark.depth.any() and dark.stamp == pytest.approx(0.2)
    cell.step(0.5)
    assert drivers.camera.capture().depth.any()
    assert [e.fault for e in rec.events] == ["camera_blackout"]
    assert rec.events[0].time == pytest.approx(0.2)  # fired on the first step past t = 0.1


@dataclass(frozen=True)
class Det:
    letter: str
    pose: np.ndarray


def _detections(kind):
    dets = [Det(k, np.eye(4)) for k in "VLT"]
    return dets if kind == "dataclass" else [{"letter": d.letter, "pose": d.pose} for d in dets]


@pytest.mark.parametrize("kind", ["dataclass", "dict"])
def test_missed_and_swapped_detections(cell, kind):
    drivers, rec = faulty(cell, {"when": {"event": "detect", "count": 1}, "fault": "missed_detection",
                                 "params": {"piece": "L"}},
                          {"when": {"event": "detect", "count": 2}, "fault": "swapped_detection",
                           "params": {"pieces": ["V", "T"]}})
    letter = (lambda d: d.letter) if kind == "dataclass" else (lambda d: d["letter"])
    assert [letter(d) for d in drivers.filter_detections(_detections(kind))] == ["V", "T"]
    assert [letter(d) for d in drivers.filter_detections(_detections(kind))] == ["T", "L", "V"]
    assert [letter(d) for d in drivers.filter_detections(_detections(kind))] == ["V", "L", "T"]
    assert [e.fault for e in rec.events] == ["missed_detection", "swapped_detection"]
    assert {e.target for e in rec.events} == {"perception"}


def test_pose_noise_burst_perturbs_poses_only_during_the_burst(cell):
    drivers, rec = faulty(cell, {"when": 0.0, "fault": "pose_noise",
                                 "params": {"sigma_position": 0.01, "duration": 0.3}})
    noisy = drivers.filter_detections([Det("V", np.eye(4)) for _ in range(400)])
    offsets = np.array([d.pose[:3, 3] for d in noisy])
    assert 0.008 < offsets.std() < 0.012
    cell.step(0.4)
    clean = drivers.filter_detections([Det("V", np.eye(4))])
    assert np.array_equal(clean[0].pose, np.eye(4))
    assert [e.fault for e in rec.events] == ["pose_noise"]


def test_ik_error_and_driver_error_refuse_the_next_commands(cell):
    drivers, rec = faulty(cell, {"when": 0.0, "fault": "ik_error"},
                          {"when": {"event": "move_joint", "count": 2}, "fault": "driver_error",
                           "params": {"message": "servo fault E-107"}})
    target = drivers.arm.tcp_pose()
    target[2, 3] -= 0.02
    with pytest.raises(IKError):
        drivers.arm.move_line([target], 0.1)
    drivers.arm.move_line([target], 0.1)  # the fault was used up
    q = drivers.arm.joint_positions()
    drivers.arm.stop()
    drivers.arm.move_joint(_move(q, np.zeros(6)))
    with pytest.raises(DriverError, match="servo fault E-107"):
        drivers.arm.move_joint(_move(q, np.zeros(6)))
    assert [e.fault for e in rec.events] == ["ik_error", "driver_error"]


def test_ik_error_refuses_joint_trajectories_too_and_the_arm_stays_put(cell):
    drivers, rec = faulty(cell, {"when": {"event": "move_joint", "count": 1}, "fault": "ik_error",
                                 "params": {"count": 2}})
    q = drivers.arm.joint_positions()
    with pytest.raises(IKError, match="move_joint: injected IK failure"):
        drivers.arm.move_joint(_move(q, np.array([0.3, 0, 0, 0, 0, 0])))
    cell.step(0.3)
    assert np.allclose(cell.arm.joint_positions(), q, atol=1e-3)  # nothing was executed
    assert cell.arm.status() == MotionStatus.IDLE
    target = drivers.arm.tcp_pose()
    target[2, 3] -= 0.02
    with pytest.raises(IKError, match="move_line"):  # the second of its two uses
        drivers.arm.move_line([target], 0.1)
    drivers.arm.move_joint(_move(q, np.array([0.3, 0, 0, 0, 0, 0])))
    assert cell.arm.status() == MotionStatus.MOVING
    assert [(e.fault, e.target) for e in rec.events] == [("ik_error", "arm")]


def test_arm_timeout_swallows_commands_and_freezes_the_state(cell):
    drivers, rec = faulty(cell, {"when": 0.1, "fault": "arm_timeout", "params": {"duration": 1.0}})
    cell.step(0.15)
    q = drivers.arm.joint_positions()
    drivers.arm.move_joint(_move(q, np.array([0.5, 0, 0, 0, 0, 0])))
    cell.step(0.5)
    assert drivers.arm.status() == MotionStatus.MOVING  # never answers
    assert np.array_equal(drivers.arm.joint_positions(), q)
    assert np.allclose(cell.arm.joint_positions(), q, atol=1e-3)  # and really did not move
    cell.step(0.6)
    assert drivers.arm.status() != MotionStatus.MOVING
    assert [e.fault for e in rec.events] == ["arm_timeout"]


def test_knocked_piece_moves_it_by_the_offset(cell):
    drivers, rec = faulty(cell, {"when": 0.05, "fault": "knocked_piece",
                                 "params": {"piece": "Z", "offset": 0.04, "yaw": 0.0}})
    before = cell.ground_truth().piece_poses["Z"][:3, 3]
    cell.step(0.5)
    moved = cell.ground_truth().piece_poses["Z"][:3, 3] - before
    assert np.linalg.norm(moved[:2]) == pytest.approx(0.04, abs=3e-3)
    assert rec.events[0].fault == "knocked_piece" and "piece Z moved" in rec.events[0].detail


def test_knocked_piece_needs_a_world_that_can_move_pieces(cell):
    with pytest.raises(ValueError, match="knocked_piece"):
        FaultInjector(FaultPlan.of({"when": 1.0, "fault": "knocked_piece"}), cell.clock, world=None)


def test_operator_stop_halts_the_arm_and_blocks_motion_until_released(cell):
    drivers, rec = faulty(cell, {"when": 0.4, "fault": "operator_stop", "params": {"duration": 1.0}})
    q = drivers.arm.joint_positions()
    drivers.arm.move_joint(_move(q, np.array([1.0, 0, 0, 0, 0, 0]), 2.0))
    cell.step(0.45)
    assert drivers.arm.status() == MotionStatus.STOPPED
    cell.step(0.3)
    assert abs(cell.arm.joint_velocities()[0]) < 1e-2
    with pytest.raises(OperatorStopError):
        drivers.arm.move_joint(_move(drivers.arm.joint_positions(), np.zeros(6)))
    cell.step(0.7)  # the stop lasted from 0.45 s to 1.45 s
    drivers.arm.move_joint(_move(drivers.arm.joint_positions(), np.zeros(6)))
    assert [e.fault for e in rec.events] == ["operator_stop"]


def test_install_puts_faulty_drivers_on_the_backend_and_records_events(cell):
    from drivers.faults import install

    recorded: list[FaultEvent] = []
    drivers = install(cell, [{"when": 0.05, "fault": "camera_blackout", "params": {"duration": 1.0}}], recorded.append)
    assert cell.camera is drivers.camera and cell.arm is drivers.arm and cell.gripper is drivers.gripper
    cell.step(0.1)
    assert not cell.camera.capture().depth.any()
    assert [e.fault for e in recorded] == ["camera_blackout"]
