"""Can a partial assembly still be completed with the remaining pieces, and how?

With `buildable=True` (the default) a completion must also be executable from the current occupancy:
the remaining pieces go in one at a time, each lowered straight down and resting on something (see
`assembly`), and the optional hook may veto steps. With `buildable=False` any exact cover of the empty
cells by the remaining pieces counts. The search enumerates exact covers of the empty cells (lowest empty
cell first) and returns the first one that has an executable order; answers are memoised per
(occupancy bits, remaining pieces mask), so repeated questions, as an expectimax asks them, are free.
The search cuts branches that checkerboard parity rules out; that never changes an answer.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

from world_model.puzzle.assembly import FeasibilityHook, order_ids
from world_model.puzzle.board import Board, board_of
from world_model.puzzle.pieces import PIECE_LETTERS, PIECES
from world_model.puzzle.placements import Cell, Placement

_SIZES = tuple(p.size for p in PIECES)


def pieces_mask(letters: Iterable[str]) -> int:
    """The remaining-pieces mask of some piece letters (bit i = PIECES[i])."""
    mask = 0
    for letter in letters:
        mask |= 1 << PIECE_LETTERS.index(letter)
    return mask


@dataclass(eq=False)
class Completer:
    """Memoised completion oracle for one board, one rule (buildable or cover only) and one hook."""

    board: Board
    buildable: bool = True
    hook: FeasibilityHook | None = None
    memo: dict[int, tuple[int, ...] | None] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        board = self.board
        # Checkerboard parity: a piece covers some more (or fewer) cells with x + y + z even than odd, so the
        # remaining pieces can only fill a region whose imbalance is a sum of their own; where it is not,
        # the search below cuts the branch at once (on random cube states, 7x fewer nodes at worst).
        even = sum(1 << i for i, (x, y, z) in enumerate(board.cells) if (x + y + z) % 2 == 0)
        self._even = even
        self._tables: list[list[tuple[int, int, int, int]]] = [[] for _ in range(board.n_cells)]
        imbalances: list[set[int]] = [set() for _ in PIECES]
        for pid, mask in enumerate(board.masks):
            # A placement hanging over a cell outside the figure can never rest on anything.
            if self.buildable and not board.can_rest[pid]:
                continue
            piece = board.piece_of[pid]
            imbalance = 2 * (mask & even).bit_count() - mask.bit_count()
            imbalances[piece].add(imbalance)
            self._tables[board.lowest[pid]].append((1 << piece, mask, pid, imbalance))
        # _sums[used] has bit (s + offset) set when the pieces not in `used` can have imbalance s in all; the
        # offset keeps every partial sum (within +-27) and every region's imbalance (within +-cells) >= 0.
        offset = self._offset = max(board.n_cells, sum(_SIZES))
        self._sums = [0] * (1 << len(PIECES))
        for used in range((1 << len(PIECES)) - 1, -1, -1):
            free_pieces = ~used & ((1 << len(PIECES)) - 1)
            if not free_pieces:
                self._sums[used] = 1 << offset
                continue
            low = (free_pieces & -free_pieces).bit_length() - 1
            rest = self._sums[used | 1 << low]
            total = 0
            for imbalance in imbalances[low]:
                total |= rest << imbalance if imbalance >= 0 else rest >> -imbalance
            self._sums[used] = total

    def completion(self, occupied: int, remaining: int) -> tuple[int, ...] | None:
        """Placement ids that complete the figure (in an executable order when buildable), or None."""
        key = occupied | remaining << self.board.n_cells
        if key in self.memo:
            return self.memo[key]
        result = self._solve(occupied, remaining)
        self.memo[key] = result
        return result

    def completable(self, occupied: int, remaining: int) -> bool:
        """Whether the remaining pieces (mask, bit i = PIECES[i]) can still complete the figure."""
        return self.completion(occupied, remaining) is not None

    def _solve(self, occupied: int, remaining: int) -> tuple[int, ...] | None:
        empty = self.board.full & ~occupied
        if empty.bit_count() != sum(s for i, s in enumerate(_SIZES) if remaining >> i & 1):
            return None
        if empty == 0:
            return ()
        used = (1 << len(PIECES)) - 1 & ~remaining
        for cover in self._covers(occupied, used):
            if not self.buildable:
                return cover
            order = order_ids(self.board, cover, occupied, self.hook)
            if order is not None:
                return order
        return None

    def _covers(self, occupied: int, used: int) -> Iterator[tuple[int, ...]]:
        full, tables, sums, offset = self.board.full, self._tables, self._sums, self._offset
        empty = full & ~occupied
        balance = 2 * (empty & self._even).bit_count() - empty.bit_count() + offset

        def walk(occ: int, used_pieces: int, bal: int, stack: tuple[int, ...]) -> Iterator[tuple[int, ...]]:
            free = ~occ & full
            for pbit, mask, pid, imbalance in tables[(free & -free).bit_length() - 1]:
                if used_pieces & pbit or occ & mask:
                    continue
                if occ | mask == full:
                    yield stack + (pid,)
                elif sums[used_pieces | pbit] >> (bal - imbalance) & 1:
                    yield from walk(occ | mask, used_pieces | pbit, bal - imbalance, stack + (pid,))

        if not sums[used] >> balance & 1:
            return iter(())
        return walk(occupied, used, balance, ())


def can_complete(
    figure_cells: Iterable[Cell],
    placed: Iterable[Placement],
    remaining: Iterable[str],
    buildable: bool = True,
    hook: FeasibilityHook | None = None,
) -> bool:
    """Whether the placed pieces plus the remaining ones (letters) can still fill the figure."""
    return complete(figure_cells, placed, remaining, buildable, hook) is not None


def complete(
    figure_cells: Iterable[Cell],
    placed: Iterable[Placement],
    remaining: Iterable[str],
    buildable: bool = True,
    hook: FeasibilityHook | None = None,
) -> tuple[Placement, ...] | None:
    """One completion: placements of the remaining pieces, in an executable order when buildable."""
    board = board_of(figure_cells)
    occupied = 0
    for p in placed:
        mask = board.masks[board.placement_id(p)]
        if occupied & mask:
            raise ValueError(f"placed piece {p.piece} at {p.cells} overlaps another placed piece")
        occupied |= mask
    found = Completer(board, buildable, hook).completion(occupied, pieces_mask(remaining))
    return None if found is None else tuple(board.placements[i] for i in found)
