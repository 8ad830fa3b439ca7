"""The exact placement planner under the robot's constraints, as pure functions: an order of top-down
transfers that fills the figure, where each step can be lowered straight down, rests on what is there,
is reachable from the piece's resting pose by at most two flips on the stand and a quarter turn, and leaves
the fingers room.

It filters the figure's exact-cover solutions (world_model.puzzle.solver, cached per figure) to those that
agree with the placed pieces and whose every remaining placement the flips and a quarter turn reach, then
searches an executable order of each (at most 2^7 states) with the finger-room check as the feasibility hook.
A piece's flips happen right before its insertion, so the stand is free for every piece but the first step's
(`first_letter`: the piece already on the stand must go next).

`unknown` letters are pieces not seen now (or whose rest estimate is doubted): they are assumed to reach any
placement (two flips reach every rest class) that a top-down transfer can insert (room for the fingers) and are
never the first step, so a build goes on with the pieces that are seen while the missing one is searched for (the
next cycles look again).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import cache

import numpy as np

from skills.nodes.flips import MAX_FLIPS, reachable_rests, transfer_chains
from skills.nodes.geometry import QUARTER_TURNS, RestingGrid
from world_model.cell_layout import CellLayout
from world_model.puzzle.board import board_of
from world_model.puzzle.rotations import normalize

Cell = tuple[int, int, int]
Step = tuple[str, tuple[Cell, ...]]


COMPLETIONS_LIMIT = 48  # completions the clearance shift balances (the first placement of the cube has ~20, 33 solutions)


@cache
def figure_solutions(figure_cells: tuple[Cell, ...]) -> tuple[tuple[tuple[str, tuple[Cell, ...]], ...], ...]:
    """Every solution of the figure as ((letter, cells), ...) (cached; 11,520 for the cube)."""
    from world_model.puzzle.solver import solutions

    return tuple(tuple((p.piece, p.cells) for p in sol) for sol in solutions(figure_cells))


def reachable_shapes(grid: RestingGrid, layout: CellLayout | None = None,
                     max_flips: int = MAX_FLIPS) -> frozenset[tuple[Cell, ...]]:
    """Normalised shapes a resting piece can be turned into: quarter turns about the vertical of every rest
    at most `max_flips` flips on the stand reach (without a layout: quarter turns only)."""
    import numpy as np

    rests = {grid.cells} if layout is None or max_flips == 0 else reachable_rests(grid.cells, layout, max_flips)
    return frozenset(normalize(np.array(rest, dtype=int) @ turn.T) for rest in rests for turn in QUARTER_TURNS)


def flips_needed(grid: RestingGrid, cells, occupied: frozenset[Cell], layout: CellLayout,
                 max_flips: int = MAX_FLIPS) -> int | None:
    """Fewest flips after which a top-down transfer moves the piece onto `cells` (None: not within max_flips)."""
    chains = transfer_chains(grid.cells, cells, occupied, layout, max_flips)
    return len(chains[0]) if chains else None


def _order(steps: list[Step], occupied: frozenset[Cell], board, grids: Mapping[str, RestingGrid],
           layout: CellLayout, veto: frozenset, first_letter: str | None = None,
           unknown: frozenset[str] = frozenset(), direct_first: bool = False) -> list[Step] | None:
    dead: set[int] = set()

    def dfs(done: int, occ: frozenset[Cell]) -> list[Step] | None:
        if done == (1 << len(steps)) - 1:
            return []
        if done in dead:
            return None
        occ_mask = board.mask_of(occ)
        for i, (letter, cells) in enumerate(steps):
            if done >> i & 1 or (done == 0 and ((letter, cells) in veto or first_letter not in (None, letter)
                                                or letter in unknown)):
                continue
            pid = board.id_of_cells(letter, cells)
            if pid is None or not board.buildable_now(pid, occ_mask):
                continue
            if letter not in unknown:
                chains = transfer_chains(grids[letter].cells, cells, occ, layout, MAX_FLIPS)
                if not chains or (done == 0 and direct_first and chains[0]):
                    continue
            elif not transfer_chains(normalize(cells), cells, occ, layout, 0):
                # Any rest, but still a top-down insertion: the fingers need room there (trial seed 21178: A,
                # doubted, was left a slot no grasp reaches, and the build ended with no placement for it).
                continue
            rest = dfs(done | 1 << i, occ | frozenset(cells))
            if rest is not None:
                return [(letter, cells), *rest]
        dead.add(done)
        return None

    return dfs(0, occupied)


def _order_from(start: Step, rest: list[Step], occupied: frozenset[Cell], board, grids: Mapping[str, RestingGrid],
                layout: CellLayout, unknown: frozenset[str], direct_first: bool = False) -> list[Step] | None:
    """An executable order of the steps of `rest` that begins with `start`, or None."""
    order = _order([start, *[s for s in rest if s != start]], occupied, board, grids, layout, frozenset(),
                   unknown=unknown, direct_first=direct_first)
    return order if order is not None and order[0] == start else None


def candidate_solutions(figure_cells: Iterable[Cell], placed: Iterable[Step],
                        grids: Mapping[str, RestingGrid], layout: CellLayout | None = None,
                        unknown: frozenset[str] = frozenset()) -> list[list[Step]]:
    """The remaining steps of every solution that keeps the placed pieces and that flips (with a layout) and
    quarter turns can reach (any placement for an `unknown` letter)."""
    figure = tuple(sorted(tuple(c) for c in figure_cells))
    placed_set = {(k, tuple(sorted(c))) for k, c in placed}
    shapes = {k: reachable_shapes(g, layout) for k, g in grids.items() if k not in unknown}
    out = []
    for sol in _solutions_with_shapes(figure):
        rest = []
        ok = True
        for letter, cells, shape in sol:
            if (letter, cells) in placed_set:
                continue
            if letter not in unknown and (letter not in shapes or shape not in shapes[letter]):
                ok = False
                break
            rest.append((letter, cells))
        if ok and len(rest) + len(placed_set) == len(sol):
            out.append(rest)
    return out


@cache
def _solutions_with_shapes(figure: tuple[Cell, ...]) -> tuple[tuple[tuple[str, tuple[Cell, ...], tuple[Cell, ...]], ...], ...]:
    """The figure's solutions with each placement's normalised shape (computed once per figure)."""
    return tuple(tuple((letter, cells, normalize(cells)) for letter, cells in sol) for sol in figure_solutions(figure))


def plan_sequence(figure_cells: Iterable[Cell], placed: Iterable[Step], grids: Mapping[str, RestingGrid],
                  layout: CellLayout, veto: set | frozenset = frozenset(),
                  first_letter: str | None = None, unknown: frozenset[str] = frozenset(),
                  direct_first: bool = False) -> list[Step] | None:
    """An executable order of transfers of the pieces in `grids` and the `unknown` letters filling the rest of
    the figure after the `placed` (letter, cells) steps, or None; its first step avoids the `veto` (letter,
    cells) pairs, moves a piece that is not `unknown`, when given moves `first_letter`, and with
    `direct_first` needs no flip (the stand is taken)."""
    placed = [(k, tuple(sorted(c))) for k, c in placed]
    board = board_of(tuple(figure_cells))
    occupied = frozenset(c for _, cells in placed for c in cells)
    unknown = frozenset(unknown)
    for rest in candidate_solutions(figure_cells, placed, grids, layout, unknown):
        order = _order(rest, occupied, board, grids, layout, frozenset(veto), first_letter, unknown, direct_first)
        if order is not None:
            return order
    return None


def first_steps(figure_cells: Iterable[Cell], placed: Iterable[Step], grids: Mapping[str, RestingGrid],
                layout: CellLayout, veto: set | frozenset = frozenset(), limit: int = 64,
                first_letter: str | None = None, unknown: frozenset[str] = frozenset(),
                direct_first: bool = False) -> list[Step]:
    """Distinct next steps that start some executable completion (at most `limit` solutions examined in
    full), for a chooser to pick among; only steps of `first_letter` when given, never of an `unknown` one,
    with `direct_first` only steps that need no flip."""
    placed = [(k, tuple(sorted(c))) for k, c in placed]
    board = board_of(tuple(figure_cells))
    occupied = frozenset(c for _, cells in placed for c in cells)
    unknown = frozenset(unknown)
    found: dict[Step, None] = {}
    examined = 0
    for rest in candidate_solutions(figure_cells, placed, grids, layout, unknown):
        starts = [s for s in rest if s not in found and s not in veto and first_letter in (None, s[0])
                  and s[0] not in unknown]
        for start in starts:
            if _order_from(start, rest, occupied, board, grids, layout, unknown, direct_first) is not None:
                found[start] = None
        examined += 1
        if examined >= limit:
            break
    return list(found)


def undo_depth(figure_cells: Iterable[Cell], placed: Iterable[Step], grids: Mapping[str, RestingGrid],
               layout: CellLayout, unknown: frozenset[str] = frozenset()) -> int | None:
    """Fewest last placements to take out so that a full build exists with every seen piece planned from the rest
    it is seen in (each piece taken out rests as it sat in the assembly: take-outs set it down that way); None
    when no depth does (the seen rests themselves are the dead end). A dead end caused by a piece whose rest has
    no plan with the placed pieces is usually rooted several placements back (trial seed 21178: A's rest changed
    after the first placement, the build went on with A doubted, and undoing only the last one repeated it)."""
    placed = [(k, tuple(sorted(c))) for k, c in placed]
    cube = layout.cube_size
    for depth in range(1, len(placed) + 1):
        kept, removed = placed[:-depth], placed[-depth:]
        trial = dict(grids)
        for letter, cells in removed:
            trial[letter] = RestingGrid(0.0, np.zeros(3), normalize(cells), cube)
        if plan_sequence(figure_cells, kept, trial, layout, unknown=frozenset(unknown) - {k for k, _ in removed}):
            return depth
    return None


def completions_after(figure_cells: Iterable[Cell], placed: Iterable[Step], step: Step,
                      grids: Mapping[str, RestingGrid], layout: CellLayout,
                      unknown: frozenset[str] = frozenset(), limit: int = COMPLETIONS_LIMIT) -> list[list[Step]]:
    """The steps after `step` of up to `limit` executable completions that start with it (the pieces' rests as
    seen, else every other piece's rest doubted), for the clearance shift to leave room for; empty when none is
    found. Each completion's cells differ from the others' (two that differ only in letters constrain alike)."""
    placed = [(k, tuple(sorted(c))) for k, c in placed]
    step = (step[0], tuple(sorted(tuple(int(v) for v in c) for c in step[1])))
    board = board_of(tuple(figure_cells))
    occupied = frozenset(c for _, cells in placed for c in cells)
    others = frozenset(k for k in grids if k != step[0])
    for doubted in (frozenset(unknown), frozenset(unknown) | others):
        known = {k: g for k, g in grids.items() if k not in doubted}
        found: dict[frozenset, list[Step]] = {}
        for rest in candidate_solutions(figure_cells, placed, known, layout, doubted):
            key = frozenset(cells for _, cells in rest)
            if step not in rest or key in found:
                continue
            order = _order_from(step, rest, occupied, board, known, layout, doubted)
            if order is not None:
                found[key] = order[1:]
                if len(found) == limit:
                    break
        if found:
            return list(found.values())
    return []


def solution_completions(figure_cells: Iterable[Cell], placed: Iterable[Step], step: Step,
                         limit: int = COMPLETIONS_LIMIT) -> list[list[tuple[Cell, ...]]]:
    """The cells of the other pieces of up to `limit` solutions of the figure that hold the `placed` pieces and
    the `step` (letters and cells), each with distinct cells; whether the pieces' rests and the stacking order
    allow them is not checked (completions_after does)."""
    keep = {(k, tuple(sorted(tuple(int(v) for v in c) for c in cells))) for k, cells in [*placed, step]}
    found: dict[frozenset, list[tuple[Cell, ...]]] = {}
    for solution in figure_solutions(tuple(sorted(tuple(int(v) for v in c) for c in figure_cells))):
        if keep <= set(solution):
            rest = [cells for letter, cells in solution if (letter, cells) not in keep]
            found.setdefault(frozenset(rest), rest)
            if len(found) == limit:
                break
    return list(found.values())
