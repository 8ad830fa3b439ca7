"""The clearance shift of an insertion, as a pure function: where in the table plane a piece is set down so that
its face gaps to its neighbours are as wide as they can be, now and for the pieces still to come.

Along one axis the gap between two face-adjacent cubes of different rigid pieces depends only on the two pieces'
shifts (`base + shift_q - shift_p`), so the largest smallest gap is a system of difference constraints: each
shift between its cell-error bounds, each face pair and fixture face at least the gap. Bellman-Ford decides it,
a bisection finds the largest gap. With the rest of the build (`future`) as free variables the shift also
leaves room for them: three rigid pieces interlocked in one layer (a Z whose two notches hold a B and an L
placed before it, cube seeds 40107, 40279, 40284) have no room at all when each is centred as it comes.

Design: Bellman-Ford is written out here (a few dozen edges on at most 8 nodes, ~120 runs per placement): the
loop costs about what building a sparse matrix for scipy.sparse.csgraph.bellman_ford would, per run. Two
stages: first the largest gap every pair can keep (capped at CLEARANCE_MARGIN); then, holding the others to
that, the largest the target's own pairs can keep; among the shifts that give both, the one nearest centred.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

from skills.nodes.geometry import MAX_CELL_ERROR, PLACE_GAP, assembly_point, planned_centres
from world_model.cell_layout import CellLayout

Cell = tuple[int, int, int]
CLEARANCE_MARGIN = PLACE_GAP  # m: the face gap a placement keeps to each neighbour when it can
FUTURE_FLOOR = 0.0005  # m: a completion whose pieces cannot keep this gap with the placed pieces where they were
# measured leaves the max-min to the completions that can, when some can
_BISECTIONS = 30
_LOWEST_GAP = -0.02  # m: the bisection's floor (bounds alone are always satisfiable)


def _cells(cells: Iterable[Iterable[int]]) -> list[Cell]:
    return [tuple(int(v) for v in c) for c in cells]


class _Axis:
    """The difference-constraint system of one axis: node 0 is the reference (value 0), node i + 1 piece i."""

    def __init__(self, n: int):
        self.n = n
        self.low = [-math.inf] * n
        self.high = [math.inf] * n
        self.pairs: list[tuple[int, int, float, bool]] = []  # (p, q, base, involves the target): shift_q - shift_p + base >= gap
        self.fixture: list[tuple[int, float, bool]] = []  # (p, base, target): shift_p + base >= gap

    def _edges(self, gap: float, own: float) -> list[tuple[int, int, float]]:
        # x_v - x_u <= w as (u, v, w); node 0 is the reference.
        edges = []
        for i in range(self.n):
            if self.high[i] < math.inf:
                edges.append((0, i + 1, self.high[i]))
            if self.low[i] > -math.inf:
                edges.append((i + 1, 0, -self.low[i]))
        for p, q, base, mine in self.pairs:
            edges.append((q + 1, p + 1, base - (own if mine else gap)))
        for p, base, mine in self.fixture:
            edges.append((p + 1, 0, base - (own if mine else gap)))
        return edges

    def _distances(self, edges, source: int, reverse: bool) -> list[float] | None:
        dist = [math.inf] * (self.n + 1)
        dist[source] = 0.0
        if reverse:
            edges = [(v, u, w) for u, v, w in edges]
        for _ in range(self.n + 1):
            changed = False
            for u, v, w in edges:
                if dist[u] + w < dist[v] - 1e-12:
                    dist[v] = dist[u] + w
                    changed = True
            if not changed:
                return dist
        return None  # a negative cycle: infeasible

    def feasible(self, gap: float, own: float) -> bool:
        """Whether every constraint holds with `gap` for the others' pairs and `own` for the target's."""
        dist = self._distances(self._edges(gap, own), 0, reverse=False)
        return dist is not None and dist[0] >= -1e-12

    def interval(self, index: int, gap: float, own: float) -> tuple[float, float] | None:
        """The feasible values of piece `index` at these gaps (None: the constraints do not hold together)."""
        edges = self._edges(gap, own)
        high = self._distances(edges, 0, reverse=False)
        if high is None or high[0] < -1e-12:
            return None
        low = self._distances(edges, 0, reverse=True)
        return -low[index + 1], high[index + 1]


def _largest(test) -> float:
    """The largest gap in [_LOWEST_GAP, CLEARANCE_MARGIN] that `test` accepts (bisection)."""
    if test(CLEARANCE_MARGIN):
        return CLEARANCE_MARGIN
    lo, hi = _LOWEST_GAP, CLEARANCE_MARGIN
    for _ in range(_BISECTIONS):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if test(mid) else (lo, mid)
    return lo


def _axis_systems(layout: CellLayout, target: list[Cell], placed: list[tuple[list[Cell], np.ndarray]],
                  table_z: float | None, future: Sequence[list[Cell]]) -> tuple[_Axis, _Axis]:
    """The difference-constraint systems along x and y of the target (piece 0), the placed pieces (fixed at their
    shifts) and one completion's `future` pieces (free)."""
    s = layout.cube_size
    pieces = [target] + [cells for cells, _ in placed] + list(future)
    fixed = {1 + i: shift for i, (_, shift) in enumerate(placed)}
    centred = [planned_centres(layout, cells, table_z) for cells in pieces]
    owner: dict[Cell, tuple[int, np.ndarray]] = {}
    for index, (cells, centres) in enumerate(zip(pieces, centred, strict=True)):
        for c, centre in zip(cells, centres, strict=True):
            owner.setdefault(c, (index, centre))
    face = np.asarray(layout.assembly_origin[:2], dtype=float)
    systems = (_Axis(len(pieces)), _Axis(len(pieces)))
    for k, system in enumerate(systems):
        for index, cells in enumerate(pieces):
            if index in fixed:
                system.low[index] = system.high[index] = float(fixed[index][k])
                continue
            error = centred[index][:, k] - np.array([assembly_point(layout, c, table_z)[k] for c in cells])
            low, high = float(np.max(-MAX_CELL_ERROR - error)), float(np.min(MAX_CELL_ERROR - error))
            system.low[index], system.high[index] = (low, high) if low <= high else (0.0, 0.0)
        for p, cells in enumerate(pieces):
            for c, centre in zip(cells, centred[p], strict=True):
                n = list(c)
                n[k] += 1
                q, other = owner.get(tuple(n), (p, None))
                if q != p and not (p in fixed and q in fixed) and owner[c][0] == p:
                    system.pairs.append((p, q, float(other[k] - centre[k] - s), 0 in (p, q)))
                if c[2] == 0 and c[k] == 0 and layout.fixture_height > 0 and p not in fixed:
                    system.fixture.append((p, float(centre[k] - s / 2 - face[k]), p == 0))
    return systems


def _common(systems: list[_Axis], gap: float, own: float) -> tuple[float, float] | None:
    """The target's shifts that every system allows at these gaps (None: none)."""
    low, high = -math.inf, math.inf
    for system in systems:
        allowed = system.interval(0, gap, own)
        if allowed is None:
            return None
        low, high = max(low, allowed[0]), min(high, allowed[1])
    return (low, high) if low <= high + 1e-12 else None


def clearance_shift(layout: CellLayout, target: Iterable[Cell],
                    placed: Iterable[tuple[Iterable[Cell], Iterable[float]]],
                    table_z: float | None = None, futures: Sequence[Sequence[Iterable[Cell]]] = ()) -> np.ndarray:
    """The in-plane shift (m) of a centred placement of `target` that keeps its face gaps to the placed pieces
    (given as (cells, their own shift)), to the fixture and, for each completion in `futures` (the pieces still to
    come, free to shift later), between those pieces at CLEARANCE_MARGIN where it can, else as wide as they can
    all be in the completion that leaves the least room; no planned cube moves more than MAX_CELL_ERROR off its
    cell.

    Without `futures` this is the single-piece rule: the margin on each side where it fits, else equal gaps. A
    completion that cannot keep FUTURE_FLOOR along an axis with the placed pieces where they are is dropped there
    when another one can."""
    target = _cells(target)
    placed = [(_cells(cells), np.asarray(list(shift), dtype=float)) for cells, shift in placed]
    completions = {tuple(tuple(_cells(c)) for c in sorted(future, key=sorted)) for future in futures}
    completions = sorted(completions) or [()]
    both = [_axis_systems(layout, target, placed, table_z, [list(c) for c in f]) for f in completions]
    out = np.zeros(2)
    for k in (0, 1):
        systems = [axes[k] for axes in both if axes[k].feasible(_LOWEST_GAP, _LOWEST_GAP)]
        # Only beside a completion that has room: when none has, the build takes one of them and needs what room
        # there is (seeds 102007, 102011: L, planned without its only completion, left Z 0.07 mm to B).
        systems = [system for system in systems if system.feasible(FUTURE_FLOOR, FUTURE_FLOOR)] or systems
        if not systems or _common(systems, _LOWEST_GAP, _LOWEST_GAP) is None:
            continue  # placed pieces measured far off, or completions that want opposite shifts: stay centred
        everyone = _largest(lambda g, systems=systems: _common(systems, g, g) is not None)
        own = _largest(lambda g, systems=systems, everyone=everyone:
                       _common(systems, everyone, max(g, everyone)) is not None)
        own = max(own, everyone)
        low, high = _common(systems, everyone - 1e-10, own - 1e-10) or (0.0, 0.0)
        # A tight slot is a point up to the bisection's precision: its middle, not the end nearer centred.
        out[k] = (low + high) / 2 if high - low < 1e-6 else min(max(0.0, low), high)
    return out


def face_gaps(layout: CellLayout, target: Iterable[Cell], centres: np.ndarray, owner: dict[Cell, np.ndarray],
              axes: Sequence[int] = (0, 1), fixture: bool = False) -> list[float]:
    """The horizontal face gaps (m) along `axes` from a piece's planned cube `centres` (one per target cell) to
    the neighbouring cubes in `owner` (cell -> centre), and with `fixture` to the fixture's faces."""
    s = layout.cube_size
    face = np.asarray(layout.assembly_origin[:2], dtype=float)
    gaps = []
    for c, centre in zip(_cells(target), centres, strict=True):
        for k in axes:
            for sign in (-1, 1):
                n = list(c)
                n[k] += sign
                other = owner.get(tuple(n))
                if other is not None:
                    gaps.append(float(sign * (other[k] - centre[k]) - s))
            if fixture and c[2] == 0 and c[k] == 0:
                gaps.append(float(centre[k] - s / 2 - face[k]))
    return gaps
