"""Recover (classify the pending failure with the taxonomy and carry out the remedy) and WaitForCommand
(start / stop / retry / abort from the command channel)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from skills.nodes.base import ASSEMBLY_IN, CELL, FAILURES_IO, OPERATOR_IO, PIECES_IO, PLAN_IO, cell_of
from skills.nodes.geometry import top_down_pose
from skills.nodes.steps import Step, StepFailure, StepRunner, at_height, yaw_of
from skills.recovery import RecoveryBudget, Remedy, choose_remedy
from trees.engine import Param, Port, StatefulAction, Status, register_node
from world_model.failures import Failure, FailureCategory
from world_model.robot.tooling import RG2
from world_model.state import OperatorCommand, PieceLocation

RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE


def free_spot(area, occupied_xy: np.ndarray, margin: float, step: float = 0.02) -> tuple[float, float]:
    """The point of `area` (shrunk by `margin`) farthest from every occupied point."""
    cx, cy = area.center
    hx, hy = area.size[0] / 2 - margin, area.size[1] / 2 - margin
    xs = np.arange(cx - hx, cx + hx + 1e-9, step)
    ys = np.arange(cy - hy, cy + hy + 1e-9, step)
    grid = np.array([(x, y) for x in xs for y in ys])
    if len(occupied_xy) == 0:
        return float(cx), float(cy)
    d = np.min(np.linalg.norm(grid[:, None] - occupied_xy[None], axis=2), axis=1)
    best = grid[int(np.argmax(d))]
    return float(best[0]), float(best[1])


@register_node
class Recover(StatefulAction):
    """Classifies world.failures.pending and acts: set a held piece down, then re-perceive, re-grasp, choose
    another placement, or wait for the operator's retry; FAILURE when the budget is spent (give up)."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("per_piece", int, 4, doc="failures of one piece before asking the operator"),
        Param("per_run", int, 30, doc="failures in a run before giving up"),
        Param("operator", bool, False, doc="an operator can answer (otherwise waiting means giving up)"),
        Param("stop_wait", float, 2.0, unit="s", doc="wait after an operator stop before trying again"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, FAILURES_IO, PLAN_IO, PIECES_IO, ASSEMBLY_IN, OPERATOR_IO)

    def on_start(self) -> Status:
        """Choose the remedy and start it."""
        cell = cell_of(self)
        failures, plan = self.read("failures"), self.read("plan")
        if not cell.recovery:
            return FAILURE
        failure = failures.pending
        if failure is None:
            failure = Failure(self.clock.now(), FailureCategory.EXECUTION, "driver_error", self.path,
                              "a skill failed without reporting why")
            failures.record(failure)
        earlier = failures.history[:-1] if failures.history and failures.history[-1] is failure else failures.history
        budget = RecoveryBudget(self.params["per_piece"], self.params["per_run"], self.params["operator"])
        self.remedy = choose_remedy(failure, earlier, budget, placements_left=True)
        failures.remedies.append((self.clock.now(), f"{failure.category.value}/{failure.kind}", self.remedy.value))
        failures.pending = None
        if self.remedy is Remedy.GIVE_UP:
            return FAILURE
        if self.remedy is Remedy.OTHER_PLACEMENT and plan.placement is not None:
            plan.rejected.add((plan.placement.letter, plan.placement.cells))
        if self.remedy in (Remedy.TAKE_OUT, Remedy.WAIT_FOR_OPERATOR):
            self.read("operator").waiting_for = "retry"
        self.runner = None
        self.resume_at = self.clock.now() + (self.params["stop_wait"] if self.remedy is Remedy.WAIT_AND_RETRY else 0.0)
        if cell.gripper.object_detected() and self.remedy is not Remedy.WAIT_AND_RETRY:
            self.runner = StepRunner(cell, self._set_down_steps(cell), self.clock.now())
        return self.on_running()

    def _set_down_steps(self, cell) -> list[Step]:
        """Put a held piece down on a free spot of the staging area at its grasp height."""
        plan, pieces = self.read("plan"), self.read("pieces")
        m = cell.motion
        tcp = cell.kin().fk(cell.arm.joint_positions())
        grasp_height = tcp[2, 3] - 0.02
        if plan.grasp is not None:
            # The grasp's height above what the piece rested on (the stand's top for a pick from the stand).
            support = plan.grasp.support_z if plan.grasp.support_z is not None else cell.layout.table_height
            grasp_height = cell.layout.table_height + plan.grasp.pick_tcp[2, 3] - support
        known = [e.cube_centres[:, :2] for e in pieces.estimates.values() if e.location is PieceLocation.ON_TABLE]
        occupied = np.concatenate(known) if known else np.zeros((0, 2))
        x, y = free_spot(cell.layout.staging, occupied, margin=0.05)
        high = cell.layout.table_height + m.transport_height
        down = top_down_pose(np.array([x, y, grasp_height + m.release_clearance]), yaw_of(tcp))
        open_width = min(cell.gripper.width() + 2 * m.finger_clearance, RG2.stroke_max)
        return [
            Step("lift_out", "line", tcp=at_height(tcp, max(high, tcp[2, 3]))),
            Step("to_set_down", "joint", tcp=at_height(down, high)),
            Step("set_down", "line", tcp=down),
            Step("release", "open", width=open_width),
            Step("retract", "line", tcp=at_height(down, high)),
        ]

    def on_running(self) -> Status:
        """Finish the set-down, then the remedy."""
        cell, plan = cell_of(self), self.read("plan")
        if self.runner is not None:
            outcome = self.runner.poll(self.clock.now())
            if outcome == "running":
                return RUNNING
            plan.trajectory_length += self.runner.tcp_travel
            self.runner = None
            if isinstance(outcome, StepFailure):
                if outcome.code == "operator_stop" and self.clock.now() - self.resume_at < 30.0:
                    # Still stopped: wait a little longer and set the piece down then.
                    self.resume_at = self.clock.now() + self.params["stop_wait"]
                    return RUNNING
                return FAILURE
            if plan.grasp is not None and plan.grasp.letter in self.read("pieces").estimates:
                self.read("pieces").set_location(plan.grasp.letter, PieceLocation.UNKNOWN)
        if self.clock.now() < self.resume_at - 1e-9:
            return RUNNING
        if self.remedy is Remedy.WAIT_AND_RETRY and cell.gripper.object_detected() and self.runner is None:
            self.runner = StepRunner(cell, self._set_down_steps(cell), self.clock.now())
            return RUNNING
        operator = self.read("operator")
        if operator.waiting_for:
            for command in cell.commands.poll(self.clock.now()):
                operator.last = OperatorCommand(command.name, command.source, command.time)
                if command.name == "abort":
                    operator.waiting_for = ""
                    return FAILURE
                if command.name in ("retry", "start"):
                    operator.waiting_for = ""
                    operator.stopped = False
            if operator.waiting_for:
                return RUNNING
        plan.clear()
        return SUCCESS

    def on_halted(self) -> None:
        """Stop any set-down motion."""
        if getattr(self, "runner", None) is not None:
            self.runner.halt()


@register_node
class WaitForCommand(StatefulAction):
    """RUNNING until the operator gives `command` (start, retry ...); abort fails; auto-start in simulation."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("command", str, "start", doc="the command to wait for", choices=("start", "retry", "stop")),
        Param("auto", bool, True, doc="succeed at once when the cell auto-starts (simulation, trials)"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, OPERATOR_IO)

    def on_start(self) -> Status:
        """Succeed at once in auto mode, else start waiting."""
        cell, operator = cell_of(self), self.read("operator")
        if self.params["auto"] and cell.auto_start and self.params["command"] == "start":
            operator.last = OperatorCommand("start", "auto", self.clock.now())
            return SUCCESS
        operator.waiting_for = self.params["command"]
        return self.on_running()

    def on_running(self) -> Status:
        """Poll the command channel."""
        cell, operator = cell_of(self), self.read("operator")
        for command in cell.commands.poll(self.clock.now()):
            operator.last = OperatorCommand(command.name, command.source, command.time)
            if command.name == "abort":
                operator.waiting_for = ""
                return FAILURE
            operator.stopped = command.name == "stop"
            if command.name == self.params["command"]:
                operator.waiting_for = ""
                return SUCCESS
        return RUNNING

    def on_halted(self) -> None:
        """Stop waiting."""
        self.read("operator").waiting_for = ""
