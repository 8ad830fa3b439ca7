"""One fault-injection test per fault kind (drivers.faults): the fault fires during the first placement of
the place_one test mission, and the recovery path and the outcome are what the skills are built to do. On the
camera: a piece seen off its cells is taken out and placed again (place_one_camera.yaml).

Some faults are absorbed without a recorded failure: missed/swapped detections on the first capture are cleared by
the search view and the per-cycle re-perception, and a knocked piece is simply seen at its new place on the
next look. An IK error on a joint move is a planning failure: Recover tries another placement.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skills.nodes.recover import Recover
from trees.engine import Status
from trees.wiring import build_run, execute
from world_model.puzzle.pieces import piece_by_name
from world_model.state import PieceLocation

MISSION = Path(__file__).with_name("place_one.yaml")

# fault kind -> (plan entry without 'fault', expected failure kinds, expected remedies in order)
CASES: dict[str, tuple[dict, dict[str, int], list[str]]] = {
    "failed_grasp": ({"when": {"event": "grip", "count": 1}}, {"grasp/miss": 1}, ["re_grasp"]),
    # Dark for 5 s: every view of the first look is blank, so it sees nothing and looks again.
    "camera_blackout": ({"when": {"event": "capture", "count": 1}, "params": {"duration": 5.0}},
                        {"perception/missed": 1}, ["re_perceive"]),
    "missed_detection": ({"when": {"event": "capture", "count": 1}}, {}, []),
    "swapped_detection": ({"when": {"event": "capture", "count": 1}}, {}, []),
    # A 1 cm / 5 deg error on the first capture: on this layout the first transfer still succeeds (measured;
    # before the pick clearance check a finger landed on the piece here), so nothing is recorded.
    "pose_noise": ({"when": {"event": "capture", "count": 1}}, {}, []),
    # Joint moves: the first look's top and oblique views, then the pick's approach (the 3rd).
    "ik_error": ({"when": {"event": "move_joint", "count": 3}}, {"planning/no_ik": 1}, ["other_placement"]),
    "driver_error": ({"when": {"event": "move_joint", "count": 4}}, {"execution/driver_error": 1}, ["re_perceive"]),
    "arm_timeout": ({"when": {"event": "move_joint", "count": 4}, "params": {"duration": 3.0}},
                    {"grasp/miss": 1}, ["re_grasp"]),
    "knocked_piece": ({"when": 1.0}, {}, []),
    "operator_stop": ({"when": {"event": "move_joint", "count": 4}, "params": {"duration": 4.0}},
                      {"execution/stop": 2}, ["wait_and_retry", "wait_and_retry"]),
}


@pytest.mark.parametrize("kind", sorted(CASES))
def test_fault_is_recovered_and_the_piece_placed(kind):
    entry, failures, remedies = CASES[kind]
    run = build_run(MISSION, overrides={"faults": [{**entry, "fault": kind}]})
    report = execute(run)
    assert report.faults == [kind]
    assert report.failure_kinds == failures
    assert [r[2] for r in report.remedies] == remedies
    assert report.success and report.pieces_placed == 1 and report.verified_placed == 1
    assert report.collisions == 0
    assert report.joint_limit_violations == 0


@pytest.mark.parametrize("delay", [0.2, 0.25, 0.3])
def test_grasp_slip_is_recovered_wherever_the_piece_lands(delay):
    # Slipping at different moments of the transport drops the piece onto different faces; a face the
    # insertion cannot use is turned on the stand (a flip), so every landing is buildable.
    entry = {"when": {"event": "transport", "count": 1, "delay": delay}, "fault": "grasp_slip"}
    run = build_run(MISSION, overrides={"faults": [entry]})
    report = execute(run)
    assert report.faults == ["grasp_slip"]
    assert report.failure_kinds == {"grasp/slip": 1}
    assert [r[2] for r in report.remedies] == ["re_perceive"]
    assert report.success and report.pieces_placed == 1 and report.verified_placed == 1
    assert report.collisions == 0 and report.joint_limit_violations == 0


# An operator stop in the middle of a motion (the case above stops a command before it starts). The first transfer of
# place_one is a flip of V onto the stand (transport events 1-3: lift, tilt, lower onto the stand), then the
# insertion (4-7: lift, transport, lower, insert). The running step sees the arm STOPPED and reports an operator stop
# (it reported a driver error before session 6); Recover waits the stop out, sets V down on the staging area (one cube
# higher after a flip cut short, since V may have pivoted in the grip) and the next cycle places it.
MID_MOTION_STOPS = {
    # 1.5 s, shorter than Recover's stop_wait: Recover used to end holding V (its set-down refused by the stop and
    # not started again); the next look carried V around and the run gave up.
    "tilt_short": ({"event": "transport", "count": 2, "delay": 0.5}, 1.5),
    "lower_onto_stand": ({"event": "transport", "count": 3, "delay": 0.1}, 4.0),
    "transport": ({"event": "transport", "count": 5, "delay": 0.5}, 4.0),
    "insert": ({"event": "transport", "count": 7, "delay": 0.1}, 4.0),
}


@pytest.mark.parametrize("moment", sorted(MID_MOTION_STOPS))
def test_an_operator_stop_mid_motion_sets_the_held_piece_down_and_the_piece_is_placed(moment):
    when, duration = MID_MOTION_STOPS[moment]
    run = build_run(MISSION, overrides={"faults": [{"when": when, "fault": "operator_stop",
                                                    "params": {"duration": duration}}]})
    report = execute(run)
    assert report.faults == ["operator_stop"]
    # One failure, handled by one Recover: no later node met the stop or a piece still in the gripper.
    assert report.failure_kinds == {"execution/stop": 1}
    assert [r[2] for r in report.remedies] == ["wait_and_retry"]
    assert report.success and report.pieces_placed == 1 and report.verified_placed == 1
    assert report.collisions == 0 and report.joint_limit_violations == 0


def test_a_piece_set_down_by_recover_is_booked_where_it_lies(monkeypatch):
    # Seed 91000: Z, set down after a failed insertion, stayed unbooked until the next look; the take-out that came
    # first set L down on the same free spot, on top of Z, and neither was recognised again.
    when, duration = MID_MOTION_STOPS["transport"]
    run = build_run(MISSION, overrides={"faults": [{"when": when, "fault": "operator_stop",
                                                    "params": {"duration": duration}}]})
    booked = []
    on_running = Recover.on_running

    def spy(self):
        status = on_running(self)
        if status is Status.SUCCESS:
            truth = run.backend.ground_truth()
            pose, size = truth.piece_poses["V"], truth.domain.pieces["V"].cube_size
            true = np.array(piece_by_name("V").cells, dtype=float) * size @ pose[:3, :3].T + pose[:3, 3]
            booked.append((self.read("pieces").estimates["V"], true))
        return status

    monkeypatch.setattr(Recover, "on_running", spy)
    report = execute(run)
    assert report.success and [r[2] for r in report.remedies] == ["wait_and_retry"]
    (estimate, true), = booked
    assert estimate.location is PieceLocation.ON_TABLE
    error = np.linalg.norm(estimate.cube_centres[:, None] - true[None], axis=2).min(axis=1).max()
    assert error < 0.01  # dead reckoning from the grip: within the booked 1 cm sigma


CAMERA_MISSION = Path(__file__).with_name("place_one_camera.yaml")


def test_a_misplaced_piece_is_taken_out_and_placed_again_on_the_camera():
    # 2 cm / 5 deg of pose noise on the captures of Verify (from the insertion's release, the fourth gripper
    # opening, for 10 s: Verify's look and the second look it takes before reporting; a fixed time broke
    # whenever motion timings changed): the piece is seen off its cells, taken back out, set down on the staging
    # area, looked at, planned and placed again, and the next Verify passes.
    entry = {"when": {"event": "open", "count": 4, "delay": 0.2}, "fault": "pose_noise",
             "params": {"sigma_position": 0.02, "duration": 10.0}}
    run = build_run(CAMERA_MISSION, overrides={"faults": [entry]})
    report = execute(run)
    assert report.faults == ["pose_noise"]
    assert report.failure_kinds == {"placement/misaligned": 1}
    assert [r[2] for r in report.remedies] == ["take_out"]
    letter = run.world.assembly.placed_letters[0]
    # The same piece chosen again after the take-out (set down as it sat in the assembly, it may need a flip).
    assert len(run.world.plan.choices) >= 2 and {c.letter for c in run.world.plan.choices} == {letter}
    assert report.success and report.pieces_placed == 1 and report.verified_placed == 1
    assert report.collisions == 0 and report.joint_limit_violations == 0



# A stop after the release, on the retract: the piece is where it was put (on the stand after a flip, in its cells
# after the insertion), so Place books it before failing. Unbooked, the next look found the V of seeds 81289 and
# 81235 in its cells and the pick went for it there, its fingers into the fixture (10 and 7 contacts).
RETRACT_STOPS = {"flip": 2, "insertion": 4}  # the gripper opening that releases the piece


@pytest.mark.parametrize("transfer", sorted(RETRACT_STOPS))
def test_an_operator_stop_on_the_retract_keeps_the_released_piece_where_it_was_put(transfer):
    when = {"event": "open", "count": RETRACT_STOPS[transfer], "delay": 0.6}
    run = build_run(MISSION, overrides={"faults": [{"when": when, "fault": "operator_stop",
                                                    "params": {"duration": 4.0}}]})
    report = execute(run)
    stops = [f for f in run.world.failures.history if f.kind == "stop"]
    assert report.faults == ["operator_stop"] and stops and stops[0].message.startswith("retract")
    assert [c.letter for c in run.world.plan.choices] == ["V", "V"]  # the flip, the insertion; never picked again
    assert report.success and report.pieces_placed == 1 and report.verified_placed == 1
    assert report.collisions == 0 and report.joint_limit_violations == 0
