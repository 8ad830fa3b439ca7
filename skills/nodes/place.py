"""PlanGrasp (a top-down transfer with joint solutions), RegraspIfSingular (checks the transport against
the singularity guard) and Place (the stateful pick-and-place: approach, descend, grasp with force control,
lift, transport, lower, release, retract)."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from skills.motion.singularity_guard import violations
from skills.nodes.base import ASSEMBLY_IO, CELL, FAILURES_IO, MAP_IN, PIECES_IO, PLAN_IO, cell_of, report
from skills.nodes.choose import RESTING, table_grids, unseen_letters
from skills.nodes.clearance import clearance_shift
from skills.nodes.flip_plan import FlipScene, pick_is_clear, plan_flip
from skills.nodes.flips import on_stand, transfer_chains
from skills.nodes.geometry import (
    assembly_point,
    grounded,
    neighbour_shifts,
    plan_transfers,
    slow_descent_start,
)
from skills.nodes.sequence import completions_after
from skills.nodes.steps import Step, StepFailure, StepRunner, at_height, joint_goal
from skills.nodes.transfer_check import TransferMotion, check_transfer
from trees.engine import Condition, Param, Port, StatefulAction, Status, SyncAction, register_node
from world_model.robot.tooling import RG2
from world_model.state import GraspPlan, PieceLocation, PlacedPiece

RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE
FLIP_RESULT_COVARIANCE = np.diag([0.004**2] * 3 + [np.radians(5.0) ** 2] * 3)  # a flip's dead-reckoned pose


def _support(grid, layout, table_z: float) -> float:
    """The table's height as measured under a resting piece: its bottom, less the stand's height when it
    rests on the stand."""
    bottom = float(grid.origin[2]) - grid.cube_size / 2
    return bottom - layout.regrasp_stand.height if on_stand(grid, layout, table_z) else bottom


def flip_scene(pieces, assembly, layout, letter: str, table_z: float) -> FlipScene:
    """The other resting pieces and the assembly's cubes, for the flip's collision checks."""
    others = {k: np.asarray(e.cube_centres, dtype=float) for k, e in pieces.estimates.items()
              if k != letter and e.location in RESTING and k not in assembly.placed_letters}
    cubes = [assembly_point(layout, c, table_z) for p in assembly.placed for c in p.cells]
    return FlipScene(others, np.array(cubes).reshape(-1, 3), table_z)


def stand_occupant(pieces, assembly, layout, letter: str) -> str | None:
    """A piece other than `letter`, not placed, whose last known cubes lie over the regrasp stand. A piece not
    seen (UNKNOWN) counts only until a later look: every Perceive that misses a piece looks at the stand (the
    regrasp area's view is centred on it), so a look after its last sighting that did not find it saw the stand
    without it. A look is known by the sightings it made (another piece seen after it)."""
    stand = layout.regrasp_stand
    half = np.asarray(stand.size) / 2 + 0.005
    for other, estimate in sorted(pieces.estimates.items()):
        if other == letter or other in assembly.placed_letters or estimate.location is PieceLocation.IN_GRIPPER:
            continue
        if estimate.location is PieceLocation.UNKNOWN and _looked_since(pieces, other):
            continue
        xy = np.asarray(estimate.cube_centres)[:, :2] - np.asarray(stand.center)
        if len(xy) and np.any(np.all(np.abs(xy) <= half, axis=1)):
            return other
    return None


def _looked_since(pieces, letter: str) -> bool:
    """Whether a piece other than `letter` was seen after `letter` was last seen."""
    since = pieces.estimates[letter].last_seen
    return any(e.last_seen > since for k, e in pieces.estimates.items() if k != letter)


@register_node
class PlanGrasp(SyncAction):
    """Plans how world.plan.placement's piece gets there: the top-down transfer when its rest allows, else the
    first flip onto the regrasp stand of the shortest flip chain the arm can execute (IK, guard, collisions)."""

    PORTS: ClassVar[tuple[Port, ...]] = (CELL, ASSEMBLY_IO, PIECES_IO, PLAN_IO, FAILURES_IO, MAP_IN)

    def execute(self) -> Status:
        """Write world.plan.grasp, or record why no grasp works."""
        cell, plan, assembly = cell_of(self), self.read("plan"), self.read("assembly")
        choice = plan.placement
        if choice is None:
            report(self, "no_legal_placement", "no placement chosen")
            return FAILURE
        nominal = cell.layout.table_height
        grids = table_grids(self.read("pieces"), assembly, nominal)
        grid = grids.get(choice.letter)
        if grid is None:
            report(self, "piece_not_seen", f"piece {choice.letter} is not known on the table", choice.letter)
            return FAILURE
        fitted_z = float(grid.origin[2])
        stand_rest = on_stand(grid, cell.layout, nominal)
        if not stand_rest:
            grid = grounded(grid, self.read("map").table_z)
        # The table as measured under this piece (directly, or under the stand it rests on).
        table_z = _support(grid, cell.layout, nominal)
        support_z = table_z + (cell.layout.regrasp_stand.height if stand_rest else 0.0)
        chains = transfer_chains(grid.cells, choice.cells, assembly.occupied, cell.layout)
        if chains and chains[0]:
            # The flip carries the piece's measured cubes, lifted as far as `grounded` lifted its grid.
            lift = np.array([0.0, 0.0, float(grid.origin[2]) - fitted_z])
            centres = np.asarray(self.read("pieces").estimates[choice.letter].cube_centres, dtype=float) + lift
            return self._plan_flip(cell, plan, grid, chains, table_z, centres)
        # Room for the rest of the build too: pieces interlocked in a layer have none when each is centred as it
        # comes (a Z between a B and an L, cube seeds 40107, 40279, 40284). Room for one completion only squeezed
        # a later piece of another against what it had shifted (seeds 100118, 101063: 0.85 and -0.41 mm planned).
        futures = completions_after(assembly.figure_cells, [(p.letter, p.cells) for p in assembly.placed],
                                    (choice.letter, choice.cells), grids, cell.layout, unseen_letters(assembly, grids))
        shift = clearance_shift(cell.layout, choice.cells, neighbour_shifts(assembly.placed), table_z,
                                futures=[[cells for _, cells in future] for future in futures])
        transfers = plan_transfers(grid, choice.cells, assembly.occupied, cell.layout, table_z=table_z, shift=shift)
        if not transfers:
            plan.rejected.add((choice.letter, choice.cells))
            report(self, "not_graspable", f"no top-down grasp moves {choice.letter} onto {list(choice.cells)}",
                   choice.letter)
            return FAILURE
        q_now = cell.arm.joint_positions()
        code, why = "no_ik", f"no joint solution for any grasp of {choice.letter}"
        high = table_z + cell.motion.transport_height
        pick_high = max(high, support_z + cell.motion.transport_height)
        scene = flip_scene(self.read("pieces"), assembly, cell.layout, choice.letter, table_z)
        centres = np.array([grid.world(c) for c in grid.cells])
        placed = np.array([assembly_point(cell.layout, c, table_z) for c in sorted(choice.cells)])
        for transfer in transfers:
            # The fingers are symmetric, so either closing direction grasps; the place pose turns with it.
            half_open = min(transfer.width / 2 + cell.motion.finger_clearance, RG2.stroke_max / 2)
            candidates = []
            for flip in (np.eye(4), np.diag([-1.0, -1.0, 1.0, 1.0])):
                pick, place = transfer.pick_tcp @ flip, transfer.place_tcp @ flip
                q_pick, code = joint_goal(cell, at_height(pick, pick_high), q_now, any_closing_direction=False)
                if q_pick is None:
                    continue
                if not pick_is_clear(cell, pick, q_pick, half_open, scene):
                    code, why = "collision", f"the open gripper at the pick of {choice.letter} touches a neighbour"
                    continue
                q_place, code = joint_goal(cell, at_height(place, high), q_pick, any_closing_direction=False)
                if q_place is None:
                    continue
                cost = float(np.max(np.abs(q_pick - q_now)) + np.max(np.abs(q_place - q_pick)))
                candidates.append((cost, pick, place, q_pick, q_place))
            for _, pick, place, q_pick, q_place in sorted(candidates, key=lambda c: c[0]):
                release = place.copy()
                release[2, 3] += cell.motion.release_clearance
                motion = TransferMotion(q_now, q_pick, pick, q_place, release, half_open, transfer.width / 2,
                                        (centres - pick[:3, 3]) @ pick[:3, :3], placed,
                                        cell.layout.table_height + cell.motion.transport_height)
                found = check_transfer(cell, motion, scene)
                if not found.free:
                    code, why = "collision", f"{choice.letter}'s transfer: {found.phase}: {found.contact}"
                    continue
                slow_from = slow_descent_start(cell.layout, choice.cells, assembly.occupied, float(place[2, 3]),
                                               table_z)
                plan.grasp = GraspPlan(choice.letter, pick, place, transfer.width, q_pick, q_place,
                                       pick_clear_z=pick_high, support_z=support_z,
                                       place_shift=(float(shift[0]), float(shift[1])), slow_from_z=slow_from)
                return SUCCESS
        plan.rejected.add((choice.letter, choice.cells))
        report(self, code, why, choice.letter)
        return FAILURE

    def _plan_flip(self, cell, plan, grid, chains, table_z: float, centres: np.ndarray) -> Status:
        """The first flip of the first chain the arm can execute, for the piece with cube centres `centres`."""
        choice, pieces, assembly = plan.placement, self.read("pieces"), self.read("assembly")
        occupant = stand_occupant(pieces, assembly, cell.layout, choice.letter)
        if occupant is not None:
            # Another piece is (or was last seen) on the stand: look again, the chooser then moves it first.
            report(self, "blocked", f"the regrasp stand holds {occupant}: {choice.letter} cannot be flipped now",
                   choice.letter)
            return FAILURE
        scene = flip_scene(pieces, assembly, cell.layout, choice.letter, table_z)
        q_now = cell.arm.joint_positions()
        code = "no_ik"
        tried = set()
        for chain in chains:
            first = chain[0]
            key = (first.run.axis, tuple(first.run.centre), first.sign, first.reversed_closing)
            if key in tried:
                continue
            tried.add(key)
            grasp, code = plan_flip(cell, grid, first, centres, q_now, scene, choice.letter, table_z, len(chain) - 1)
            if grasp is not None:
                plan.grasp = grasp
                return SUCCESS
        plan.rejected.add((choice.letter, choice.cells))
        report(self, code, f"no executable flip of {choice.letter} onto the stand for {list(choice.cells)}",
               choice.letter)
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
    """The motion steps of one pick and place (a flip onto the stand, or the insertion)."""
    m = cell.motion
    high = cell.layout.table_height + m.transport_height
    pick_high = grasp.pick_clear_z if grasp.pick_clear_z is not None else high
    open_width = min(grasp.width + 2 * m.finger_clearance, RG2.stroke_max)
    pick_steps = [
        Step("open", "open", width=open_width),
        Step("approach", "joint", joints=grasp.pick_joints),
        Step("descend", "line", tcp=grasp.pick_tcp),
        Step("grasp", "grip", width=max(grasp.width - m.grip_squeeze, 0.0), force=m.grip_force),
        Step("settle", "dwell", seconds=m.grip_settle, held=True),
        Step("lift", "line", tcp=at_height(grasp.pick_tcp, pick_high), held=True),
    ]
    if grasp.kind == "flip":
        retract, up = grasp.retract_tcps
        return [
            *pick_steps,
            Step("tilt", "joint", joints=grasp.place_joints, held=True),
            Step("lower", "line", tcp=grasp.place_tcp, speed=m.slow_line_speed, held=True),
            Step("release", "open", width=open_width),
            Step("retract", "line", tcp=retract),
            Step("clear", "line", tcp=up),
        ]
    release = grasp.place_tcp.copy()
    release[2, 3] += m.release_clearance
    near = release.copy()
    near[2, 3] += 0.012
    if grasp.slow_from_z is not None:
        # Slow from above the tallest neighbour, never above the transport height the lower starts from.
        near[2, 3] = min(max(near[2, 3], grasp.slow_from_z), high - 0.01)
    return [
        *pick_steps,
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
        if index >= 5 and letter in pieces.estimates and pieces.estimates[letter].location in RESTING:
            pieces.set_location(letter, PieceLocation.IN_GRIPPER)
        if outcome == "running":
            return RUNNING
        plan.trajectory_length += self.runner.tcp_travel
        self.runner.tcp_travel = 0.0
        if isinstance(outcome, StepFailure):
            if letter in pieces.estimates and outcome.code in ("lost_in_transport", "grasp_empty"):
                pieces.set_location(letter, PieceLocation.UNKNOWN)
            if any(step.name == "release" for step in self.runner.steps[:index]):
                # Released before the failure (seeds 81289, 81235: an operator stop on the retract): the piece
                # is where it was put. Unbooked, the next look found V in its cells and the pick went for it there.
                self._book(plan, pieces, assembly, letter)
            report(self, outcome.code, outcome.message, letter)
            return FAILURE
        self._book(plan, pieces, assembly, letter)
        return SUCCESS

    def _book(self, plan, pieces, assembly, letter: str) -> None:
        """Record the transfer done: the piece on the stand (a flip) or placed in its cells."""
        plan.regrasps += plan.grasp.regrasps
        plan.last_kind = plan.grasp.kind
        if plan.grasp.kind == "flip":
            # Dead reckoning: the piece lies where the flip put it until the next look says otherwise.
            estimate = pieces.estimates[letter]
            estimate.cube_centres = np.asarray(plan.grasp.result_centres, dtype=float).copy()
            estimate.location = PieceLocation.ON_STAND
            estimate.last_seen = self.clock.now()
            # Dead reckoning is mm off (the piece pivots in the grip, settles on the stand): the next look must
            # outweigh it, not be pulled towards it (cube seed 10021: L picked off the stand 3.5 mm off).
            estimate.covariance = FLIP_RESULT_COVARIANCE.copy()
            return
        assembly.placed.append(PlacedPiece(letter, plan.placement.cells, self.clock.now(), plan.grasp.place_shift))
        pieces.set_location(letter, PieceLocation.PLACED)

    def on_halted(self) -> None:
        """Stop the arm; the gripper holds."""
        runner = getattr(self, "runner", None)
        if runner is not None:
            runner.halt()


@register_node
class LastTransferWasFlip(Condition):
    """SUCCESS when the transfer Place last completed set the piece down on the regrasp stand (nothing was
    added to the assembly, so there is nothing to verify)."""

    PORTS: ClassVar[tuple[Port, ...]] = (PLAN_IO,)

    def check(self) -> bool:
        """Whether the last completed transfer was a flip."""
        return self.read("plan").last_kind == "flip"
