"""StepRunner's reading of an arm that ended a motion short of its goal: stopped from outside (the operator) is
`operator_stop`, so Recover waits the stop out; a driver that gave up is `driver_error`."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from drivers.interfaces import MotionStatus
from skills.nodes.cell import Cell
from skills.nodes.steps import Step, StepFailure, StepRunner


class ScriptedArm:
    """An arm at the zero pose whose status the test sets."""

    def __init__(self) -> None:
        self.state = MotionStatus.IDLE
        self.last_error = ""

    def joint_positions(self) -> np.ndarray:
        return np.zeros(6)

    def move_joint(self, trajectory) -> None:
        self.state = MotionStatus.MOVING

    def status(self) -> MotionStatus:
        return self.state

    def stop(self) -> None:
        self.state = MotionStatus.STOPPED


def runner() -> tuple[StepRunner, ScriptedArm]:
    arm = ScriptedArm()
    gripper = SimpleNamespace(object_detected=lambda: True)
    kin = SimpleNamespace(fk=lambda q: np.eye(4), limits=SimpleNamespace(velocity=[2.0] * 6))
    cell = Cell(arm=arm, gripper=gripper, camera=None, observer=None, kinematics=kin)
    steps = [Step("transport", "joint", joints=np.full(6, 0.3), held=True)]
    return StepRunner(cell, steps, now=0.0), arm


@pytest.mark.parametrize(("status", "error", "code"), [
    (MotionStatus.STOPPED, "", "operator_stop"),
    (MotionStatus.FAILED, "did not settle within 2.0 s of the trajectory end", "driver_error"),
])
def test_a_motion_ended_short_of_its_goal_reports_why(status, error, code):
    run, arm = runner()
    assert run.poll(0.0) == "running"
    arm.state, arm.last_error = status, error
    outcome = run.poll(0.5)
    assert isinstance(outcome, StepFailure)
    assert outcome.code == code
    assert outcome.message.startswith("transport: ")
    assert run.index == 0


def test_a_motion_that_settles_moves_on():
    run, arm = runner()
    assert run.poll(0.0) == "running"
    arm.state = MotionStatus.DONE
    assert run.poll(0.5) == "done"
