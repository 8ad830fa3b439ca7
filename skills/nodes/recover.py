"""Recover (classify the pending failure with the taxonomy and carry out the remedy) and WaitForCommand
(start / stop / retry / abort from the command channel).

Before the remedy Recover makes the gripper safe: a held piece is set down on a free spot; after a grasp
miss the gripper opens where it is and rises, so a piece caught without the grip sensing it (wedged between
the fingers) stays where it was instead of being carried off by the next move. Taking a misplaced piece out
(`skills/nodes/take_out.py`) first lifts the later placements out in reverse order until nothing rests on it
and the fingers have room, sets each down on the staging area and un-places it in the world model; the normal cycle then perceives, plans and places it again. The stand
dead end (no legal placement while a piece sits on the regrasp stand) sets the stand piece back on the table
(`skills/nodes/clear_stand.py`) with the same set-down steps, before undoing any placement; a piece seen lying in
the assembly's footprint (not placed) is lifted out to the staging area the same way after a planning, sequence or
motion failure (`clear_footprint`), and a piece on the table that no motion could be planned for twice in a row is
set down on another staging spot (`relocate`). A dead end with a piece resting tilted on a slanted face of its
hull squares it first (`skills/nodes/righting.py`, `right_piece`): gripped with the tool turned by the tilt, set
down top-down. A Verify that finds several pieces off gets all of them taken out.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from skills.nodes.base import ASSEMBLY_IO, CELL, FAILURES_IO, MAP_IO, OPERATOR_IO, PIECES_IO, PLAN_IO, cell_of
from skills.nodes.choose import relaxations, stand_piece, table_grids
from skills.nodes.clear_stand import (
    footprint_clears_so_far,
    pieces_in_footprint,
    relocations_so_far,
    stand_clear_plans,
    stand_clears_so_far,
    wants_footprint_cleared,
    wants_relocation,
    wants_stand_cleared,
)
from skills.nodes.flip_plan import pick_is_clear
from skills.nodes.geometry import top_down_pose
from skills.nodes.observers import assembly_area
from skills.nodes.place import flip_scene
from skills.nodes.righting import (
    righting_plans,
    rightings_so_far,
    tilted_letters,
    turning_plans,
    wants_righting,
)
from skills.nodes.sequence import undo_depth
from skills.nodes.steps import Step, StepFailure, StepRunner, at_height, joint_goal, yaw_of
from skills.nodes.take_out import (
    absent_from_cells,
    set_down_centres,
    take_out_all_order,
    take_out_plan,
    take_out_steps,
)
from skills.recovery import RecoveryBudget, Remedy, choose_remedy, disturbs_assembly, rejects_on_take_out
from trees.engine import Condition, Param, Port, StatefulAction, Status, register_node
from world_model.failures import Failure, FailureCategory
from world_model.robot.tooling import RG2
from world_model.state import OperatorCommand, PieceLocation, set_down, take_out

TAKE_OUT_GRIP_STEP = 3  # index of the grip among take_out_steps: a failure before it leaves the piece in place
MAX_BACKTRACKS = 2  # dead ends undone per run by taking the last placed piece out again
SET_DOWN_SPOTS_TRIED = 20  # staging spots checked for a clear set-down, farthest from the other pieces first
SET_DOWN_PIECE_MARGIN = 0.01  # m: a set-down piece's cubes from the other pieces', beyond a cube's diagonal
MAX_SET_DOWNS = 3  # set-downs of a held piece started by one Recover (each cut short by a stop is started again)


def backtracks_so_far(remedies) -> int:
    """How many times this run took a piece out to leave a dead end (a take-out for a planning or sequence
    failure)."""
    return sum(1 for _, kind, remedy in remedies
               if remedy == Remedy.TAKE_OUT.value and kind.split("/")[0] in ("planning", "sequence"))


def backtrack_letters(layout, assembly, grids) -> tuple[str, ...]:
    """The placed pieces to take out of a dead end, the last placed first (`sequence.undo_depth` on the rests seen
    now, pieces not seen planned as unknown); empty when no depth gives a full build (undoing would only
    repeat it: trial seed 20173, T balanced on an edge at 45 deg, had no plan even from an empty assembly)."""
    missing = relaxations(assembly, grids, None)[0][0]
    placed = [(p.letter, p.cells) for p in assembly.placed]
    depth = undo_depth(assembly.figure_cells, placed, grids, layout, unknown=missing)
    return () if depth is None else tuple(letter for letter, _ in reversed(placed[-depth:]))


RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE


def free_spots(area, occupied_xy: np.ndarray, margin: float, step: float = 0.02) -> list[tuple[float, float]]:
    """The grid points of `area` (shrunk by `margin`, `step` apart), farthest from every occupied point first
    (the area's centre alone when nothing is occupied)."""
    cx, cy = area.center
    if len(occupied_xy) == 0:
        return [(float(cx), float(cy))]
    hx, hy = area.size[0] / 2 - margin, area.size[1] / 2 - margin
    xs = np.arange(cx - hx, cx + hx + 1e-9, step)
    ys = np.arange(cy - hy, cy + hy + 1e-9, step)
    grid = np.array([(x, y) for x in xs for y in ys])
    d = np.min(np.linalg.norm(grid[:, None] - occupied_xy[None], axis=2), axis=1)
    return [(float(x), float(y)) for x, y in grid[np.argsort(-d, kind="stable")]]


def free_spot(area, occupied_xy: np.ndarray, margin: float, step: float = 0.02) -> tuple[float, float]:
    """The point of `area` (shrunk by `margin`) farthest from every occupied point."""
    return free_spots(area, occupied_xy, margin, step)[0]


def cubes_apart(centres: np.ndarray, others: np.ndarray, cube_size: float, margin: float) -> bool:
    """Whether every cube of `centres` keeps `margin` from every cube of `others`, whatever their yaws (centre
    distances of at least a cube's diagonal plus the margin)."""
    if len(centres) == 0 or len(others) == 0:
        return True
    distance = np.linalg.norm(np.asarray(centres)[:, None] - np.asarray(others)[None], axis=2)
    return bool(distance.min() >= cube_size * np.sqrt(2.0) + margin)


def set_down_grasp_z(pick_z: float, support_z: float | None, floor: float, flip: bool, cube_size: float) -> float:
    """Base-frame TCP height that sets a held piece down on the table at `floor` as high in the grip as it was
    picked `pick_z` from its support at `support_z` (the table when None; the stand's top for a pick from it).
    It was the height above the support alone: on a table 6 mm up (seed 71296) the fingers met the table."""
    support = floor if support_z is None else support_z
    height = floor + pick_z - support
    # A flip cut short may have tilted the tool: the piece can pivot about the closing axis and hang lower than
    # it was gripped, so it is released a cube higher (place_one stopped mid-tilt: V pressed into the table).
    return height + (cube_size if flip else 0.0)


def held_set_down_centres(pick_tcp: np.ndarray, centres_at_pick: np.ndarray, down_tcp: np.ndarray, floor: float,
                          cube_size: float) -> np.ndarray:
    """Where a held piece's cubes rest once it is released with the TCP at `down_tcp` (dead reckoning: rigid in
    the grip since the pick at `pick_tcp`, where they were `centres_at_pick`), dropped onto the table at `floor`."""
    in_hand = (np.asarray(centres_at_pick, dtype=float) - pick_tcp[:3, 3]) @ pick_tcp[:3, :3]
    centres = in_hand @ down_tcp[:3, :3].T + down_tcp[:3, 3]
    centres[:, 2] += floor + cube_size / 2 - float(np.min(centres[:, 2]))
    return centres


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
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, FAILURES_IO, PLAN_IO, PIECES_IO, ASSEMBLY_IO, OPERATOR_IO, MAP_IO)

    def on_start(self) -> Status:
        """Choose the remedy and start it."""
        cell = cell_of(self)
        self.giving_up = False
        self.gripper_retried = False
        self._set_down_booking = None  # (letter, cube centres) of a held piece being set down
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
        self.budget = budget
        placed = failure.piece is not None and failure.piece in self.read("assembly").placed_letters
        self.remedy = choose_remedy(failure, earlier, budget, piece_placed=placed, placements_left=True,
                                    handled=len(failures.remedies))
        assembly = self.read("assembly")
        backtrack = (self.remedy in (Remedy.WAIT_FOR_OPERATOR, Remedy.GIVE_UP) and assembly.placed
                     and failure.category in (FailureCategory.PLANNING, FailureCategory.SEQUENCE)
                     and backtracks_so_far(failures.remedies) < MAX_BACKTRACKS
                     and len(failures.remedies) + 1 <= budget.per_run)
        grids = table_grids(self.read("pieces"), assembly, cell.layout.table_height)
        undo = backtrack_letters(cell.layout, assembly, grids) if backtrack else ()
        backtrack = bool(undo)
        on_stand_now = stand_piece(grids, cell.layout, cell.layout.table_height)
        self.stand_queue: list[str] = []
        tilted = tilted_letters(self.read("pieces").estimates, grids)
        if (wants_righting(failure, tilted, rightings_so_far(failures.remedies))
                and len(failures.remedies) + 1 <= budget.per_run):
            # A tilted piece is only ever planned as doubted, which never goes next: square it first.
            self.remedy = Remedy.RIGHT
            self.stand_queue = [tilted[0]]
            backtrack = False
        elif (wants_stand_cleared(failure, on_stand_now, stand_clears_so_far(failures.remedies))
                and len(failures.remedies) + 1 <= budget.per_run):
            # Cheaper than undoing a placement, and the chooser already tried letting the stand piece wait.
            self.remedy = Remedy.CLEAR_STAND
            self.stand_queue = [on_stand_now]
            backtrack = False
        in_footprint = pieces_in_footprint(grids, assembly.placed_letters, assembly_area(cell.layout))
        if (self.remedy not in (Remedy.CLEAR_STAND, Remedy.RIGHT) and len(failures.remedies) + 1 <= budget.per_run
                and wants_footprint_cleared(failure, in_footprint, footprint_clears_so_far(failures.remedies))):
            # What lies in the footprint blocks the transfers around it; lifting it out comes before any other
            # remedy (the cycle then plans it from the staging area like any other piece).
            self.remedy = Remedy.CLEAR_FOOTPRINT
            self.stand_queue = list(in_footprint)
            backtrack = False
        on_table = [k for k in grids if k != on_stand_now and k not in in_footprint]
        if (self.remedy not in (Remedy.CLEAR_STAND, Remedy.CLEAR_FOOTPRINT, Remedy.RIGHT)
                and len(failures.remedies) + 1 <= budget.per_run
                and wants_relocation(failure, earlier, on_table, relocations_so_far(failures.remedies))):
            # Before giving up on a piece: set down elsewhere, its motions have other joint solutions.
            self.remedy = Remedy.RELOCATE
            self.stand_queue = [failure.piece]
            backtrack = False
        if backtrack:
            # A dead end (no placement of what is left works): undo as many of the last placements as it takes
            # for a full build from the rests seen now (not just the last one: its placement was often forced)
            # and forbid the first of them as the next step, so the chooser builds on differently; bounded by
            # MAX_BACKTRACKS.
            first = next(p for p in assembly.placed if p.letter == undo[-1])
            plan.rejected.add((first.letter, first.cells))
            self.remedy = Remedy.TAKE_OUT
        failures.remedies.append((self.clock.now(), f"{failure.category.value}/{failure.kind}", self.remedy.value))
        failures.pending = None
        self.runner = None
        self.take_out_queue: list[str] = []
        self.taking_out: tuple | None = None
        self.resume_at = self.clock.now() + (self.params["stop_wait"] if self.remedy is Remedy.WAIT_AND_RETRY else 0.0)
        holding = cell.gripper.object_detected()
        self.set_downs = 0
        self.interrupted = False  # a set-down or release was cut short by an operator stop
        if holding and self.remedy is not Remedy.WAIT_AND_RETRY:
            self.set_downs = 1
            self.runner = StepRunner(cell, self._set_down_steps(cell), self.clock.now())
        elif failure.category is FailureCategory.GRASP and failure.kind == "miss":
            self.runner = StepRunner(cell, self._release_steps(cell), self.clock.now())
        if self.remedy is Remedy.GIVE_UP:
            return self._finish_give_up()
        if self.remedy is Remedy.OTHER_PLACEMENT and plan.placement is not None:
            plan.rejected.add((plan.placement.letter, plan.placement.cells))
        # Every piece the same Verify found off its cells (Recover handles the worst; the others are off too).
        self.off = set() if backtrack else {
            f.piece for f in failures.history if f.time == failure.time and f.category is FailureCategory.PLACEMENT
            and f.kind == "misaligned"}
        self.absent = {f.piece for f in failures.history if f.piece in self.off and f.time == failure.time
                       and absent_from_cells(f.message)}
        if self.remedy is Remedy.TAKE_OUT:
            letter = assembly.placed[-1].letter if backtrack else failure.piece
            placement = next((p for p in assembly.placed if p.letter == letter), None)
            if not backtrack and placement is not None and rejects_on_take_out(failure, earlier):
                plan.rejected.add((letter, placement.cells))
            # The worst piece first, then every other piece the same Verify found off its cells (a backtrack:
            # the placements to undo, the last first).
            off_too = [f.piece for f in failures.history if f.piece in self.off and f.time == failure.time]
            letters = list(dict.fromkeys([letter, *off_too, *(undo if backtrack else ())]))
            self.take_out_queue = list(take_out_all_order(cell.layout, assembly, letters, self.read("map").table_z))
        if self.remedy is Remedy.WAIT_FOR_OPERATOR:
            self.read("operator").waiting_for = "retry"
        return self.on_running()

    def _finish_give_up(self) -> Status:
        """Giving up: still make the gripper safe first (a release after a miss, a set-down), then FAILURE."""
        self.giving_up = True
        return self.on_running() if self.runner is not None else FAILURE

    def _release_steps(self, cell) -> list[Step]:
        """Open the gripper where it is and rise to the transport height (after a grasp miss the fingers may
        still hold a piece the sensor does not feel; opening at the pick leaves it where it lay)."""
        plan, m = self.read("plan"), cell.motion
        tcp = cell.kin().fk(cell.arm.joint_positions())
        width = plan.grasp.width if plan.grasp is not None else cell.gripper.width()
        open_width = min(width + 2 * m.finger_clearance, RG2.stroke_max)
        high = cell.layout.table_height + m.transport_height
        self._set_down_booking = None
        return [Step("release", "open", width=open_width),
                Step("rise", "line", tcp=at_height(tcp, max(high, tcp[2, 3])))]

    def _start_take_out(self, cell) -> Status | None:
        """Plan and start taking the next queued piece out; None when started or nothing is left, else the
        status when it cannot be done (the operator must help)."""
        assembly = self.read("assembly")
        table_z = self.read("map").table_z
        floor = cell.layout.table_height if table_z is None else table_z
        while self.take_out_queue:
            letter = self.take_out_queue.pop(0)
            if letter not in assembly.placed_letters:
                continue
            if letter in self.absent:
                take_out(assembly, self.read("pieces"), letter, None, self.clock.now())  # nothing there to grip
                continue
            plan = take_out_plan(cell.layout, assembly, letter, table_z)
            spot = self._staging_spot(cell, letter)
            steps = None if plan is None else self._reachable_steps(cell, plan, spot, floor)
            if steps is None:
                return self._ask_operator(f"no grasp takes {letter} out of the assembly")
            self.taking_out = (letter, set_down_centres(plan, spot, floor), False)
            self.runner = StepRunner(cell, steps, self.clock.now())
            return None
        return None

    def _start_stand_clear(self, cell) -> None:
        """Start setting the piece on the stand down on a free staging spot (nothing happens when it has no
        grasp or no reachable one: the next cycle looks again and the budgets bound the loop)."""
        letter = self.stand_queue.pop(0)
        pieces = self.read("pieces")
        table_z = self.read("map").table_z
        floor = cell.layout.table_height if table_z is None else table_z
        if self.remedy is Remedy.RIGHT:
            found = self._righting_steps(cell, letter, floor)
            if found is None:
                return
            plan, spot, steps = found
        else:
            grid = table_grids(pieces, self.read("assembly"), cell.layout.table_height).get(letter)
            plans = [] if grid is None else stand_clear_plans(letter, grid)
            # A relocated piece goes away from where it lies as well: the point is a new rest.
            spot = self._staging_spot(cell, letter, away_from_itself=self.remedy is Remedy.RELOCATE)
            found = self._clear_pick(cell, letter, plans, spot, floor)
            if found is None:
                return
            plan, steps = found
        self.taking_out = (letter, set_down_centres(plan, spot, floor), True)
        self.runner = StepRunner(cell, steps, self.clock.now())

    def _staging_spot(self, cell, letter: str, away_from_itself: bool = False) -> tuple[float, float]:
        """The free staging spot farthest from every other piece believed on the table (and from `letter`
        itself with `away_from_itself`)."""
        pieces = self.read("pieces")
        known = [e.cube_centres[:, :2] for k, e in pieces.estimates.items()
                 if e.location is PieceLocation.ON_TABLE and (k != letter or away_from_itself)
                 and len(e.cube_centres)]
        occupied = np.concatenate(known) if known else np.zeros((0, 2))
        return free_spot(cell.layout.staging, occupied, margin=0.06)

    def _righting_steps(self, cell, letter: str, floor: float) -> tuple | None:
        """(plan, spot, take-out steps) of the first righting of tilted `letter` whose pick has an IK solution
        above it and whose open gripper at the pick touches nothing; failing that, of the first turn (a set-down
        half round, still tilted, away from where it lies); None when there is neither."""
        estimate = self.read("pieces").estimates.get(letter)
        if estimate is None:
            return None
        centres, cube = estimate.cube_centres, estimate.cube_size
        # The turn is planned only when no righting can start where the piece lies.
        for make_plans, away in ((lambda: righting_plans(letter, centres, cube, floor), False),
                                 (lambda: turning_plans(letter, centres, cube), True)):
            spot = self._staging_spot(cell, letter, away_from_itself=away)
            found = self._clear_pick(cell, letter, make_plans(), spot, floor, or_reachable=False)
            if found is not None:
                return found[0], spot, found[1]
        return None

    def _clear_pick(self, cell, letter: str, plans, spot, floor: float, or_reachable: bool = True) -> tuple | None:
        """(plan, take-out steps) of the first plan and closing direction whose pick is reachable and whose open
        gripper there keeps PICK_PIECE_MARGIN from the other pieces; failing that, the first that touches nothing;
        failing that (with `or_reachable`), the first reachable one; else None. A relocation took the first run
        alone: on seed 70121 it drove a finger 2.5 mm into Z beside V."""
        scene = flip_scene(self.read("pieces"), self.read("assembly"), cell.layout, letter, floor)
        q_now = cell.arm.joint_positions()
        candidates = []
        for plan in plans:
            half_open = min(plan.transfer.width / 2 + cell.motion.finger_clearance, RG2.stroke_max / 2)
            for flip in (False, True):
                steps = take_out_steps(plan, spot, floor, cell.motion, closing_flip=flip)
                q_above = joint_goal(cell, steps[1].tcp, q_now, any_closing_direction=False)[0]
                if q_above is None:
                    continue
                if pick_is_clear(cell, steps[2].tcp, q_above, half_open, scene):
                    return plan, steps
                candidates.append((plan, steps, q_above, half_open))
        # Seed 72000: A tilted 45 deg beside L had one righting, clear at zero margin only; refused three times,
        # the run gave up.
        for plan, steps, q_above, half_open in candidates:
            if pick_is_clear(cell, steps[2].tcp, q_above, half_open, scene, piece_margin=0.0):
                return plan, steps
        return candidates[0][:2] if or_reachable and candidates else None

    @staticmethod
    def _reachable_steps(cell, plan, spot, floor) -> list[Step] | None:
        """take_out_steps for `plan` with the closing direction that has an IK solution above the piece."""
        q_now = cell.arm.joint_positions()
        for flip in (False, True):
            candidate = take_out_steps(plan, spot, floor, cell.motion, closing_flip=flip)
            if joint_goal(cell, candidate[1].tcp, q_now, any_closing_direction=False)[0] is not None:
                return candidate
        return None

    def _ask_operator(self, why: str) -> Status:
        """The take-out cannot go on: wait for the operator (FAILURE when none can answer)."""
        self.take_out_queue = []
        self.remedy = Remedy.WAIT_FOR_OPERATOR
        self.read("failures").remedies.append((self.clock.now(), "placement/misaligned", Remedy.WAIT_FOR_OPERATOR.value
                                               if self.budget.operator_available else Remedy.GIVE_UP.value))
        self.why = why
        if not self.budget.operator_available:
            return FAILURE
        self.read("operator").waiting_for = "retry"
        return RUNNING

    def _take_out_ended(self, outcome) -> Status | None:
        """Book the piece just handled: set down (on the table, dead reckoning), not found at the grip (its
        location unknown: the next look searches), or left in place when the motion failed before the grip."""
        letter, centres, from_stand = self.taking_out
        self.taking_out = None
        assembly, pieces = self.read("assembly"), self.read("pieces")
        if not isinstance(outcome, StepFailure):
            if from_stand:
                set_down(pieces, letter, centres, self.clock.now())
            else:
                take_out(assembly, pieces, letter, centres, self.clock.now())
            return None
        index = self._failed_index
        if index < TAKE_OUT_GRIP_STEP:
            if not from_stand and letter in self.off:
                # Known off its cells: building on it fails again (the same piece reported misplaced after
                # every take-out); as not seen, the next look finds it where it really lies.
                take_out(assembly, pieces, letter, None, self.clock.now())
            self.take_out_queue = []  # the piece is still where it was; the next cycle goes on from there
            return None
        if from_stand:
            pieces.set_location(letter, PieceLocation.UNKNOWN)
        else:
            take_out(assembly, pieces, letter, None, self.clock.now())
        self.take_out_queue = []
        cell = cell_of(self)
        if cell.gripper.object_detected():
            self.runner = StepRunner(cell, self._set_down_steps(cell), self.clock.now())
        else:
            self.runner = StepRunner(cell, self._release_steps(cell), self.clock.now())
        return None

    def _set_down_steps(self, cell) -> list[Step]:
        """Put a held piece down on a free spot of the staging area at its grasp height."""
        plan, pieces = self.read("plan"), self.read("pieces")
        m = cell.motion
        tcp = cell.kin().fk(cell.arm.joint_positions())
        table_z = self.read("map").table_z
        floor = cell.layout.table_height if table_z is None else table_z
        grasp_height = tcp[2, 3] - 0.02
        if plan.grasp is not None:
            grasp_height = set_down_grasp_z(plan.grasp.pick_tcp[2, 3], plan.grasp.support_z, floor,
                                            plan.grasp.kind == "flip", cell.layout.cube_size)
        known = [e.cube_centres[:, :2] for e in pieces.estimates.values() if e.location is PieceLocation.ON_TABLE]
        occupied = np.concatenate(known) if known else np.zeros((0, 2))
        high = cell.layout.table_height + m.transport_height
        open_width = min(cell.gripper.width() + 2 * m.finger_clearance, RG2.stroke_max)
        held = pieces.estimates.get(plan.grasp.letter) if plan.grasp is not None else None
        if held is None or held.location is not PieceLocation.IN_GRIPPER or not len(held.cube_centres):
            held = None
        spots = free_spots(cell.layout.staging, occupied, margin=0.05)
        down, centres = self._clear_set_down(cell, spots, held, grasp_height + m.release_clearance, yaw_of(tcp),
                                             high, open_width / 2, floor)
        # Booked where it goes down (seed 91000: Z, set down after a failed insertion and never booked, had L set
        # down on top of it by the take-out that followed; neither was recognised again and both were lost).
        self._set_down_booking = None if held is None else (held.letter, centres)
        return [
            Step("lift_out", "line", tcp=at_height(tcp, max(high, tcp[2, 3]))),
            Step("to_set_down", "joint", tcp=at_height(down, high)),
            Step("set_down", "line", tcp=down),
            Step("release", "open", width=open_width),
            Step("retract", "line", tcp=at_height(down, high)),
        ]

    def _clear_set_down(self, cell, spots, held, release_z: float, yaw: float, high: float, half_open: float,
                        floor: float, tries: int = SET_DOWN_SPOTS_TRIED) -> tuple[np.ndarray, np.ndarray | None]:
        """The release pose over the first of `spots` where the open gripper keeps PICK_PIECE_MARGIN from the other
        pieces and the held piece's cubes (dead reckoning) a margin from theirs, with those cubes (None without a
        held estimate); the first spot when none does. The farthest spot alone put the housing onto a T standing
        86 mm away (seed 91251)."""
        letter = held.letter if held is not None else ""
        contents = flip_scene(self.read("pieces"), self.read("assembly"), cell.layout, letter, floor)
        others = np.concatenate(list(contents.table_pieces.values())) if contents.table_pieces else np.zeros((0, 3))
        plan, q_now = self.read("plan"), cell.arm.joint_positions()
        first = None
        for x, y in spots[:tries]:
            down = top_down_pose(np.array([x, y, release_z]), yaw)
            centres = None if held is None else held_set_down_centres(plan.grasp.pick_tcp, held.cube_centres, down,
                                                                       floor, held.cube_size)
            first = first or (down, centres)
            if centres is not None and not cubes_apart(centres, others, held.cube_size, SET_DOWN_PIECE_MARGIN):
                continue
            q_above = joint_goal(cell, at_height(down, high), q_now, any_closing_direction=False)[0]
            if q_above is not None and pick_is_clear(cell, down, q_above, half_open, contents):
                return down, centres
        return first

    def on_running(self) -> Status:
        """Finish the set-down, then the remedy."""
        cell, plan = cell_of(self), self.read("plan")
        if self.runner is not None:
            outcome = self.runner.poll(self.clock.now())
            if outcome == "running":
                return RUNNING
            plan.trajectory_length += self.runner.tcp_travel
            self._failed_index = self.runner.index
            failed_step = self.runner.current.name if self.runner.current is not None else ""
            self.runner = None
            if self.taking_out is not None:
                self._take_out_ended(outcome)
                if self.runner is not None:
                    return RUNNING
            elif isinstance(outcome, StepFailure):
                if outcome.code == "operator_stop" and self.clock.now() - self.resume_at < 30.0:
                    # Still stopped: wait a little longer and make the gripper safe then.
                    self.resume_at = self.clock.now() + self.params["stop_wait"]
                    self.interrupted = True
                    return RUNNING
                if not self.gripper_retried:
                    # One more try from where the arm stopped (a transient driver fault must not end the run).
                    # A set-down blocked on its way down has put the piece on the table early (it slid in the
                    # grip, e.g. stopped mid-tilt): open where it is instead of pressing it down again.
                    self.gripper_retried = True
                    holding = cell.gripper.object_detected()
                    steps = self._set_down_steps(cell) if holding and failed_step != "set_down" \
                        else self._release_steps(cell)
                    self.runner = StepRunner(cell, steps, self.clock.now())
                    return RUNNING
                self.read("failures").remedies.append((self.clock.now(), "execution/driver_error", Remedy.GIVE_UP.value))
                return FAILURE
            elif plan.grasp is not None and plan.grasp.letter in self.read("pieces").estimates \
                    and self.read("pieces").estimates[plan.grasp.letter].location is PieceLocation.IN_GRIPPER:
                booking = self._set_down_booking
                if booking is not None and booking[0] == plan.grasp.letter:
                    set_down(self.read("pieces"), *booking, self.clock.now())
                else:
                    self.read("pieces").set_location(plan.grasp.letter, PieceLocation.UNKNOWN)
        if getattr(self, "giving_up", False):
            return FAILURE
        if self.take_out_queue:
            status = self._start_take_out(cell)
            if status is not None and status is not RUNNING:
                return status
            if self.runner is not None:
                return RUNNING
        if getattr(self, "stand_queue", None):
            self._start_stand_clear(cell)
            if self.runner is not None:
                return RUNNING
        if self.clock.now() < self.resume_at - 1e-9:
            return RUNNING
        holding = cell.gripper.object_detected()
        if (holding or self.interrupted) and self.runner is None and self.set_downs < MAX_SET_DOWNS:
            # Never hand back with a piece in the gripper, whatever the remedy: a set-down (or release) cut short
            # by an operator stop is done again once motion is allowed (a 1.5 s stop mid-transport, classified as
            # the arm's driver error, used to end Recover holding V; the next look carried it and the run gave up).
            self.set_downs += 1
            self.interrupted = False
            steps = self._set_down_steps(cell) if holding else self._release_steps(cell)
            self.runner = StepRunner(cell, steps, self.clock.now())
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


@register_node
class AssemblyMayBeDisturbed(Condition):
    """SUCCESS once after failures that may have moved placed pieces (a slip, an arm stopped mid-motion, a
    blocked insertion), while pieces are placed: put it before a Verify so the next cycle checks the built part
    before building on a piece knocked off its cells (faults_demo seed 7: V knocked 22 mm, then Z lowered onto
    it)."""

    PORTS: ClassVar[tuple[Port, ...]] = (FAILURES_IO, ASSEMBLY_IO)

    def check(self) -> bool:
        """Whether a failure since the last check may have disturbed the assembly (each failure weighed once)."""
        failures = self.read("failures")
        fresh = failures.history[failures.assembly_rechecked:]
        failures.assembly_rechecked = len(failures.history)
        return bool(self.read("assembly").placed) and any(disturbs_assembly(f) for f in fresh)
