"""Perceive (look at the staging area and update the piece estimates), Verify (look at the assembly and
check the placed piece) and CalibrateHandEye (install the camera extrinsics)."""

from __future__ import annotations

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
from skills.nodes.geometry import assembly_point
from skills.nodes.look import capture_view, update_estimates, view_tcp
from skills.nodes.steps import Step, StepFailure, StepRunner
from trees.engine import Param, Port, StatefulAction, Status, SyncAction, register_node
from world_model.puzzle.pieces import PIECE_LETTERS

RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE


class _Look(StatefulAction):
    """Move the camera above a point, settle, capture, observe."""

    def _look_target(self) -> tuple[float, float]:
        raise NotImplementedError

    def _go_to(self, target: tuple[float, float]) -> None:
        cell = cell_of(self)
        tcp = view_tcp(cell, target, cell.motion.view_height)
        steps = [Step("to_view", "joint", tcp=tcp, any_closing_direction=False), Step("settle", "dwell", seconds=0.1)]
        self.runner = StepRunner(cell, steps, self.clock.now())

    def on_start(self) -> Status:
        self.views: list = []
        self._go_to(self._look_target())
        return self.on_running()

    def on_running(self) -> Status:
        outcome = self.runner.poll(self.clock.now())
        if outcome == "running":
            return RUNNING
        if isinstance(outcome, StepFailure):
            report(self, outcome.code, outcome.message)
            return FAILURE
        self.read("plan").trajectory_length += self.runner.tcp_travel
        self.views.append(capture_view(cell_of(self)))
        following = self.next_target()
        if following is not None:
            self._go_to(following)
            return RUNNING
        return self.after_capture(self.views)

    def next_target(self) -> tuple[float, float] | None:
        """Another place to look after the views so far (None: done)."""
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
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, PIECES_IO, ASSEMBLY_IN, MAP_IO, PLAN_IO, FAILURES_IO)

    def _look_target(self) -> tuple[float, float]:
        return cell_of(self).layout.staging.center

    def _letters(self) -> tuple[str, ...]:
        placed = set(self.read("assembly").placed_letters)
        return tuple(k for k in PIECE_LETTERS if k not in placed)

    def next_target(self) -> tuple[float, float] | None:
        """After the staging view, search the assembly's surroundings and the regrasp area for missing pieces."""
        if not self.params["search"] or len(self.views) > 2:
            return None
        letters = self._letters()
        try:
            seen = {o.letter for o in cell_of(self).observer.observe(self.views, letters)}
        except RuntimeError:
            return None
        if not set(letters) - seen:
            return None
        layout = cell_of(self).layout
        if len(self.views) == 1:
            centre = layout.cell_center((1, 1, 0))
            return centre[0] - 0.05, centre[1]
        return layout.regrasp.center

    def after_capture(self, views) -> Status:
        cell, pieces = cell_of(self), self.read("pieces")
        letters = self._letters()
        if not letters:
            return SUCCESS
        try:
            observations = cell.observer.observe(views, letters)
        except RuntimeError as exc:
            report(self, "camera_no_data", f"perception failed: {exc}")
            return FAILURE
        seen = update_estimates(pieces, observations, self.clock.now(), letters)
        world_map = self.read("map")
        world_map.views += 1
        bottoms = [float(np.min(o.cube_centres[:, 2])) - o.cube_size / 2 for o in observations]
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
    """Looks at the assembly and checks that the last placed piece fills its cells within tolerance."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("tolerance", float, 0.006, unit="m", doc="largest cube-centre error accepted"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, ASSEMBLY_IO, PIECES_IO, PLAN_IO, MAP_IO, FAILURES_IO)

    def _look_target(self) -> tuple[float, float]:
        cell = cell_of(self)
        centre = cell.layout.cell_center((1, 1, 0))
        return centre[0], centre[1]

    def after_capture(self, views) -> Status:
        cell, assembly = cell_of(self), self.read("assembly")
        if not assembly.placed:
            return SUCCESS
        last = assembly.placed[-1]
        try:
            observations = cell.observer.observe(views, (last.letter,))
        except RuntimeError as exc:
            report(self, "camera_no_data", f"verification failed: {exc}", last.letter)
            return FAILURE
        table_z = self.read("map").table_z
        expected = np.array([assembly_point(cell.layout, c, table_z) for c in last.cells])
        obs = next((o for o in observations if o.letter == last.letter), None)
        if obs is None:
            report(self, "misplaced", f"piece {last.letter} is not seen in the assembly", last.letter)
            return FAILURE
        got = np.asarray(obs.cube_centres)
        error = float(np.max(np.min(np.linalg.norm(expected[:, None] - got[None], axis=2), axis=1)))
        if error > self.params["tolerance"]:
            report(self, "misplaced", f"piece {last.letter} is {1000 * error:.1f} mm off its cells", last.letter)
            return FAILURE
        return SUCCESS


@register_node
class CalibrateHandEye(SyncAction):
    """Installs the camera extrinsics: from a calibration file when given, else the camera's stored mounting."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("file", str, "", doc="calibration YAML written by skills.perception.calibration"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (CELL, MAP_IO, FAILURES_IO)

    def execute(self) -> Status:
        """Write world.map.camera_mounting and mark it calibrated."""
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


__all__ = ["CalibrateHandEye", "Perceive", "Verify"]
