"""Exact-cover solver over bitsets: a depth-first search that always fills the lowest empty cell.

Every placement is an integer mask; the search keeps the occupied mask and the set of used pieces and only
tries the placements whose lowest cell is the lowest empty cell (any other cover of that cell would have
to reach below it, where everything is full). That is Knuth's Algorithm X with the "first uncovered
column" rule; the bit tricks replace dancing links.
Enumeration fixes the P piece at one placement per orbit of the figure's symmetry group and expands the
solutions found by the group (each P orbit contributes |orbit| copies); on the cube (4 orbits of P's 64
placements) that is about a tenth of the plain search.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Literal

from world_model.puzzle.board import Board, board_of
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.puzzle.placements import Cell, Placement
from world_model.puzzle.symmetry import Symmetry, figure_symmetries, placement_permutation

Solution = tuple[Placement, ...]  # one placement per piece, in PIECES order
SolutionIds = tuple[int, ...]  # the same as board placement ids, ascending (= PIECES order)
UpTo = Literal["none", "rotation", "rotation+reflection"]

# Symmetry breaking fixes an achiral piece, so a reflection maps its placements to its own placements.
_FIXED_PIECE = PIECE_LETTERS.index("P")


def _tables(board: Board, skip_piece: int | None) -> list[list[tuple[int, int, int]]]:
    """Per cell, the (piece bit, mask, id) of the placements whose lowest cell it is."""
    tables: list[list[tuple[int, int, int]]] = [[] for _ in range(board.n_cells)]
    for pid, (piece, mask, low) in enumerate(zip(board.piece_of, board.masks, board.lowest, strict=True)):
        if piece != skip_piece:
            tables[low].append((1 << piece, mask, pid))
    return tables


def _search(
    board: Board,
    occupied: int,
    used: int,
    prefix: tuple[int, ...],
    tables: list[list[tuple[int, int, int]]],
    limit: int | None,
) -> list[SolutionIds]:
    full = board.full
    found: list[SolutionIds] = []
    stack = list(prefix)

    def dfs(occ: int, used_pieces: int) -> bool:
        free = ~occ & full
        for pbit, mask, pid in tables[(free & -free).bit_length() - 1]:
            if used_pieces & pbit or occ & mask:
                continue
            new = occ | mask
            stack.append(pid)
            if new == full:
                found.append(tuple(sorted(stack)))
                if limit is not None and len(found) >= limit:
                    return True
            elif dfs(new, used_pieces | pbit):
                return True
            stack.pop()
        return False

    if occupied == full:
        return [tuple(sorted(stack))]
    dfs(occupied, used)
    return found


def cover_ids(
    board: Board, occupied: int = 0, used_pieces: int = 0, limit: int | None = None
) -> list[SolutionIds]:
    """Exact covers of the empty cells by the unused pieces (bit i of `used_pieces` = PIECES[i]), as ids."""
    return _search(board, occupied, used_pieces, (), _cached_tables(board, None), limit)


# Keyed by the board itself (identity-hashed), which also keeps it alive.
_TABLES: dict[tuple[Board, int | None], list[list[tuple[int, int, int]]]] = {}


def _cached_tables(board: Board, skip_piece: int | None) -> list[list[tuple[int, int, int]]]:
    key = (board, skip_piece)
    if key not in _TABLES:
        _TABLES[key] = _tables(board, skip_piece)
    return _TABLES[key]


@dataclass(frozen=True, slots=True)
class _Orbit:
    representative: int  # placement id of the fixed piece
    members: tuple[int, ...]
    # For each member, one group element mapping the representative onto it (a coset representative).
    carriers: tuple[Symmetry, ...]
    stabilizer: tuple[Symmetry, ...]


def _orbits(board: Board, group: tuple[Symmetry, ...]) -> list[_Orbit]:
    seen: set[int] = set()
    orbits = []
    permutations = [placement_permutation(board, g) for g in group]
    for pid in board.ids_of_piece[_FIXED_PIECE]:
        if pid in seen:
            continue
        members: dict[int, Symmetry] = {}
        stabilizer = []
        for g, permutation in zip(group, permutations, strict=True):
            image = permutation[pid]
            members.setdefault(image, g)
            if image == pid:
                stabilizer.append(g)
        seen.update(members)
        orbits.append(_Orbit(pid, tuple(members), tuple(members.values()), tuple(stabilizer)))
    return orbits


def _fixed_piece_solutions(board: Board, representative: int) -> list[SolutionIds]:
    return _search(
        board,
        board.masks[representative],
        1 << _FIXED_PIECE,
        (representative,),
        _cached_tables(board, _FIXED_PIECE),
        None,
    )


def _image(solution: SolutionIds, permutation: tuple[int, ...]) -> SolutionIds:
    return tuple(sorted(permutation[pid] for pid in solution))


def solution_ids(board: Board, up_to: UpTo = "none") -> list[SolutionIds]:
    """All solutions as sorted placement ids; with `up_to`, one canonical (smallest) per symmetry class."""
    if up_to not in ("none", "rotation", "rotation+reflection"):
        raise ValueError(f"up_to must be 'none', 'rotation' or 'rotation+reflection', not {up_to!r}")
    group = figure_symmetries(board.cells, reflections=up_to == "rotation+reflection")
    out: list[SolutionIds] = []
    for orbit in _orbits(board, group):
        base = _fixed_piece_solutions(board, orbit.representative)
        if up_to == "none":
            for g in orbit.carriers:
                permutation = placement_permutation(board, g)
                out.extend(_image(s, permutation) for s in base)
        else:
            # Two solutions with the fixed piece at the representative are equivalent only through its stabilizer.
            permutations = [placement_permutation(board, g) for g in orbit.stabilizer]
            out.extend({min(_image(s, p) for p in permutations) for s in base})
    if up_to != "none":
        # Canonical form of a class: its smallest member under the whole group.
        permutations = [placement_permutation(board, g) for g in group]
        out = sorted(min(_image(s, p) for p in permutations) for s in out)
    return out


def count_solution_ids(board: Board) -> int:
    """The number of solutions, without building them: each orbit's count times the orbit size."""
    group = figure_symmetries(board.cells)
    return sum(
        len(_fixed_piece_solutions(board, orbit.representative)) * len(orbit.members)
        for orbit in _orbits(board, group)
    )


def to_solution(board: Board, ids: Iterable[int]) -> Solution:
    """Placements of a solution given as board ids, in PIECES order."""
    return tuple(board.placements[i] for i in sorted(ids))


def first_solution_ids(board: Board) -> SolutionIds | None:
    """One solution as ids, or None: the P piece goes first (it branches least), at each placement in turn."""
    tables = _cached_tables(board, _FIXED_PIECE)
    for r in board.ids_of_piece[_FIXED_PIECE]:
        found = _search(board, board.masks[r], 1 << _FIXED_PIECE, (r,), tables, 1)
        if found:
            return found[0]
    return None


def first_solution(figure_cells: Iterable[Cell]) -> Solution | None:
    """One solution of the figure, or None if it has none."""
    board = board_of(figure_cells)
    found = first_solution_ids(board)
    return to_solution(board, found) if found is not None else None


def solutions(figure_cells: Iterable[Cell], up_to: UpTo = "none") -> list[Solution]:
    """Every solution of the figure, or one per class up to rotation (and reflection) of the figure."""
    board = board_of(figure_cells)
    return [to_solution(board, s) for s in solution_ids(board, up_to)]


def iter_solutions(figure_cells: Iterable[Cell]) -> Iterator[Solution]:
    """Solutions one at a time in search order, without symmetry (stops as soon as the caller does)."""
    board = board_of(figure_cells)
    tables = _cached_tables(board, None)
    full = board.full

    def walk(occ: int, used: int, stack: tuple[int, ...]) -> Iterator[SolutionIds]:
        free = ~occ & full
        for pbit, mask, pid in tables[(free & -free).bit_length() - 1]:
            if used & pbit or occ & mask:
                continue
            if occ | mask == full:
                yield tuple(sorted(stack + (pid,)))
            else:
                yield from walk(occ | mask, used | pbit, stack + (pid,))

    for ids in walk(0, 0, ()):
        yield to_solution(board, ids)


def count_solutions(figure_cells: Iterable[Cell]) -> int:
    """The number of solutions of the figure (all of them, not up to symmetry)."""
    return count_solution_ids(board_of(figure_cells))


@dataclass(frozen=True, slots=True)
class SearchResult:
    """A solution count with one solution (or None) and the seconds the search took."""

    count: int
    example: Solution | None
    seconds: float


def search(figure_cells: Iterable[Cell]) -> SearchResult:
    """Count the figure's solutions and keep one, timing the whole search."""
    start = time.perf_counter()
    board = board_of(figure_cells)
    count = count_solution_ids(board)
    first = first_solution_ids(board) if count else None
    example = to_solution(board, first) if first is not None else None
    return SearchResult(count, example, time.perf_counter() - start)


def completable(occupancy_bits: int, remaining_pieces_mask: int, buildable: bool = True) -> bool:
    """Cube shortcut for `cube_oracle.completable`: can the remaining pieces still fill the cube?"""
    from world_model.puzzle.cube_oracle import completable as cube_completable

    return cube_completable(occupancy_bits, remaining_pieces_mask, buildable)


def clear_caches() -> None:
    """Forget every table built so far (piece orientations, boards, search tables, symmetries), so the next
    call starts as in a fresh process, e.g. to time cold runs."""
    from world_model.puzzle import board, placements, rotations, symmetry

    for cached in (
        rotations.orientations,
        rotations.orientation_rotations,
        rotations.orientation_array,
        placements.orientation_table,
        board.board_for,
        board._cell_positions,
        symmetry._figure_symmetries,
        symmetry.placement_permutation,
    ):
        cached.cache_clear()
    _TABLES.clear()
