"""Pure geometry of a top-down transfer: a resting piece's cube grid, the placements a top-down grasp can reach
(the graspable predicate), grasp runs with free finger space at both ends, and the TCP poses.

A top-down grasp can turn a piece only about the vertical, so a placement is reachable from a resting pose
when its cells equal the resting cells turned by a multiple of 90 deg and shifted. Everything works on
cube centres, so a piece's own symmetries never matter.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from world_model.cell_layout import CellLayout
from world_model.puzzle.rotations import normalize
from world_model.robot.tooling import RG2

Cell = tuple[int, int, int]
QUARTER_TURNS = (
    np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]]),
    np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]]),
    np.array([[-1, 0, 0], [0, -1, 0], [0, 0, 1]]),
    np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
)
HOUSING_BELOW_TCP = RG2.flange_to_tcp - RG2.body_size[2]  # m from the TCP up to the housing's underside
HOUSING_MARGIN = 0.005
PLACE_GAP = 0.003  # m of extra spacing per cell; 1.2 mm let +-2 % cubes with ~1 mm pose errors catch a neighbour (seeds 5002-5033), 2 mm a Z sandwiched between two neighbours (8 such failing seeds 30124-30295: 4 succeed at 3 mm, one trial each)
# Fingertips reach RG2.pad_length / 2 below the TCP; gripping this much higher clears the 10 mm fixture by 2 mm.
FIXTURE_LIFT = 0.0095
# Cells (Chebyshev distance in the table plane) from the piece within which a blocked cell can be under the
# housing: its 74.5 mm half-length reaches 3 cells along the closing axis.
HOUSING_REACH_CELLS = 3


@dataclass(frozen=True, slots=True)
class RestingGrid:
    """A resting piece on its integer grid: yaw of the grid (rad), the grid origin (where cell (0, 0, 0)'s
    centre is, m) and the integer cells of every cube, in the order of the cube centres (each axis from 0)."""

    yaw: float
    origin: np.ndarray
    cells: tuple[Cell, ...]
    cube_size: float

    def world(self, cell: np.ndarray) -> np.ndarray:
        """Base-frame position of a (possibly fractional) grid coordinate."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return self.origin + self.cube_size * (rot @ np.asarray(cell, dtype=float))


def resting_grid(cube_centres: np.ndarray, cube_size: float, table_z: float) -> RestingGrid:
    """The grid of a resting piece from its cube centres: yaw from the horizontal neighbour steps (mod 90 deg)."""
    centres = np.asarray(cube_centres, dtype=float)
    angles = []
    for i in range(len(centres)):
        for j in range(len(centres)):
            d = centres[j] - centres[i]
            if i != j and abs(d[2]) < cube_size / 2 and abs(np.linalg.norm(d[:2]) - cube_size) < cube_size / 3:
                angles.append(math.atan2(d[1], d[0]))
    yaw = 0.0
    if angles:
        # Circular mean of 4 x angle folds the four grid directions onto one.
        yaw = math.atan2(np.mean(np.sin(4 * np.array(angles))), np.mean(np.cos(4 * np.array(angles)))) / 4
    c, s = math.cos(-yaw), math.sin(-yaw)
    unrot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    # The lowest cube's measured centre anchors the grid (the table may sit a little off its nominal height).
    base = centres[int(np.argmin(centres[:, 2]))].copy()
    local = np.round((centres - base) @ unrot.T / cube_size).astype(int)
    # Cells start at 0 on every axis (the origin moves with them), so equal rests share cached geometry.
    low = local.min(axis=0)
    cells = tuple(tuple(int(v) for v in row) for row in local - low)
    origin = base + cube_size * (unrot.T @ low)
    return RestingGrid(yaw, origin, cells, cube_size)


# m a resting piece's measured bottom may read below the measured table before it is taken as a misfit: fitted
# poses are 0.46 mm off at the median (perception benchmark), a tilted fit's lowest cube much more (101235: 3.4 mm).
GROUND_TOLERANCE = 0.001


def grounded(grid: RestingGrid, table_z: float | None, tolerance: float = GROUND_TOLERANCE) -> RestingGrid:
    """The grid of a piece resting on the table, raised onto the measured table `table_z` when its bottom reads
    more than `tolerance` below it (a piece cannot sink into the table; fault seed 101235's V near the fixture
    was fitted 5 deg tilted, its lowest cube read 3.4 mm low, and the planned fingers came down on the fixture)."""
    if table_z is None:
        return grid
    bottom = float(grid.origin[2]) - grid.cube_size / 2
    if bottom >= table_z - tolerance:
        return grid
    return RestingGrid(grid.yaw, grid.origin + np.array([0.0, 0.0, table_z - bottom]), grid.cells, grid.cube_size)


def quarter_turn_to(resting: Iterable[Cell], target: Iterable[Cell]) -> tuple[int, np.ndarray] | None:
    """(k, offset) with Rz(k * 90 deg) resting + offset == target as sets, or None (the graspable predicate)."""
    resting = np.array(list(resting), dtype=int)
    target_sorted = normalize(target)
    target_min = np.array(list(target), dtype=int).min(axis=0)
    for k, turn in enumerate(QUARTER_TURNS):
        turned = resting @ turn.T
        if normalize(turned) == target_sorted:
            return k, target_min - turned.min(axis=0)
    return None


@lru_cache(maxsize=100_000)
def _quarter_turn_cached(resting: tuple[Cell, ...], target: tuple[Cell, ...]) -> tuple[int, np.ndarray] | None:
    return quarter_turn_to(resting, target)


def reachable_by_top_grasp(resting: Iterable[Cell], target: Iterable[Cell]) -> bool:
    """Whether a top-down grasp can move a piece resting with these cells onto the target cells."""
    return quarter_turn_to(resting, target) is not None


@dataclass(frozen=True, slots=True)
class GraspRun:
    """A straight run of cubes the fingers close across: its centre (grid coords), axis (0 x, 1 y), layer,
    and its length (m)."""

    centre: np.ndarray
    axis: int
    layer: int
    width: float
    lift: float = 0.0  # m the TCP sits above the run's centre (fingertips clear a low obstacle)


def grasp_runs(cells: Iterable[Cell], cube_size: float, blocked: frozenset[Cell] = frozenset(),
               low: frozenset[Cell] = frozenset()) -> list[GraspRun]:
    """Runs that leave both finger columns free of the piece and of `blocked` cells, with the housing clear,
    best first (closest to the centre of mass, then highest). A finger may stand over a `low` cell (the
    fixture) when the run is on the floor, by gripping FIXTURE_LIFT higher on the cubes."""
    key = tuple(sorted(tuple(int(v) for v in c) for c in cells))
    # Only blocked cells the fingers or the housing can reach matter; keying on them keeps the cache small.
    near = frozenset(b for b in blocked if any(max(abs(b[0] - c[0]), abs(b[1] - c[1])) <= HOUSING_REACH_CELLS
                                               for c in key))
    near_low = frozenset(b for b in low if any(abs(b[0] - c[0]) + abs(b[1] - c[1]) <= 1 for c in key))
    return list(_grasp_runs(key, round(cube_size, 6), near, near_low))


@lru_cache(maxsize=100_000)
def _grasp_runs(cells: tuple[Cell, ...], cube_size: float, blocked: frozenset[Cell],
                low: frozenset[Cell] = frozenset()) -> tuple[GraspRun, ...]:
    arr = np.array(cells, dtype=int)
    occupied = {tuple(c) for c in arr} | set(blocked)
    own = {tuple(c) for c in arr}
    zmin, zmax = int(arr[:, 2].min()), int(arr[:, 2].max())
    com = arr.mean(axis=0)
    found: dict[tuple, GraspRun] = {}
    for axis in (0, 1):
        step = np.eye(3, dtype=int)[axis]
        for c in arr:
            lo, hi = c.copy(), c.copy()
            while tuple(lo - step) in own:
                lo -= step
            while tuple(hi + step) in own:
                hi += step
            top = max(zmax, max((b[2] for b in blocked), default=zmax))
            finger_blocked = any(tuple(end + np.array([0, 0, k])) in occupied
                                 for end in (lo - step, hi + step) for k in range(0, top - int(c[2]) + 1))
            layer = int(c[2]) - zmin
            centre = (lo + hi) / 2.0
            under = _under_housing(blocked, centre, axis, cube_size)
            # The highest cube under the housing, the piece's own or a blocked one, in layers above the piece's
            # bottom (seed 5013: the housing came down on a placed piece beside the run's column).
            top_layers = max([zmax - zmin + 1] + [int(b[2]) - zmin + 1 for b in under])
            housing_clear = top_layers * cube_size < (layer + 0.5) * cube_size + HOUSING_BELOW_TCP - HOUSING_MARGIN
            width = float((hi - lo)[axis] + 1) * cube_size
            lift = 0.0
            if int(c[2]) == 0 and any(tuple(end) in low for end in (lo - step, hi + step)):
                lift = FIXTURE_LIFT
                housing_clear = housing_clear or top_layers * cube_size < (
                    0.5 * cube_size + lift + HOUSING_BELOW_TCP - HOUSING_MARGIN)
            if finger_blocked or not housing_clear or width + 0.024 > RG2.stroke_max:
                continue
            key = (axis, tuple(lo), tuple(hi))
            found[key] = GraspRun((lo + hi) / 2.0, axis, int(c[2]), width, lift)
    # A single cube held far from the centre of mass lets the piece swing: longer runs, nearer the centre first.
    return tuple(sorted(found.values(), key=lambda r: (float(np.linalg.norm((r.centre - com)[:2]))
                                                       - 0.6 * (r.width / cube_size - 1), -r.layer)))


def _under_housing(blocked: frozenset[Cell], centre: np.ndarray, axis: int, cube_size: float) -> list[Cell]:
    """Blocked cells whose cubes lie (in plan) under the RG2 housing when the TCP is over `centre` closing along
    `axis`: the housing is 149 mm along the closing axis and 36 mm across it, so it overhangs the neighbouring
    columns on both sides (cells spaced at the assembly's pitch)."""
    pitch = cube_size + PLACE_GAP
    half_along, half_across = RG2.body_size[0] / 2, RG2.body_size[1] / 2
    out = []
    for b in blocked:
        d = np.asarray(b[:2], dtype=float) - centre[:2]
        along, across = abs(d[axis]), abs(d[1 - axis])
        if along * pitch - cube_size / 2 < half_along and across * pitch - cube_size / 2 < half_across:
            out.append(b)
    return out


def assembly_point(layout: CellLayout, cell: np.ndarray, table_z: float | None = None) -> np.ndarray:
    """Where the centre of a (possibly fractional) figure cell goes. Cells are spaced a little wider than a
    cube and kept off the fixture, so a cube a fraction of a millimetre large, or a slight yaw error, does not
    make neighbours collide on the way down."""
    s = layout.cube_size
    pitch = np.array([s + PLACE_GAP, s + PLACE_GAP, s])
    floor = layout.table_height if table_z is None else table_z
    corner = np.array(layout.assembly_origin) + [PLACE_GAP, PLACE_GAP, floor]
    return corner + pitch * (np.asarray(cell, dtype=float) + 0.5)


MAX_CELL_ERROR = 1.5 * PLACE_GAP  # m: farthest a shifted planned cube centre may sit off its cell (Verify takes 6). Centring alone puts an L's corner 1.25 gaps off; a 3 mm bound with the 3 mm gap forced shifts that closed a neighbour's gap to 0


def planned_centres(layout: CellLayout, cells: Iterable[Cell], table_z: float | None = None,
                    shift: Iterable[float] = (0.0, 0.0)) -> np.ndarray:
    """Where a rigid piece's nominal cubes go when set down centred on its figure cells (their centroid on the
    cells' centroid) and moved `shift` (m, in the table plane): one row per cell, in the given order."""
    cells = np.asarray(list(cells), dtype=float).reshape(-1, 3)
    points = np.array([assembly_point(layout, c, table_z) for c in cells])
    centres = points.mean(axis=0) + layout.cube_size * (cells - cells.mean(axis=0))
    centres[:, 2] = points[:, 2]
    centres[:, :2] += np.asarray(list(shift), dtype=float)
    return centres


def measured_offset(layout: CellLayout, cells: Iterable[Cell], shift: Iterable[float], measured: np.ndarray,
                    table_z: float | None = None, within: float = 0.006) -> tuple[float, float] | None:
    """The mean in-plane offset (m) of a placed piece's measured cube centres from its planned ones (each planned
    cube paired with the nearest measured one), or None when some planned cube has no measured one `within`.
    A mean over the cubes: one cube's fit is off by ~0.5 mm, the piece as a whole by less."""
    planned = planned_centres(layout, cells, table_z, shift)
    measured = np.asarray(measured, dtype=float).reshape(-1, 3)
    if len(measured) == 0:
        return None
    distance = np.linalg.norm(planned[:, None, :] - measured[None, :, :], axis=2)
    if float(distance.min(axis=1).max()) > within:
        return None
    offset = (measured[distance.argmin(axis=1)] - planned)[:, :2].mean(axis=0)
    return float(offset[0]), float(offset[1])


def neighbour_shifts(placed: Iterable) -> list[tuple[tuple[Cell, ...], tuple[float, float]]]:
    """(cells, where they are off the centred place) of placed pieces for `clearance_shift`: the shift they were
    set down with plus the offset Verify measured."""
    return [(p.cells, (p.shift[0] + p.measured_offset[0], p.shift[1] + p.measured_offset[1])) for p in placed]


SLOW_ABOVE_NEIGHBOURS = 0.005  # m: a carried piece's bottom passes this high over its placed neighbours' tops


def slow_descent_start(layout: CellLayout, target: Iterable[Cell], occupied: Iterable[Cell], place_z: float,
                       table_z: float | None = None) -> float | None:
    """The TCP height (m) from which an insertion must descend slowly: where the carried piece's bottom is
    SLOW_ABOVE_NEIGHBOURS above the highest placed cube beside its cells (None when no placed cube is beside
    them); `place_z` is the TCP's height with the piece on its seat. A piece that passes a taller neighbour at
    transport speed and catches its edge is pushed 2-4 mm in the grip (cube seed 10000's B)."""
    target = [tuple(int(v) for v in c) for c in target]
    s = layout.cube_size
    tops = [assembly_point(layout, n, table_z)[2] + s / 2 for n in occupied
            if any(max(abs(n[0] - c[0]), abs(n[1] - c[1])) <= 1 for c in target)]
    if not tops:
        return None
    seat_bottom = min(assembly_point(layout, c, table_z)[2] for c in target) - s / 2
    return float(place_z + max(tops) + SLOW_ABOVE_NEIGHBOURS - seat_bottom)


def centring_offset(layout: CellLayout, cube_size: float, target: Iterable[Cell],
                    grasp_cell: np.ndarray) -> np.ndarray:
    """The in-plane shift (m) of the grasp point that centres a rigid piece's cubes on its planned cells.
    The assembly's cells are PLACE_GAP wider apart than the piece's cubes, so a piece set down by its grasp
    run's cell alone has its far cubes up to 2.4 mm short of their cells (seed 5008: a placed L 3.8 mm off,
    the next insertion catching its edge); the least-squares fit of the cubes to the cells puts the grasp cell
    off its own cell by the pitch difference times its distance from the cells' centroid."""
    cells = np.asarray(sorted(target), dtype=float)
    pitch_excess = layout.cube_size + PLACE_GAP - cube_size
    return pitch_excess * (cells.mean(axis=0) - np.asarray(grasp_cell, dtype=float))[:2]


def top_down_pose(position: np.ndarray, yaw: float) -> np.ndarray:
    """TCP pose pointing straight down with the closing (x) axis at `yaw` in the table plane."""
    pose = np.eye(4)
    x = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    z = np.array([0.0, 0.0, -1.0])
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = position
    return pose


@dataclass(frozen=True, slots=True)
class Transfer:
    """A top-down transfer of one piece: TCP poses to grasp and release, and the grasp width (m)."""

    pick_tcp: np.ndarray
    place_tcp: np.ndarray
    width: float
    run: GraspRun


def _matching_runs(grid: RestingGrid, target: tuple[Cell, ...], occupied: frozenset[Cell],
                   layout: CellLayout) -> tuple[int, np.ndarray, list[GraspRun]] | None:
    turn = _quarter_turn_cached(tuple(grid.cells), target)
    if turn is None:
        return None
    k, offset = turn
    rot = QUARTER_TURNS[k]
    # Fingers in the assembly must miss placed cubes and, on the floor layer, the L-shaped fixture.
    target_runs = {(tuple(r.centre.tolist()), r.axis): r
                   for r in grasp_runs(target, layout.cube_size, frozenset(occupied), _FIXTURE)}
    runs = []
    for run in grasp_runs(grid.cells, grid.cube_size):
        target_centre = rot @ run.centre + offset
        target_axis = int(abs((rot @ np.eye(3)[run.axis])[1]) > 0.5)
        at_target = target_runs.get((tuple(target_centre.tolist()), target_axis))
        if at_target is not None:
            runs.append(GraspRun(run.centre, run.axis, run.layer, run.width, at_target.lift))
    return k, offset, runs


_FIXTURE = frozenset((x, y, 0) for x in range(-1, 4) for y in range(-1, 4) if x < 0 or y < 0)
_FACE_STEPS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


def cells_beside_figure(cells: Iterable[Cell], figure_cells: Iterable[Cell]) -> tuple[Cell, ...]:
    """The cells outside the figure that share a face with one of `cells`, on or above the table and clear of
    the fixture: where a wrong piece set into `cells` shows the cube the plan does not have."""
    figure = {tuple(int(v) for v in c) for c in figure_cells}
    beside = set()
    for cell in cells:
        for step in _FACE_STEPS:
            near = tuple(int(c) + d for c, d in zip(cell, step, strict=True))
            if near[2] >= 0 and near not in figure and near not in _FIXTURE:
                beside.add(near)
    return tuple(sorted(beside))


def stray_owner(placed: Iterable[tuple[str, Iterable[Cell]]], cell: Cell) -> str | None:
    """The piece placed last among `placed` ((letter, cells) in placement order) with a cell sharing a face with
    `cell`, where stray matter was seen (None when no placed piece touches it)."""
    beside = {tuple(int(c) + d for c, d in zip(cell, step, strict=True)) for step in _FACE_STEPS}
    owner = None
    for letter, cells in placed:
        if any(tuple(int(v) for v in c) in beside for c in cells):
            owner = letter
    return owner


def has_transfer(grid: RestingGrid, target_cells: Iterable[Cell], occupied: frozenset[Cell],
                 layout: CellLayout) -> bool:
    """Whether some top-down transfer moves the resting piece onto `target_cells` (the graspable predicate)."""
    target = tuple(sorted(tuple(int(v) for v in c) for c in target_cells))
    found = _matching_runs(grid, target, occupied, layout)
    return bool(found and found[2])


def plan_transfers(grid: RestingGrid, target_cells: Iterable[Cell], occupied: frozenset[Cell],
                   layout: CellLayout, table_z: float | None = None,
                   shift: Iterable[float] = (0.0, 0.0)) -> list[Transfer]:
    """Every top-down transfer of a resting piece onto `target_cells` of the figure (best grasp first); empty
    when the placement needs a rotation a top-down grasp cannot give, or no grasp leaves the fingers room.
    `table_z` is the height of the table the assembly stands on (default: what the piece rests on); `shift`
    (m, in the table plane) moves the place off the centred one (`skills.nodes.clearance.clearance_shift`)."""
    target = tuple(sorted(tuple(int(v) for v in c) for c in target_cells))
    found = _matching_runs(grid, target, occupied, layout)
    if found is None:
        return []
    k, offset, runs = found
    rot = QUARTER_TURNS[k]
    out = []
    for run in runs:
        target_centre = rot @ run.centre + offset
        pick_pos = grid.world(run.centre) + [0.0, 0.0, run.lift]
        pick_yaw = grid.yaw + (math.pi / 2 if run.axis == 1 else 0.0)
        # The assembly stands on the same table the piece rests on, wherever that table really is.
        floor = grid.origin[2] - grid.cube_size / 2 if table_z is None else table_z
        place_pos = assembly_point(layout, target_centre, floor) + [0.0, 0.0, run.lift]
        place_pos[:2] += centring_offset(layout, grid.cube_size, target, target_centre) + np.asarray(list(shift))
        place_yaw = pick_yaw - grid.yaw + k * math.pi / 2
        out.append(Transfer(top_down_pose(pick_pos, pick_yaw), top_down_pose(place_pos, place_yaw), run.width, run))
    return out
