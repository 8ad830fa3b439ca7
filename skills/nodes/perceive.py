"""Perceive (look at the staging area and update the piece estimates), Verify (look at the assembly and
check the placed piece) and CalibrateHandEye (install the camera extrinsics)."""

from __future__ import annotations

import inspect
from dataclasses import replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from skills.nodes.base import (
    ASSEMBLY_IN,
    ASSEMBLY_IO,
    CELL,
    FAILURES_IO,
    MAP_IO,
    PIECES_IO,
    PLAN_IO,
    cell_of,
    report,
)
from skills.nodes.geometry import Cell, assembly_point, cells_beside_figure, measured_offset, stray_owner
from skills.nodes.look import camera_mounting, capture_view, jumped_letters, update_estimates, view_tcp
from skills.nodes.steps import Step, StepFailure, StepRunner, at_height
from trees.engine import Param, Port, StatefulAction, Status, register_node
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.robot.tooling import RG2
from world_model.state import PieceLocation

RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE
# Azimuths (deg) of the oblique staging views: from the robot's side and from the far side, both reachable.
OBLIQUE_AZIMUTHS = (260.0, 140.0)
VERIFY_AZIMUTHS = (210.0,)  # the oblique view of the assembly, from the robot's side
# A top view from the view height sees about this far (m) around its target without the gripper in the way.
LAST_SEEN_COVERED = 0.08
# Azimuth offsets (deg) of the stand's oblique view from the direction towards the robot base, tried in order:
# straight from the base the wrist passes over the shoulder axis (singular: cube seed 7's T, standing tall on
# the stand, was then seen from above only and fitted as Z), 30 deg either side is reachable.
STAND_OBLIQUE_OFFSETS = (30.0, -30.0, 60.0)


GRASP_LIKE_COS = 0.9  # cos of the largest tilt of the tool axis from straight down in a grasp-like pose (26 deg)


class _Look(StatefulAction):
    """Move the camera above a point (or to a camera pose), settle, capture; more views while `next_target`
    asks for them; then act on all the views."""

    _optional = False  # whether the view under way may be skipped when the arm cannot reach it
    _fallbacks: list = []  # camera poses to try instead of the view under way when the arm cannot reach it

    def _look_target(self) -> tuple[float, float]:
        raise NotImplementedError

    def _go_to(self, target: tuple[float, float] | np.ndarray | list[np.ndarray], optional: bool = False) -> None:
        # A target is a point on the table to look down at from the view height, a 4x4 camera pose, or a list
        # of camera poses: the first the arm reaches is taken.
        self._fallbacks = []
        if isinstance(target, list):
            target, self._fallbacks = target[0], list(target[1:])
        self._targets.append(target)
        self._optional = optional
        cell = cell_of(self)
        mounting = camera_mounting(cell, self.read("map"))
        if isinstance(target, np.ndarray):
            tcp = target @ np.linalg.inv(mounting)
            tcp[:3, 3] += tcp[:3, 2] * RG2.flange_to_tcp
        else:
            tcp = view_tcp(cell, target, cell.motion.view_height, mounting)
        steps = [Step("to_view", "joint", tcp=tcp, any_closing_direction=False), Step("settle", "dwell", seconds=0.1)]
        here = cell.kin().fk(cell.arm.joint_positions()) if len(self._targets) == 1 else None
        clear_z = cell.layout.table_height + cell.motion.transport_height
        if here is not None and here[2, 3] < clear_z - 0.01 and here[2, 2] < -GRASP_LIKE_COS:
            # A joint move from low down sweeps the fingers sideways: after a take-out cut short beside the
            # assembly (cube seed 10038) the first view's move knocked P out. Rise straight up first. Only from a
            # grasp-like pose (tool pointing down): risen from a tilted calibration view, the arm could not reach
            # the first view without crossing a singularity (trial seeds 20013, 20016).
            steps.insert(0, Step("clear", "line", tcp=at_height(here, clear_z)))
        self.runner = StepRunner(cell, steps, self.clock.now())

    def on_start(self) -> Status:
        self._look_afresh()
        return self.on_running()

    def _look_afresh(self) -> None:
        """Drop the views so far and go to the first view again."""
        self.views: list = []
        self._targets: list[tuple[float, float]] = []
        for stale in ("_planned", "_searched"):
            self.__dict__.pop(stale, None)
        self._go_to(self._look_target())

    def on_running(self) -> Status:
        outcome = self.runner.poll(self.clock.now())
        if outcome == "running":
            return RUNNING
        unreachable = isinstance(outcome, StepFailure) and outcome.code in ("no_ik", "singular")
        if unreachable and self._fallbacks:
            self._targets.pop()
            self._go_to(list(self._fallbacks), self._optional)
            return RUNNING
        if isinstance(outcome, StepFailure) and not (self._optional and unreachable):
            report(self, outcome.code, outcome.message)
            return FAILURE
        self.read("plan").trajectory_length += self.runner.tcp_travel
        if not isinstance(outcome, StepFailure):
            self.views.append(capture_view(cell_of(self), camera_mounting(cell_of(self), self.read("map"))))
        following = self.next_target()
        if following is not None:
            target, optional = following
            self._go_to(target, optional)
            return RUNNING
        return self.after_capture(self.views)

    def next_target(self) -> tuple[tuple[float, float] | np.ndarray, bool] | None:
        """Another view after the views so far, and whether it may be skipped when the arm cannot reach it
        (None: done)."""
        return None

    def on_halted(self) -> None:
        self.runner.halt()

    def after_capture(self, view) -> Status:
        raise NotImplementedError


@register_node
class Perceive(_Look):
    """Looks at the staging area and updates world.pieces for every piece not placed or held."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("min_pieces", int, 1, doc="FAILURE when fewer pieces still to place are seen"),
        Param("search", bool, True, doc="when pieces are missing, also look around the assembly and the regrasp area"),
        Param("oblique_views", int, 2, doc="oblique views of the staging area taken one by one while pieces are missing"),
        Param("first_look_obliques", bool, True, doc="before the first placement, take the first oblique view even "
              "when every piece is seen"),
        Param("confirm", bool, True, doc="look again when a resting piece seems to have jumped (its detection is "
                                         "gated out of its track) before trusting the new pose"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, PIECES_IO, ASSEMBLY_IN, MAP_IO, PLAN_IO, FAILURES_IO)

    def on_start(self) -> Status:
        self._confirming = False
        return super().on_start()

    def _look_target(self) -> tuple[float, float]:
        return cell_of(self).layout.staging.center

    def _letters(self) -> tuple[str, ...]:
        placed = set(self.read("assembly").placed_letters)
        return tuple(k for k in PIECE_LETTERS if k not in placed)

    def _observe(self, views) -> list:
        """The observer's detections of the pieces still to place; the camera observer also searches above
        the assembly built so far (a piece knocked or dropped onto it lies there)."""
        cell, letters = cell_of(self), self._letters()
        top = self._assembly_top()
        accepts = inspect.signature(cell.observer.observe).parameters
        # Observers without the search inside the assembly's footprint (the test oracle) take the plain call. The
        # footprint is searched even before the first placement: a piece mistaken for another may be set down there.
        if "placed_centres" in accepts:
            return cell.observer.observe(views, letters, assembly_top=top, placed_centres=self._placed_centres())
        if top is not None and "assembly_top" in accepts:
            return cell.observer.observe(views, letters, assembly_top=top)
        return cell.observer.observe(views, letters)

    def _placed_centres(self) -> np.ndarray:
        # The planned cube centres (base frame) of every piece placed so far.
        cell, table_z = cell_of(self), self.read("map").table_z
        return np.array([assembly_point(cell.layout, c, table_z) for p in self.read("assembly").placed
                         for c in p.cells]).reshape(-1, 3)

    def _assembly_top(self) -> float | None:
        # The highest planned cube top of the pieces placed so far (base z), at least the fixture's top.
        cell, assembly = cell_of(self), self.read("assembly")
        if not assembly.placed:
            return None
        table_z = self.read("map").table_z
        floor = cell.layout.table_height if table_z is None else table_z
        tops = [assembly_point(cell.layout, c, table_z)[2] + cell.layout.cube_size / 2
                for p in assembly.placed for c in p.cells]
        return max(max(tops), floor + cell.layout.fixture_height)

    def next_target(self) -> tuple[tuple[float, float] | np.ndarray, bool] | None:
        """After the staging view: the regrasp stand when a piece is believed on it; oblique views of the staging
        area while pieces are still missing (a top view does not see the side faces that tell tall pieces
        apart); then the assembly's surroundings, the regrasp area (the stand stands in it) and where each
        missing piece was last seen."""
        layout = cell_of(self).layout
        stand = layout.regrasp_stand.center
        if not hasattr(self, "_planned"):
            self._planned: list[tuple[tuple[float, float] | list[np.ndarray], bool]] = []
            self._obliques = list(self._oblique_poses())
            if self.read("pieces").at(PieceLocation.ON_STAND):
                self._planned += [(stand, False), (self._stand_oblique(), True)]
            first_look = self.params["first_look_obliques"] and not self.read("assembly").placed
            # A second look adds the oblique view: seed 81144's top view read an upright V mirrored (which of its
            # two upper cubes stands on the table) twice; the oblique sees the gap under the overhang.
            if (first_look or self._confirming) and self._obliques:
                self._planned.append((self._obliques.pop(0), True))
        if self._planned:
            return self._planned.pop(0)
        missing: set[str] = set()
        if self._obliques or (self.params["search"] and not getattr(self, "_searched", False)):
            letters = self._letters()
            try:
                seen = {o.letter for o in self._observe(self.views)}
            except RuntimeError:
                return None
            missing = set(letters) - seen
            if not missing:
                return None
            if self._obliques:
                return self._obliques.pop(0), True
        if not self.params["search"] or getattr(self, "_searched", False):
            return None
        self._searched = True
        centre = layout.cell_center((1, 1, 0))
        self._planned = [] if self._looked_at(stand) else [(layout.regrasp.center, False),
                                                           (self._stand_oblique(), True)]
        self._planned += [(spot, True) for spot in self._last_seen_spots(missing)]
        return (centre[0] - 0.05, centre[1]), False

    def _stand_oblique(self) -> list[np.ndarray]:
        """Oblique camera poses at the regrasp stand's top from the robot's side, to try in order: from straight
        above, a piece standing tall on the stand shows its top and lower faces as fragments (cube seeds
        5026-5036)."""
        from skills.perception.viewpoints import inspection_poses

        layout = cell_of(self).layout
        table_z = self.read("map").table_z
        stand = layout.regrasp_stand
        top = np.array([*stand.center, (layout.table_height if table_z is None else table_z) + stand.height])
        azimuth = float(np.degrees(np.arctan2(-top[1], -top[0])))  # towards the robot base
        return [inspection_poses(top, 1, 0.45, 35.0, azimuths=(azimuth + offset,), top_offsets=())[0]
                for offset in STAND_OBLIQUE_OFFSETS]

    def _last_seen_spots(self, missing: set[str]) -> list[tuple[float, float]]:
        """Top-view targets where missing pieces were last seen, leaving out those within LAST_SEEN_COVERED of
        a view already planned or taken (a piece knocked during a grasp usually lies near where it was)."""
        layout, pieces = cell_of(self).layout, self.read("pieces")
        centre = layout.cell_center((1, 1, 0))
        covered = [np.asarray(t, dtype=float) for t in self._targets if isinstance(t, tuple)]
        covered += [np.array([centre[0] - 0.05, centre[1]]), np.asarray(layout.regrasp.center, dtype=float)]
        spots = []
        for letter in sorted(missing):
            estimate = pieces.estimates.get(letter)
            if estimate is None or estimate.cube_centres is None or len(estimate.cube_centres) == 0:
                continue
            spot = np.asarray(estimate.cube_centres, dtype=float).mean(axis=0)[:2]
            if all(np.linalg.norm(spot - c) > LAST_SEEN_COVERED for c in covered):
                covered.append(spot)
                spots.append((float(spot[0]), float(spot[1])))
        return spots

    def _oblique_poses(self) -> list[np.ndarray]:
        from skills.perception.viewpoints import inspection_poses

        layout = cell_of(self).layout
        table_z = self.read("map").table_z
        target = np.array([*layout.staging.center, layout.table_height if table_z is None else table_z])
        count = self.params["oblique_views"]
        return inspection_poses(target, count, 0.55, 30.0, azimuths=OBLIQUE_AZIMUTHS, top_offsets=()) if count else []

    def _looked_at(self, target: tuple[float, float]) -> bool:
        return any(isinstance(t, tuple) and t == target for t in getattr(self, "_targets", []))

    def after_capture(self, views) -> Status:
        cell, pieces = cell_of(self), self.read("pieces")
        letters = self._letters()
        if not letters:
            return SUCCESS
        try:
            observations = self._observe(views)
        except RuntimeError as exc:
            report(self, "camera_no_data", f"perception failed: {exc}")
            return FAILURE
        if self.params["confirm"] and not self._confirming and jumped_letters(pieces, observations, self.clock.now()):
            # Seed 81059: one capture's 1-2 cm pose error (an injected fault) restarted six resting tracks there;
            # the next pick used it and three later placements were misaligned. A moved piece is seen moved again.
            self._confirming = True
            self._look_afresh()
            return RUNNING
        seen = update_estimates(pieces, observations, self.clock.now(), letters, cell.layout)
        world_map = self.read("map")
        world_map.views += 1
        bottoms = [float(np.min(o.cube_centres[:, 2])) - o.cube_size / 2 for o in observations
                   if o.letter in seen and pieces.estimates[o.letter].location is PieceLocation.ON_TABLE]
        if bottoms:
            world_map.table_z = float(np.median(bottoms))
        if len(seen) < min(self.params["min_pieces"], len(letters)):
            report(self, "piece_not_seen", f"saw {len(seen)} of the {len(letters)} pieces still to place")
            return FAILURE
        missing = sorted(set(letters) - set(seen))
        if missing:
            report(self, "piece_not_seen", f"pieces {', '.join(missing)} not seen on the table", missing[0])
            # Not fatal: the chooser works with what is seen; the failure stays in the history.
            self.read("failures").pending = None
        return SUCCESS


@register_node
class Verify(_Look):
    """Looks at the assembly and checks the whole of it: the last placed piece fills its cells within tolerance,
    and every piece placed before it is still in its cells (one `misplaced` symptom per piece off, worst first)."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("tolerance", float, 0.006, unit="m", doc="largest cube-centre error accepted"),
        Param("oblique", bool, True, doc="add an oblique view of the assembly to the top view"),
        Param("seen_through", float, 0.15, doc="fraction of an earlier piece's visible planned surface the views "
                                              "may see through before it counts as gone from its cells"),
        Param("max_stray_points", int, 60, doc="surface points the views may see inside cells no placed piece "
                                               "fills before the last placement counts as wrong"),
        Param("last_seen_through", float, 0.15, doc="fraction of the last piece's visible planned surface the views "
                                                   "may see through before its placement counts as another piece"),
        Param("confirm", bool, True, doc="look again before reporting a piece off its cells: one capture's missed "
                                         "or noisy detection made the skills take a piece in place out"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, ASSEMBLY_IO, PIECES_IO, PLAN_IO, MAP_IO, FAILURES_IO)

    def on_start(self) -> Status:
        self._confirming = False
        return super().on_start()

    def _look_target(self) -> tuple[float, float]:
        cell = cell_of(self)
        centre = cell.layout.cell_center((1, 1, 0))
        return centre[0], centre[1]

    def next_target(self) -> tuple[tuple[float, float] | np.ndarray, bool] | None:
        """One oblique view after the top view: from above, a piece shows mostly its top faces, and a fit to
        planes slides sideways (4-6 mm against the truth on cube seed 7); side faces pin it."""
        from skills.perception.viewpoints import inspection_poses

        if len(self._targets) > 1 or not self.params["oblique"]:
            return None
        layout = cell_of(self).layout
        table_z = self.read("map").table_z
        centre = np.array(layout.cell_center((1, 1, 0)))
        centre[2] = (layout.table_height if table_z is None else table_z) + layout.cube_size
        return inspection_poses(centre, 1, 0.45, 35.0, azimuths=VERIFY_AZIMUTHS, top_offsets=())[0], True

    def after_capture(self, views) -> Status:
        cell, assembly = cell_of(self), self.read("assembly")
        if not assembly.placed:
            return SUCCESS
        last = assembly.placed[-1]
        table_z = self.read("map").table_z
        expected = np.array([assembly_point(cell.layout, c, table_z) for c in last.cells])
        others = [assembly_point(cell.layout, c, table_z) for p in assembly.placed[:-1] for c in p.cells]
        observe_placed = getattr(cell.observer, "observe_placed", None)
        try:
            if observe_placed is not None:
                # The assembly is one connected blob: fit the placed piece where the plan put it, not by search.
                obs = observe_placed(views, last.letter, expected, np.array(others).reshape(-1, 3))
            else:
                obs = next((o for o in cell.observer.observe(views, (last.letter,)) if o.letter == last.letter), None)
            checks = self._assembly_checks(views, table_z)
            stray = self._stray_points(views, table_z)
        except RuntimeError as exc:
            report(self, "camera_no_data", f"verification failed: {exc}", last.letter)
            return FAILURE
        off: list[tuple[float, str, str]] = []
        if obs is None:
            off.append((float("inf"), last.letter, f"piece {last.letter} is not seen in the assembly"))
        else:
            got = np.asarray(obs.cube_centres)
            error = float(np.max(np.min(np.linalg.norm(expected[:, None] - got[None], axis=2), axis=1)))
            offset = measured_offset(cell.layout, last.cells, last.shift, got, table_z)
            if offset is not None:
                # The next insertions keep clear of where the piece is, not of where it was planned.
                assembly.placed[-1] = replace(last, measured_offset=offset)
            if error > self.params["tolerance"]:
                off.append((error, last.letter, f"piece {last.letter} is {1000 * error:.1f} mm off its cells"))
            elif checks and checks[-1].out_of_place(0.0, self.params["last_seen_through"]):
                # The fit can pass with the wrong piece in the cells when its cubes lie within the planned ones
                # (seed 40179: a V picked as B, 20 % of B's surface seen through; right pieces showed 0-9 %).
                off.append((self.params["tolerance"], last.letter,
                            f"piece {last.letter} fits its cells but the views see through "
                            f"{100 * checks[-1].seen_through_fraction:.0f} % of its visible planned surface: another "
                            f"piece than the planned one"))
        # A last piece off its cells lies on or against its neighbours, whose checks then see it instead of them
        # (seed 50104: T landed 12 mm high and B, P and Z, all within 5 mm, read "nothing of it is left"; taking
        # them out knocked A): only a neighbour whose own fit is off counts; the next Verify sees the rest.
        off += self._earlier_pieces_off(checks[:-1], fits_only=bool(off))
        # One symptom per piece: a piece already found off its cells leaves stray points too, and a second
        # `misplaced` would spend its take-out budget twice (seed 30124's Z, on top of its neighbours).
        if stray is not None and len(stray) >= self.params["max_stray_points"]:
            median = np.median(stray, axis=0)
            where = ", ".join(f"{1000 * v:.0f}" for v in median)
            # Matter beside an earlier piece only (seed 90271: L crept 8 mm after its Verify; its cube in an empty
            # cell was blamed on each newer piece in turn, nine take-outs, then the run gave up).
            owner = stray_owner([(p.letter, p.cells) for p in assembly.placed], self._stray_cell(median, table_z))
            blamed = last.letter if owner is None else owner
            if all(letter != blamed for _, letter, _ in off):
                why = ("another piece than the planned one, or a piece out of its cells" if blamed == last.letter
                       else f"beside {blamed} only: {blamed} out of its cells")
                off.append((self.params["tolerance"], blamed,
                            f"after placing {last.letter}: {len(stray)} surface points in cells that should be "
                            f"empty (median at {where} mm): {why}"))
        if not off:
            return SUCCESS
        if self.params["confirm"] and not self._confirming:
            # Seed 71287: a missed detection at Verify's capture (an injected fault) read L "not seen in the
            # assembly"; taking the placed L out cascaded into 14 collision refusals and a failed run.
            self._confirming = True
            self._look_afresh()
            return RUNNING
        # One symptom per piece off its cells, worst first; the worst stays the pending one Recover handles.
        off.sort(key=lambda item: -item[0])
        failures = [report(self, "misplaced", message, letter) for _, letter, message in off]
        self.read("failures").pending = failures[0]
        return FAILURE

    def _stray_cell(self, point: np.ndarray, table_z: float | None) -> Cell:
        """The figure cell, or cell beside the last piece outside the figure, whose centre is nearest `point`."""
        cell, assembly = cell_of(self), self.read("assembly")
        beside = cells_beside_figure(assembly.placed[-1].cells, assembly.figure_cells) if assembly.placed else ()
        candidates = [*assembly.figure_cells, *beside]
        centres = np.array([assembly_point(cell.layout, c, table_z) for c in candidates])
        return tuple(int(v) for v in candidates[int(np.argmin(np.linalg.norm(centres - point, axis=1)))])

    def _stray_points(self, views, table_z: float | None) -> np.ndarray | None:
        """The observer's surface points in the figure's cells that no placed piece should fill (None when the
        observer cannot tell)."""
        cell, assembly = cell_of(self), self.read("assembly")
        stray_points = getattr(cell.observer, "stray_points", None)
        if stray_points is None:
            return None
        occupied = assembly.occupied
        filled = [assembly_point(cell.layout, c, table_z) for c in occupied]
        # The cells beside the last piece outside the figure too: seed 70053's A, set into a V's cells with its
        # fourth cube beyond the figure's side, passed every check.
        beside = cells_beside_figure(assembly.placed[-1].cells, assembly.figure_cells) if assembly.placed else ()
        empty = [assembly_point(cell.layout, c, table_z)
                 for c in (*(c for c in assembly.figure_cells if c not in occupied), *beside)]
        return stray_points(views, np.array(filled).reshape(-1, 3), np.array(empty).reshape(-1, 3))

    def _assembly_checks(self, views, table_z: float | None) -> list:
        """check_assembly of every placed piece, the last one last (empty when the observer cannot tell)."""
        cell, assembly = cell_of(self), self.read("assembly")
        check_assembly = getattr(cell.observer, "check_assembly", None)
        if check_assembly is None or not assembly.placed:
            return []
        placed = [(p.letter, np.array([assembly_point(cell.layout, c, table_z) for c in p.cells]))
                  for p in assembly.placed]
        return check_assembly(views, placed)

    def _earlier_pieces_off(self, checks, fits_only: bool = False) -> list[tuple[float, str, str]]:
        """(how far, letter, message) for each piece placed before the last (`checks`, check_assembly's entries
        for them) that is no longer in its cells: the views see through enough of its planned surface; the
        message gives its fit's offset when a fit was possible (`fits_only`: only those)."""
        off = []
        for check in checks:
            if not check.out_of_place(self.params["tolerance"], self.params["seen_through"]):
                continue
            if fits_only and check.worst_cube_error is None:
                continue
            how = (f"its fit is {1000 * check.worst_cube_error:.1f} mm off its cells" if check.worst_cube_error
                   is not None else "nothing of it is left within 12 mm of its cells")
            off.append((check.worst_cube_error or 0.012, check.letter,
                        f"piece {check.letter} (placed earlier) is out of its cells: the views see through "
                        f"{100 * check.seen_through_fraction:.0f} % of its visible planned surface; {how}"))
        return off


# Where the calibration chessboard lies (m, base frame: the centre of its inner-corner grid). The simulator's
# board (drivers/sim/calibration_board.py) is there; a real cell sets the node's board_x / board_y.
BOARD_CENTER = (0.05, -0.36)


@register_node
class CalibrateHandEye(StatefulAction):
    """Installs the camera extrinsics. mode `auto`: from `file` when given, else the camera's stored mounting.
    mode `calibrate`: drives the arm through `poses` views of the chessboard, calibrates the intrinsics
    (cv2.calibrateCamera) and the mounting (cv2.calibrateHandEye, Tsai-Lenz, refined on the reprojection
    error), checks the result and writes it to `file` when given."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("file", str, "", doc="calibration YAML (read in auto mode, written in calibrate mode)"),
        Param("mode", str, "auto", doc="auto: file or stored mounting; calibrate: drive the chessboard poses",
              choices=("auto", "calibrate")),
        Param("poses", int, 12, doc="chessboard views to use (calibrate mode)"),
        Param("board_x", float, BOARD_CENTER[0], unit="m", doc="chessboard centre x in the base frame"),
        Param("board_y", float, BOARD_CENTER[1], unit="m", doc="chessboard centre y in the base frame"),
        Param("distance", float, 0.40, unit="m", doc="camera distance from the board centre"),
        Param("max_reprojection", float, 1.0, unit="px", doc="largest corner reprojection RMS accepted"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, MAP_IO, PLAN_IO, FAILURES_IO)

    def on_start(self) -> Status:
        """Install the mounting at once (auto), or start driving the calibration poses."""
        self.result = None
        self.summary = ""
        if self.params["mode"] == "auto":
            return self._install_known()
        from skills.perception.calibration import arc_camera_poses

        cell = cell_of(self)
        board = (self.params["board_x"], self.params["board_y"], cell.layout.table_height)
        spares = 4  # a view the arm cannot reach or where the board is not found is replaced by a spare
        self.targets = arc_camera_poses(board, self.params["poses"] + spares, self.params["distance"])
        self.samples: list = []
        self.images: list = []
        return self._next_view()

    def _install_known(self) -> Status:
        cell, world_map = cell_of(self), self.read("map")
        if self.params["file"]:
            from skills.perception.calibration import CalibrationFileError, load_calibration

            try:
                calibration = load_calibration(self.params["file"])
            except (OSError, CalibrationFileError) as exc:
                report(self, "driver_error", f"cannot load the calibration: {exc}")
                return FAILURE
            world_map.camera_mounting = np.asarray(calibration.camera_to_flange, dtype=float)
        else:
            world_map.camera_mounting = cell.camera.mounting()
        world_map.calibrated = True
        return SUCCESS

    def _next_view(self) -> Status:
        cell = cell_of(self)
        while self.targets and len(self.samples) < self.params["poses"]:
            camera = self.targets.pop(0)
            flange = camera @ np.linalg.inv(cell.camera.mounting())
            tcp = flange.copy()
            tcp[:3, 3] += flange[:3, 2] * RG2.flange_to_tcp
            steps = [Step("to_board_view", "joint", tcp=tcp, any_closing_direction=False),
                     Step("settle", "dwell", seconds=0.1)]
            self.runner = StepRunner(cell, steps, self.clock.now())
            return self.on_running()
        return self._solve()

    def on_running(self) -> Status:
        """Follow the current view's motion; capture at its end and go on."""
        outcome = self.runner.poll(self.clock.now())
        if outcome == "running":
            return RUNNING
        if isinstance(outcome, StepFailure):
            if outcome.code in ("no_ik", "singular"):
                return self._next_view()  # a spare view replaces one the arm cannot reach
            report(self, outcome.code, outcome.message)
            return FAILURE
        from skills.perception.calibration import BoardObservation, find_chessboard

        cell = cell_of(self)
        self.read("plan").trajectory_length += self.runner.tcp_travel
        frame = cell.camera.capture()
        corners = find_chessboard(frame.rgb)
        if corners is not None:
            flange = cell.kin().fk(cell.arm.joint_positions(), "link_6")
            self.samples.append(BoardObservation(flange, corners))
        return self._next_view()

    def _solve(self) -> Status:
        from skills.perception.calibration import (
            CameraCalibration,
            calibrate_intrinsics_pinhole,
            save_calibration,
            solve_hand_eye,
        )

        cell, world_map = cell_of(self), self.read("map")
        if len(self.samples) < max(3, self.params["poses"] - 2):
            report(self, "camera_no_data", f"calibration: the chessboard was found in {len(self.samples)} views, "
                                           f"need at least {max(3, self.params['poses'] - 2)}")
            return FAILURE
        size = (cell.camera.intrinsics.width, cell.camera.intrinsics.height)
        intrinsics = calibrate_intrinsics_pinhole([s.corners for s in self.samples], size)
        # The mounting is solved with the driver's intrinsics, which the depth pipeline uses too; the calibrated
        # intrinsics are checked against them and saved.
        result = solve_hand_eye(self.samples, cell.camera.intrinsics)
        self.result = result
        hand_eye = result.calibration
        self.summary = (f"hand-eye from {hand_eye.num_poses} views: board spread {1000 * hand_eye.board_position_spread:.2f} mm "
                        f"/ {np.degrees(hand_eye.board_rotation_spread):.3f} deg, reprojection {result.reprojection_rms:.2f} px; "
                        f"intrinsics RMS {intrinsics.rms:.2f} px, fx {intrinsics.intrinsics.fx:.1f} fy {intrinsics.intrinsics.fy:.1f}")
        if not result.acceptable(self.params["max_reprojection"], min_poses=max(3, self.params["poses"] - 2)):
            report(self, "pose_uncertain", f"calibration rejected: {self.summary}")
            return FAILURE
        world_map.camera_mounting = hand_eye.camera_to_flange.copy()
        world_map.calibrated = True
        if self.params["file"]:
            Path(self.params["file"]).parent.mkdir(parents=True, exist_ok=True)
            save_calibration(self.params["file"], CameraCalibration(
                intrinsics.intrinsics, intrinsics.distortion, hand_eye.camera_to_flange, intrinsics.rms, hand_eye.method))
        return SUCCESS

    def on_halted(self) -> None:
        """Stop the arm."""
        runner = getattr(self, "runner", None)
        if runner is not None:
            runner.halt()


__all__ = ["CalibrateHandEye", "Perceive", "Verify"]
