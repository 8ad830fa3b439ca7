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


@dataclass(frozen=True)
class PieceInPlace:
    """One placed piece checked against its planned pose: the fit (None when too little of it is seen to
    register), its worst cube-centre error against the plan (m, None without a fit), and how many of the
    planned surface points some view should see agree with the depth there or lie in front of a deeper return
    (the camera sees through where the piece should be)."""

    letter: str
    fit: ModelFit | None
    worst_cube_error: float | None
    surface_seen: int
    surface_seen_through: int

    @property
    def seen_through_fraction(self) -> float:
        """Of the planned surface a view could judge, the fraction the views see through (0 when none)."""
        judged = self.surface_seen + self.surface_seen_through
        return self.surface_seen_through / judged if judged else 0.0

    def out_of_place(self, tolerance: float, seen_through: float = 0.15, min_seen_through: int = 30) -> bool:
        """Whether the piece has left its cells: at least `seen_through` of its visible planned surface (and
        `min_seen_through` points) is seen through (depth differences along the surface normal), and its fit,
        if any, is more than `tolerance` off. Neither test alone: along the ray, pieces in place (1-4 mm off in
        the missions, faces seen at grazing angles) showed up to 49 % seen through, and the fits of half-covered
        pieces slid 5-15 mm while they sat within 4 mm (cube seeds 5003-5017); a piece the ones above it hide
        shows neither."""
        if self.worst_cube_error is not None and self.worst_cube_error <= tolerance:
            return False
        return self.surface_seen_through >= min_seen_through and self.seen_through_fraction >= seen_through


@dataclass(frozen=True)
class _AssemblyPoints:
    points: np.ndarray
    in_figure: np.ndarray
    frame: np.ndarray


def _assembly_points(views: Sequence[DepthView], layout: CellLayout, frame: np.ndarray | None) -> _AssemblyPoints:
    frame = figure_frame(views, layout) if frame is None else frame
    points = np.concatenate([view_points(v, 2)[0] for v in views])
    return _AssemblyPoints(points, apply(invert(frame), points), frame)


def nearer_own_cubes(points: np.ndarray, own_centres: np.ndarray, other_centres: np.ndarray) -> np.ndarray:
    """Which points lie nearer one of the piece's own cube centres than every other piece's (base frame, m):
    each point goes to the cube it is nearest, so the boundary between neighbours is their mid-plane whatever
    the depth noise. A fixed box around each neighbour let a neighbour's top face, lifted 1.3 mm and seen with
    2-4 mm of noise, into the fit and slid it 6 mm sideways (trial seed 20073's T)."""
    if not len(other_centres) or not len(points):
        return np.ones(len(points), dtype=bool)

    def nearest(centres: np.ndarray) -> np.ndarray:
        return np.min(np.linalg.norm(points[:, None, :] - centres[None], axis=2), axis=1)

    return nearest(np.asarray(own_centres, dtype=float)) < nearest(np.asarray(other_centres, dtype=float))


def _fit_placed(
    cloud: _AssemblyPoints, letter: str, planned_pose: np.ndarray, layout: CellLayout, other_cells: Iterable[Cell],
    other_centres: np.ndarray | None, registration: RegistrationSettings | None, search_margin: float,
    max_points: int, seed: int,
) -> tuple[ModelFit, np.ndarray]:
    # Register the model from its planned pose to the points near its planned cubes, with the table, the
    # fixture and the other pieces' cubes left out. Returns the fit and the points it was given.
    model = piece_model(letter, layout.cube_size)
    s = layout.cube_size
    # Only the points in the planned cubes' bounding box can be near them: crop first (a view has ~10^5).
    corners = apply(planned_pose, model.cell_centers())
    reach = s / 2 + search_margin
    box = np.all((cloud.points >= corners.min(axis=0) - reach) & (cloud.points <= corners.max(axis=0) + reach), axis=1)
    points, in_figure = cloud.points[box], cloud.in_figure[box]
    local = apply(invert(planned_pose), points)
    near = np.zeros(len(points), dtype=bool)
    for centre in model.cell_centers():
        near |= np.all(np.abs(local - centre) <= s / 2 + search_margin, axis=1)
    # Above the table, and not on the fixture along the figure's -x and -y sides.
    keep = near & (in_figure[:, 2] > 0.002) & np.all(in_figure[:, :2] > 0.001, axis=1)
    others = [apply(cloud.frame, (np.asarray(list(other_cells), dtype=float).reshape(-1, 3) + 0.5) * s)]
    if other_centres is not None:
        others.append(np.asarray(other_centres, dtype=float).reshape(-1, 3))
    keep[keep] = nearer_own_cubes(points[keep], corners, np.concatenate(others))
    selected = points[keep]
    if len(selected) > max_points:
        selected = selected[np.random.default_rng(seed).choice(len(selected), max_points, replace=False)]
    settings = registration or RegistrationSettings(correspondence_distance=search_margin)
    return register_to_model(selected, model, planned_pose, settings), selected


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
    cloud = _assembly_points(views, layout, frame)
    fit, _ = _fit_placed(cloud, letter, planned_pose, layout, other_cells, other_centres, registration,
                         search_margin, max_points, seed)
    position_error = float(np.linalg.norm(fit.pose[:3, 3] - planned_pose[:3, 3]))
    rotation_error = symmetric_rotation_error(model, planned_pose[:3, :3], fit.pose[:3, :3])
    return PlacementCheck(model.letter, fit, position_error, rotation_error)


def check_assembly(
    views: Sequence[DepthView], placed: Sequence[tuple[str, np.ndarray]], layout: CellLayout = DEFAULT_LAYOUT,
    frame: np.ndarray | None = None, search_margin: float = 0.012, max_points: int = 600, seed: int = 0,
    min_fit_points: int = 30, min_inlier_fraction: float = 0.5, min_coverage: float = 0.75,
) -> list[PieceInPlace]:
    """Check every placed piece (letter, planned model -> base pose) of an assembly in one pass over the views:
    each is registered from its planned pose with the other pieces' planned cubes masked out, and its planned
    surface is compared with the depth the views saw (render and compare), so that a piece knocked far out of
    its cells (nothing left to fit) is told apart from one the pieces above it hide."""
    cloud = _assembly_points(views, layout, frame)
    out = []
    for index, (letter, pose) in enumerate(placed):
        model = piece_model(letter, layout.cube_size)
        others = [apply(p, piece_model(k, layout.cube_size).cell_centers())
                  for j, (k, p) in enumerate(placed) if j != index]
        other_centres = np.concatenate(others) if others else None
        fit, _ = _fit_placed(cloud, letter, pose, layout, (), other_centres, None, search_margin, max_points, seed)
        trusted = fit.num_points >= min_fit_points and fit.inlier_fraction >= min_inlier_fraction
        if trusted:
            # A fit to the slivers of the neighbours and the fixture left near an empty place sits where the
            # views see through its surface: that is no fit of this piece.
            fit_seen, fit_through = surface_agreement(model, fit.pose, views)
            trusted = fit_seen >= min_coverage * max(1, fit_seen + fit_through)
        worst = None
        if trusted:
            planned = apply(pose, model.cell_centers())
            got = apply(fit.pose, model.cell_centers())
            worst = float(np.max(np.min(np.linalg.norm(planned[:, None] - got[None], axis=2), axis=1)))
        seen, through = surface_agreement(model, pose, views, along_normal=True)
        out.append(PieceInPlace(letter, fit if trusted else None, worst, seen, through))
    return out


def stray_points(
    views: Sequence[DepthView], filled_centres: np.ndarray, empty_centres: np.ndarray,
    layout: CellLayout = DEFAULT_LAYOUT, inset: float = 0.3, core_margin: float = 0.003,
    explained_margin: float = 0.005, stride: int = 2,
) -> np.ndarray:
    """Matter where no placed piece should be: the views' surface points, pushed `inset` cubes along their rays
    into what they are the surface of, that fall in the core (a cube less `core_margin` a side) of a cell
    that should be empty and near no cube that should be filled (within half a cube and `explained_margin`).
    Centres and the result are base-frame (m). Verify checked only that the planned cells were filled, so a P
    placed as a V passed with its fourth cube in a cell planned for a later piece (trial seeds 20185, 30246)."""
    empty = np.asarray(empty_centres, dtype=float).reshape(-1, 3)
    filled = np.asarray(filled_centres, dtype=float).reshape(-1, 3)
    if not len(empty):
        return np.zeros((0, 3))
    s = layout.cube_size
    core = s / 2 - core_margin
    low, high = empty.min(axis=0) - core, empty.max(axis=0) + core
    stray = []
    for view in views:
        points, _, camera = view_points(view, stride)
        rays = points - camera
        pushed = points + inset * s * rays / np.linalg.norm(rays, axis=1, keepdims=True)
        pushed = pushed[np.all((pushed >= low) & (pushed <= high), axis=1)]
        if not len(pushed):
            continue
        in_core = np.zeros(len(pushed), dtype=bool)
        for centre in empty:
            in_core |= np.all(np.abs(pushed - centre) <= core, axis=1)
        for centre in filled:
            in_core &= ~np.all(np.abs(pushed - centre) <= s / 2 + explained_margin, axis=1)
        stray.append(pushed[in_core])
    return np.concatenate(stray) if stray else np.zeros((0, 3))


@dataclass(frozen=True)
class SurfaceJudgement:
    """Render and compare of a model pose against views: points seen at depth, points seen through, and the
    fraction of the model points facing some camera that lie inside the image of a camera they face."""

    matched: int
    violated: int
    framed: float


def surface_agreement(model, pose: np.ndarray, views: Sequence[DepthView], tolerance: float = 0.005,
                      subsample: int = 3, along_normal: bool = False, min_incidence: float = 0.0) -> tuple[int, int]:
    """Render and compare: of the model points (at `pose`) each view should see (in its image, facing it), how
    many the views saw at that depth (within `tolerance` along the ray) and how many they saw through (a return
    from farther away). Points with something nearer in front of them count as neither (hidden). With
    `along_normal`, depth differences are measured along the surface normal instead of the ray: a face seen
    at a grazing angle and shifted by a few mm is then not "seen through". Points whose view ray meets the surface
    at an incidence cosine below `min_incidence` count as neither."""
    judged = judge_surface(model, pose, views, tolerance, subsample, along_normal, min_incidence)
    return judged.matched, judged.violated


def judge_surface(model, pose: np.ndarray, views: Sequence[DepthView], tolerance: float = 0.005,
                  subsample: int = 3, along_normal: bool = False, min_incidence: float = 0.0) -> SurfaceJudgement:
    """`surface_agreement`'s counts, and how much of the model the views frame at all (see SurfaceJudgement)."""
    surface = apply(pose, model.surface[::subsample])
    normals = model.normals[::subsample] @ pose[:3, :3].T
    matched = violated = 0
    faced = np.zeros(len(surface), dtype=bool)
    framed = np.zeros(len(surface), dtype=bool)
    for view in views:
        local = apply(invert(view.camera_to_base), surface)
        facing = np.einsum("ij,ij->i", normals, view.camera_to_base[:3, 3] - surface) > 0
        k = view.intrinsics
        z = local[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.round(k.fx * local[:, 0] / z + k.cx).astype(int, copy=False)
            v = np.round(k.fy * local[:, 1] / z + k.cy).astype(int, copy=False)
        inside = facing & (z > 0) & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
        faced |= facing
        framed |= inside
        observed = view.depth[v[inside], u[inside]]
        expected = z[inside]
        seen = observed > 0
        difference = observed - expected
        if along_normal or min_incidence > 0.0:
            rays = surface[inside] - view.camera_to_base[:3, 3]
            rays /= np.linalg.norm(rays, axis=1, keepdims=True)
            incidence = np.abs(np.einsum("ij,ij->i", rays, normals[inside]))
            seen &= incidence >= min_incidence
            if along_normal:
                # Depth is along the optical axis; the ray length scales like it, so the ratio carries over.
                difference = difference * incidence
        matched += int(np.count_nonzero(seen & (np.abs(difference) < tolerance)))
        violated += int(np.count_nonzero(seen & (difference > tolerance)))
    return SurfaceJudgement(matched, violated, float(np.count_nonzero(framed)) / max(1, int(np.count_nonzero(faced))))
