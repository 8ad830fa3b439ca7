"""Assembly verification from depth: which cells of the target figure are filled, and how far the piece just
placed is from its planned pose.

Occupancy is voted per cell by every ray of every view: the cell just behind an observed surface point is
filled, the cells the ray crossed before it are empty. A cell no ray reached is 'hidden'; a hidden cell under
a filled one is reported filled, because pieces go in by being lowered straight down: a cell that was empty
when something was put above it could never be filled again (the planner never builds such states).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np

from skills.perception.cloud import view_points
from skills.perception.piece_models import piece_model, symmetric_rotation_error
from skills.perception.registration import ModelFit, RegistrationSettings, register_to_model
from skills.perception.rigid import apply, invert
from skills.perception.table_plane import fit_table_plane
from skills.perception.views import DepthView
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout

Cell = tuple[int, int, int]


class CellState(Enum):
    """What the views say about one cell of the figure."""

    FILLED = "filled"
    EMPTY = "empty"
    FILLED_BELOW = "filled (under a filled cell, not seen)"
    HIDDEN = "hidden"


@dataclass(frozen=True)
class OccupancySettings:
    """Voting thresholds; depths (m) are along each ray."""

    stride: int = 3
    surface_inset: float = 0.3  # fraction of a cube behind the surface that counts as the filled cell
    free_margin: float = 0.004  # stop the free-space march this far before the surface
    step: float = 0.25  # march step as a fraction of the cube
    min_filled_votes: int = 8
    min_empty_votes: int = 8


@dataclass(frozen=True)
class PlacementCheck:
    """The placed piece's registered pose against the plan: centroid error (m), rotation error modulo the
    piece's symmetry (rad), and the registration fit behind it."""

    letter: str
    fit: ModelFit
    position_error: float
    rotation_error: float

    def within(self, position_tolerance: float = 0.002, rotation_tolerance: float = np.radians(3.0)) -> bool:
        """Whether the piece sits within tolerance of its planned pose and the fit is trustworthy."""
        return (
            self.fit.inlier_fraction > 0.7
            and self.position_error <= position_tolerance
            and self.rotation_error <= rotation_tolerance
        )


def figure_frame(views: Sequence[DepthView], layout: CellLayout = DEFAULT_LAYOUT) -> np.ndarray:
    """The figure's frame in the base frame: cell (0, 0, 0)'s corner at the layout's assembly origin in x, y,
    on the table top as measured around the assembly (the real table is not exactly at its nominal height)."""
    s = layout.cube_size
    ox, oy, _ = layout.assembly_origin
    points = np.concatenate([view_points(v, 4)[0] for v in views])
    near = (np.abs(points[:, 0] - (ox + 1.5 * s)) < 0.15) & (np.abs(points[:, 1] - (oy + 1.5 * s)) < 0.15)
    plane = fit_table_plane(points[near])
    centre = np.array([ox, oy, 0.0])
    frame = np.eye(4)
    frame[:3, 3] = (ox, oy, (plane.offset - plane.normal[:2] @ centre[:2]) / plane.normal[2])
    return frame


def cell_occupancy(
    views: Sequence[DepthView], cells: Iterable[Cell], layout: CellLayout = DEFAULT_LAYOUT,
    settings: OccupancySettings | None = None, frame: np.ndarray | None = None,
) -> dict[Cell, CellState]:
    """Classify each figure cell (integer cells of the assembly; `frame` is the figure's frame in the base
    frame, by default `figure_frame(views, layout)`)."""
    settings = settings or OccupancySettings()
    frame = figure_frame(views, layout) if frame is None else frame
    cells = [tuple(int(v) for v in c) for c in cells]
    s = layout.cube_size
    extent = np.max(np.asarray(cells), axis=0) + 1
    filled_votes = np.zeros(tuple(extent), dtype=np.int64)
    empty_votes = np.zeros(tuple(extent), dtype=float)
    to_figure = invert(frame)
    box_high = extent * s
    for view in views:
        points, _, camera = view_points(view, settings.stride)
        local = apply(to_figure, points)
        origin = apply(to_figure, camera[None])[0]
        direction = local - origin
        depth = np.linalg.norm(direction, axis=1)
        direction /= depth[:, None]
        near, far = _box_intersection(origin, direction, np.zeros(3), box_high)
        crosses = far > np.maximum(near, 0.0)
        _vote_surfaces(local[crosses], direction[crosses], s, settings, filled_votes)
        _vote_free_space(origin, direction[crosses], np.maximum(near[crosses], 0.0),
                         np.minimum(far[crosses], depth[crosses] - settings.free_margin), s, settings, empty_votes)
    states: dict[Cell, CellState] = {}
    for cell in cells:
        filled, empty = filled_votes[cell], empty_votes[cell]
        if filled >= settings.min_filled_votes and filled >= empty:
            states[cell] = CellState.FILLED
        elif empty >= settings.min_empty_votes:
            states[cell] = CellState.EMPTY
        else:
            states[cell] = CellState.HIDDEN
    for cell in cells:
        if states[cell] is CellState.HIDDEN:
            above = [c for c in cells if c[0] == cell[0] and c[1] == cell[1] and c[2] > cell[2]]
            if any(states[c] is CellState.FILLED for c in above):
                states[cell] = CellState.FILLED_BELOW
    return states


def _box_intersection(origin: np.ndarray, direction: np.ndarray, low: np.ndarray, high: np.ndarray):
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / direction
        t1 = (low - origin) * inverse
        t2 = (high - origin) * inverse
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return near, far


def _vote_surfaces(points, direction, s, settings: OccupancySettings, votes: np.ndarray) -> None:
    inside = points + direction * settings.surface_inset * s
    index = np.floor(inside / s).astype(int)
    ok = np.all((index >= 0) & (index < votes.shape), axis=1)
    np.add.at(votes, tuple(index[ok].T), 1)


def _vote_free_space(origin, direction, start, stop, s, settings: OccupancySettings, votes: np.ndarray) -> None:
    step = settings.step * s
    steps = int(np.ceil(np.max(stop - start, initial=0.0) / step)) + 1
    for k in range(steps):
        t = start + k * step
        active = t < stop
        if not active.any():
            break
        sample = origin + direction[active] * t[active, None]
        index = np.floor(sample / s).astype(int)
        ok = np.all((index >= 0) & (index < votes.shape), axis=1)
        index = index[ok]
        # About one vote per ray and cell: a step of a quarter cube samples a crossed cell ~4 times.
        np.add.at(votes, tuple(index.T), settings.step)


def check_placement(
    views: Sequence[DepthView], letter: str, planned_pose: np.ndarray, other_cells: Iterable[Cell] = (),
    layout: CellLayout = DEFAULT_LAYOUT, frame: np.ndarray | None = None,
    registration: RegistrationSettings | None = None, search_margin: float = 0.012, max_points: int = 1500,
    seed: int = 0, other_centres: np.ndarray | None = None,
) -> PlacementCheck:
    """Register the placed piece's model, starting from its planned pose, to the points near its planned cubes
    (within `search_margin`, so a slipped piece is still found), leaving out the table, the fixture and the
    surfaces of the pieces already in `other_cells` (figure cells) or at `other_centres` (base-frame cube
    centres, for an assembly whose cells are spaced wider than a cube), and compare the result with the plan."""
    model = piece_model(letter, layout.cube_size)
    s = layout.cube_size
    frame = figure_frame(views, layout) if frame is None else frame
    points = np.concatenate([view_points(v, 2)[0] for v in views])
    local = apply(invert(planned_pose), points)
    near = np.zeros(len(points), dtype=bool)
    for centre in model.cell_centers():
        near |= np.all(np.abs(local - centre) <= s / 2 + search_margin, axis=1)
    in_figure = apply(invert(frame), points)
    # Above the table, and not on the fixture along the figure's -x and -y sides.
    keep = near & (in_figure[:, 2] > 0.002) & np.all(in_figure[:, :2] > 0.001, axis=1)
    for cell in other_cells:
        centre = (np.asarray(cell, dtype=float) + 0.5) * s
        keep &= ~np.all(np.abs(in_figure - centre) <= s / 2 + 0.0015, axis=1)
    if other_centres is not None and len(other_centres):
        for centre in np.asarray(other_centres, dtype=float):
            keep &= ~np.all(np.abs(points - centre) <= s / 2 + 0.0015, axis=1)
    selected = points[keep]
    if len(selected) > max_points:
        selected = selected[np.random.default_rng(seed).choice(len(selected), max_points, replace=False)]
    settings = registration or RegistrationSettings(correspondence_distance=search_margin)
    fit = register_to_model(selected, model, planned_pose, settings)
    position_error = float(np.linalg.norm(fit.pose[:3, 3] - planned_pose[:3, 3]))
    rotation_error = symmetric_rotation_error(model, planned_pose[:3, :3], fit.pose[:3, :3])
    return PlacementCheck(model.letter, fit, position_error, rotation_error)
