"""A motion fault during the hand-eye calibration every assembly mission starts with is recovered and the
calibration restarts (lib/assembly.yaml `Calibrate`); before, one driver error there ended the run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from skills.perception.calibration import hand_eye_error
from trees.wiring import build_run, execute

MISSION = Path(__file__).with_name("calibrate_recovering.yaml")


@pytest.mark.parametrize(("fault", "params", "kind", "remedy"), [
    ("driver_error", {}, "execution/driver_error", "re_perceive"),
    ("operator_stop", {"duration": 4.0}, "execution/stop", "wait_and_retry"),
])
def test_calibration_recovers_from_a_motion_fault(fault, params, kind, remedy):
    entry = {"when": {"event": "move_joint", "count": 3}, "fault": fault, "params": params}
    run = build_run(MISSION, overrides={"faults": [entry], "log_path": None})
    report = execute(run)
    assert report.faults == [fault]
    assert set(report.failure_kinds) == {kind}
    assert {r[2] for r in report.remedies} == {remedy}
    assert report.status == "SUCCESS" and run.world.map.calibrated
    t, r = hand_eye_error(run.world.map.camera_mounting, run.backend.ground_truth().camera_mounting)
    assert t <= 0.001 and np.degrees(r) <= 0.5
