"""Assembly orders a robot can execute: pieces go in one at a time, each lowered straight down and resting
on something.

A placement is buildable on an occupancy when its cells are empty, no occupied cell lies above any of its
cells in the same column (it can be lowered straight down), and every lowest cell of the piece (one with
no cell of the same piece right under it) is on the floor (z = 0) or directly on an occupied cell.
An extra feasibility predicate `hook(placement, placed_cells) -> bool` can veto a step (gripper-finger
clearance plugs in there). Orders are searched over subsets of the pieces (at most 2^7 states).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence

from world_model.puzzle.board import Board, board_of
from world_model.puzzle.placements import Cell, Placement

FeasibilityHook = Callable[[Placement, frozenset[Cell]], bool]
StepCost = Callable[[Placement, int, frozenset[Cell]], float]


def ground_first_cost(placement: Placement, step: int, placed_cells: frozenset[Cell]) -> float:
    """Default step cost: late steps weigh more, so pieces on the ground, then low pieces, go first."""
    zs = [z for _, _, z in placement.cells]
    return step * (1.0 + 10.0 * min(zs) + sum(zs) / len(zs))


def buildable(board: Board, pid: int, occupied: int, hook: FeasibilityHook | None = None) -> bool:
    """Whether placement `pid` can go in now on top of `occupied` (and the hook, if any, allows it)."""
    if not board.buildable_now(pid, occupied):
        return False
    return hook is None or hook(board.placements[pid], frozenset(board.cells_of(occupied)))


def order_ids(
    board: Board, ids: Sequence[int], occupied: int = 0, hook: FeasibilityHook | None = None
) -> tuple[int, ...] | None:
    """One executable order of the placements `ids` starting from `occupied`, or None if none exists."""
    ids = tuple(ids)
    n = len(ids)
    full = (1 << n) - 1
    dead: set[int] = set()

    def dfs(done: int, occ: int) -> tuple[int, ...] | None:
        if done == full:
            return ()
        for k in range(n):
            bit = 1 << k
            if done & bit or done | bit in dead:
                continue
            pid = ids[k]
            if buildable(board, pid, occ, hook):
                rest = dfs(done | bit, occ | board.masks[pid])
                if rest is not None:
                    return (pid,) + rest
                dead.add(done | bit)
        return None

    return dfs(0, occupied)


def all_order_ids(
    board: Board, ids: Sequence[int], occupied: int = 0, hook: FeasibilityHook | None = None
) -> Iterator[tuple[int, ...]]:
    """Every executable order of the placements `ids` starting from `occupied`."""
    ids = tuple(ids)
    n = len(ids)
    full = (1 << n) - 1

    def walk(done: int, occ: int, prefix: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
        if done == full:
            yield prefix
            return
        for k in range(n):
            if not done >> k & 1 and buildable(board, ids[k], occ, hook):
                yield from walk(done | 1 << k, occ | board.masks[ids[k]], prefix + (ids[k],))

    return walk(0, occupied, ())


def best_order_ids(
    board: Board,
    ids: Sequence[int],
    occupied: int = 0,
    cost: StepCost = ground_first_cost,
    hook: FeasibilityHook | None = None,
) -> tuple[tuple[int, ...], float] | None:
    """The executable order with the least total step cost (exact, over subsets), and that cost."""
    ids = tuple(ids)
    n = len(ids)
    # best[done] = (cost so far, order so far); subsets in order of size, so each is final when expanded.
    best: dict[int, tuple[float, tuple[int, ...]]] = {0: (0.0, ())}
    for done in sorted(range(1 << n), key=int.bit_count):
        if done not in best:
            continue
        so_far, order = best[done]
        occ = occupied
        for pid in order:
            occ |= board.masks[pid]
        placed = None
        for k in range(n):
            if done >> k & 1 or not buildable(board, ids[k], occ, hook):
                continue
            if placed is None:
                placed = frozenset(board.cells_of(occ))
            total = so_far + cost(board.placements[ids[k]], len(order), placed)
            nxt = done | 1 << k
            if nxt not in best or total < best[nxt][0]:
                best[nxt] = (total, order + (ids[k],))
    final = best.get((1 << n) - 1)
    return None if final is None else (final[1], final[0])


def _ids(board: Board, solution: Iterable[Placement]) -> tuple[int, ...]:
    return tuple(board.placement_id(p) for p in solution)


def _occupied(board: Board, placed: Iterable[Placement]) -> int:
    occ = 0
    for p in placed:
        occ |= board.masks[board.placement_id(p)]
    return occ


def is_executable(
    order: Sequence[Placement],
    figure_cells: Iterable[Cell],
    placed: Iterable[Placement] = (),
    hook: FeasibilityHook | None = None,
) -> bool:
    """Whether the placements can go in in this order, one by one, after `placed`."""
    board = board_of(figure_cells)
    occ = _occupied(board, placed)
    for p in order:
        pid = board.placement_id(p)
        if not buildable(board, pid, occ, hook):
            return False
        occ |= board.masks[pid]
    return True


def has_order(
    solution: Iterable[Placement], figure_cells: Iterable[Cell], hook: FeasibilityHook | None = None
) -> bool:
    """Whether some executable order builds this solution."""
    board = board_of(figure_cells)
    return order_ids(board, _ids(board, solution), hook=hook) is not None


def find_order(
    solution: Iterable[Placement], figure_cells: Iterable[Cell], hook: FeasibilityHook | None = None
) -> tuple[Placement, ...] | None:
    """One executable order of the solution's placements, or None."""
    board = board_of(figure_cells)
    found = order_ids(board, _ids(board, solution), hook=hook)
    return None if found is None else tuple(board.placements[i] for i in found)


def all_orders(
    solution: Iterable[Placement], figure_cells: Iterable[Cell], hook: FeasibilityHook | None = None
) -> list[tuple[Placement, ...]]:
    """Every executable order of the solution's placements."""
    board = board_of(figure_cells)
    return [
        tuple(board.placements[i] for i in o) for o in all_order_ids(board, _ids(board, solution), hook=hook)
    ]


def best_order(
    solution: Iterable[Placement],
    figure_cells: Iterable[Cell],
    cost: StepCost = ground_first_cost,
    hook: FeasibilityHook | None = None,
) -> tuple[Placement, ...] | None:
    """The executable order with the least total cost (default: ground first, low first), or None."""
    board = board_of(figure_cells)
    found = best_order_ids(board, _ids(board, solution), cost=cost, hook=hook)
    return None if found is None else tuple(board.placements[i] for i in found[0])
