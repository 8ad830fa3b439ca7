"""PlanGrasp (a top-down transfer with joint solutions), RegraspIfSingular (checks the transport against
the singularity guard) and Place (the stateful pick-and-place: approach, descend, grasp with force control,
lift, transport, lower, release, retract)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from skills.motion.singularity_guard import violations
from skills.nodes.base import ASSEMBLY_IO, CELL, FAILURES_IO, PIECES_IO, PLAN_IO, cell_of, report
from skills.nodes.choose import table_grids
from skills.nodes.geometry import plan_transfers
from skills.nodes.steps import Step, StepFailure, StepRunner, at_height, joint_goal
from trees.engine import Param, Port, StatefulAction, Status, SyncAction, register_node
from world_model.robot.tooling import RG2
from world_model.state import GraspPlan, PieceLocation, PlacedPiece

RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE


@register_node
class PlanGrasp(SyncAction):
    """Plans the top-down transfer of world.plan.placement: grasp and release poses with joint solutions."""

    PORTS: ClassVar[tuple[Port, ...]] = (CELL, ASSEMBLY_IO, PIECES_IO, PLAN_IO, FAILURES_IO)

    def execute(self) -> Status:
        """Write world.plan.grasp, or record why no grasp works."""
        cell, plan, assembly = cell_of(self), self.read("plan"), self.read("assembly")
        choice = plan.placement
        if choice is None:
            report(self, "no_legal_placement", "no placement chosen")
            return FAILURE
        grids = table_grids(self.read("pieces"), assembly, cell.layout.table_height)
        grid = grids.get(choice.letter)
        if grid is None:
            report(self, "piece_not_seen", f"piece {choice.letter} is not known on the table", choice.letter)
            return FAILURE
        transfers = plan_transfers(grid, choice.cells, assembly.occupied, cell.layout)
        if not transfers:
            plan.rejected.add((choice.letter, choice.cells))
            report(self, "not_graspable", f"no top-down grasp moves {choice.letter} onto {list(choice.cells)}",
                   choice.letter)
            return FAILURE
        q_now = cell.arm.joint_positions()
        code = "no_ik"
        high = cell.layout.table_height + cell.motion.transport_height
        best = None
        for transfer in transfers:
            # The fingers are symmetric, so either closing direction grasps; the place pose turns with it.
            for flip in (np.eye(4), np.diag([-1.0, -1.0, 1.0, 1.0])):
                pick, place = transfer.pick_tcp @ flip, transfer.place_tcp @ flip
                q_pick, code = joint_goal(cell, at_height(pick, high), q_now, any_closing_direction=False)
                if q_pick is None:
                    continue
                q_place, code = joint_goal(cell, at_height(place, high), q_pick, any_closing_direction=False)
                if q_place is None:
                    continue
                cost = float(np.max(np.abs(q_pick - q_now)) + np.max(np.abs(q_place - q_pick)))
                if best is None or cost < best[0]:
                    best = (cost, GraspPlan(choice.letter, pick, place, transfer.width, q_pick, q_place))
            if best is not None:
                plan.grasp = best[1]
                return SUCCESS
        plan.rejected.add((choice.letter, choice.cells))
        report(self, code, f"no joint solution for any grasp of {choice.letter}", choice.letter)
        return FAILURE


@register_node
class RegraspIfSingular(SyncAction):
    """Checks the transport of world.plan.grasp with the singularity guard; a crossing rejects the placement
    (a regrasp through the regrasp area is what the planner would add; see skills/README.md)."""

    PORTS: ClassVar[tuple[Port, ...]] = (CELL, PLAN_IO, FAILURES_IO)

    def execute(self) -> Status:
        """SUCCESS when the transport is clear (or the guard is off)."""
        cell, plan = cell_of(self), self.read("plan")
        grasp = plan.grasp
        if grasp is None:
            report(self, "no_ik", "no grasp planned")
            return FAILURE
        if not cell.guard:
            return SUCCESS
        path = grasp.pick_joints + np.linspace(0.0, 1.0, 24)[:, None] * (grasp.place_joints - grasp.pick_joints)
        found = violations(path, cell.kin().limits)
        if found:
            plan.rejected.add((plan.placement.letter, plan.placement.cells))
            report(self, "singular", f"transport of {grasp.letter}: {found[0]}", grasp.letter)
            return FAILURE
        return SUCCESS


def transfer_steps(grasp: GraspPlan, cell) -> list[Step]:
    """The motion steps of one pick and place."""
    m = cell.motion
    high = cell.layout.table_height + m.transport_height
    open_width = min(grasp.width + 2 * m.finger_clearance, RG2.stroke_max)
    release = grasp.place_tcp.copy()
    release[2, 3] += m.release_clearance
    near = release.copy()
    near[2, 3] += 0.012
    return [
        Step("open", "open", width=open_width),
        Step("approach", "joint", joints=grasp.pick_joints),
        Step("descend", "line", tcp=grasp.pick_tcp),
        Step("grasp", "grip", width=max(grasp.width - m.grip_squeeze, 0.0), force=m.grip_force),
        Step("settle", "dwell", seconds=m.grip_settle, held=True),
        Step("lift", "line", tcp=at_height(grasp.pick_tcp, high), held=True),
        Step("transport", "joint", joints=grasp.place_joints, held=True),
        Step("lower", "line", tcp=near, held=True),
        Step("insert", "line", tcp=release, speed=m.slow_line_speed, held=True),
        Step("release", "open", width=open_width),
        Step("retract", "line", tcp=at_height(grasp.place_tcp, high)),
    ]


@register_node
class Place(StatefulAction):
    """Executes world.plan.grasp step by step; every step checks the gripper, a halt stops the arm."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("verify_gripper", bool, True, doc="check the grip after every step while holding"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, ASSEMBLY_IO, PIECES_IO, PLAN_IO, FAILURES_IO)

    def on_start(self) -> Status:
        """Start the first step."""
        cell, plan = cell_of(self), self.read("plan")
        if plan.grasp is None or plan.placement is None:
            report(self, "no_ik", "Place ticked without a grasp plan")
            return FAILURE
        steps = transfer_steps(plan.grasp, cell)
        if not self.params["verify_gripper"]:
            steps = [Step(s.name, s.kind, s.tcp, s.joints, s.width, s.force, s.seconds, s.speed, None) for s in steps]
        self.runner = StepRunner(cell, steps, self.clock.now())
        return self.on_running()

    @property
    def step_name(self) -> str:
        """The step in progress ('' when idle)."""
        runner = getattr(self, "runner", None)
        step = runner.current if runner is not None else None
        return step.name if step is not None else ""

    def on_running(self) -> Status:
        """Advance the steps; on the grasp mark the piece held, after release mark it placed."""
        plan, pieces, assembly = self.read("plan"), self.read("pieces"), self.read("assembly")
        letter = plan.grasp.letter
        outcome = self.runner.poll(self.clock.now())
        index = self.runner.index
        if index >= 5 and letter in pieces.estimates and pieces.estimates[letter].location is PieceLocation.ON_TABLE:
            pieces.set_location(letter, PieceLocation.IN_GRIPPER)
        if outcome == "running":
            return RUNNING
        plan.trajectory_length += self.runner.tcp_travel
        self.runner.tcp_travel = 0.0
        if isinstance(outcome, StepFailure):
            if letter in pieces.estimates and outcome.code in ("lost_in_transport", "grasp_empty"):
                pieces.set_location(letter, PieceLocation.UNKNOWN)
            report(self, outcome.code, outcome.message, letter)
            return FAILURE
        assembly.placed.append(PlacedPiece(letter, plan.placement.cells, self.clock.now()))
        pieces.set_location(letter, PieceLocation.PLACED)
        plan.regrasps += plan.grasp.regrasps
        return SUCCESS

    def on_halted(self) -> None:
        """Stop the arm; the gripper holds."""
        runner = getattr(self, "runner", None)
        if runner is not None:
            runner.halt()
