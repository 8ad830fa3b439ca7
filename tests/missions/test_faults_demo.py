"""The shipped faults_demo mission on the camera (seed 7): one fault of each kind injected into one cube assembly,
each recovered, and the cube completed and verified against the simulator."""

from __future__ import annotations

from pathlib import Path

from drivers.faults import FAULT_KINDS
from trees.wiring import build_run, execute

MISSION = Path(__file__).parents[2] / "trees" / "missions" / "faults_demo.yaml"

# The faults that stop a skill and the remedy each gets (the perception faults, the blackout and the arm
# timeout are absorbed: the next view or look and the motion retry see past them without a recorded failure;
# a knocked piece is seen at its new place).
EXPECTED_REMEDIES = {
    ("grasp/miss", "re_grasp"),
    ("planning/no_ik", "other_placement"),
    ("grasp/slip", "re_perceive"),
    ("execution/driver_error", "re_perceive"),
    ("execution/stop", "wait_and_retry"),
}


def test_faults_demo_recovers_from_one_fault_of_each_kind_and_completes_the_cube():
    run = build_run(MISSION, overrides={"log_path": None})
    report = execute(run)
    assert sorted(report.faults) == sorted(FAULT_KINDS)  # every kind fired once
    assert EXPECTED_REMEDIES <= {(kind, remedy) for _, kind, remedy in report.remedies}
    assert all(remedy != "give_up" for _, _, remedy in report.remedies)
    assert report.success and report.pieces_placed == 7 and report.verified_placed == 7
    assert report.lost_pieces == 0 and report.joint_limit_violations == 0
