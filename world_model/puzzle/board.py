"""A figure as bitsets: every placement of every piece as an integer cell mask, plus the masks that say
whether it can be lowered straight down and rests on something.

Bit i of a mask is `cells[i]`, the figure's cells in (z, y, x) order, so for the 3x3x3 cube bit i is cell
x + 3y + 9z, as in `action_space`. Placement ids are positions in `placements`, which lists the pieces in
PIECES order (each piece's placements in `placements(letter, cells)` order).

The masks are computed with numpy for all placements at once; `Placement` objects are made on first use
(`PlacementList`), because making all of them was most of a cold start.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import overload

import numpy as np

from world_model.puzzle.pieces import PIECE_LETTERS, PIECES
from world_model.puzzle.placements import Cell, Placement, PlacementArrays, figure_grid, placement_arrays

# Masks of up to 63 cells fit in int64; larger figures fall back to Python ints in object arrays.
_INT64_CELLS = 63


class PlacementList(Sequence[Placement]):
    """A board's placements by id, read-only; each `Placement` is made the first time it is asked for."""

    __slots__ = ("_rows", "_made")

    def __init__(self, rows: PlacementArrays) -> None:
        self._rows = rows
        self._made: list[Placement | None] = [None] * len(rows)

    def __len__(self) -> int:
        return len(self._made)

    @overload
    def __getitem__(self, index: int) -> Placement: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[Placement, ...]: ...

    def __getitem__(self, index: int | slice) -> Placement | tuple[Placement, ...]:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self))))
        made = self._made[index]  # raises IndexError like a tuple, and handles negative ids
        if made is None:
            made = self._made[index] = self._rows.placement(index % len(self._made))
        return made

    def __repr__(self) -> str:
        return f"PlacementList({len(self)} placements)"


# eq=False: boards are cached per figure, so identity is equality and hashing is cheap.
@dataclass(frozen=True, slots=True, eq=False)
class Board:
    """Bitset tables of one figure: cell bits, placement masks, and the masks the build rules use."""

    cells: tuple[Cell, ...]
    piece_of: tuple[int, ...]  # piece index (into PIECES) of each placement id
    masks: tuple[int, ...]
    above: tuple[int, ...]  # figure cells above the placement's cells: must be empty to lower it
    support: tuple[int, ...]  # cells directly under its lowest cells (not on the floor): must be filled
    can_rest: tuple[bool, ...]  # False when a lowest cell hangs over a cell outside the figure
    ids_of_piece: tuple[tuple[int, ...], ...]
    full: int
    lowest: tuple[int, ...]  # bit index of each placement's lowest cell (its first cell in (z, y, x) order)
    rows: PlacementArrays = field(repr=False)  # the placements as numpy arrays, row = id
    placements: PlacementList = field(repr=False)  # the Placement of each id, made on first use
    _ids: dict[tuple[int, int], int] = field(default_factory=dict, repr=False)
    _by_cells: dict[tuple[str, tuple[Cell, ...]], int] = field(default_factory=dict, repr=False)

    @property
    def n_cells(self) -> int:
        """Number of cells in the figure."""
        return len(self.cells)

    @property
    def id_by_cells(self) -> dict[tuple[str, tuple[Cell, ...]], int]:
        """Placement id by (piece letter, sorted cells), built on first use (it makes every Placement)."""
        if not self._by_cells and self.masks:
            self._by_cells.update({(p.piece, p.cells): i for i, p in enumerate(self.placements)})
        return self._by_cells

    def bit(self, cell: Cell) -> int:
        """The mask bit of one figure cell."""
        return 1 << _cell_positions(self.cells)[cell]

    def mask_of(self, cells: Iterable[Cell]) -> int:
        """The mask of some figure cells; KeyError for a cell outside the figure."""
        positions = _cell_positions(self.cells)
        mask = 0
        for cell in cells:
            mask |= 1 << positions[tuple(cell)]
        return mask

    def cells_of(self, mask: int) -> tuple[Cell, ...]:
        """The figure cells set in a mask, in bit order."""
        return tuple(c for i, c in enumerate(self.cells) if mask >> i & 1)

    def placement_id(self, placement: Placement) -> int:
        """The id of a placement (matched by piece and cells) on this board."""
        found = self.id_of_cells(placement.piece, placement.cells)
        if found is None:
            raise KeyError((placement.piece, placement.cells))
        return found

    def id_of_cells(self, letter: str, cells: Iterable[Cell]) -> int | None:
        """The id of the placement of `letter` filling exactly `cells`, or None if there is none."""
        if letter not in PIECE_LETTERS:
            return None
        cells = [tuple(c) for c in cells]
        try:
            mask = self.mask_of(cells)
        except KeyError:
            return None
        if mask.bit_count() != len(cells):  # a repeated cell
            return None
        return self._id_index().get((PIECE_LETTERS.index(letter), mask))

    def ids_of_masks(self, pieces: Iterable[int], masks: Iterable[int]) -> list[int]:
        """The ids of the placements of pieces (indices into PIECES) with these cell masks; KeyError for
        a pair that is no placement."""
        index = self._id_index()
        return [index[key] for key in zip(pieces, masks, strict=True)]

    def _id_index(self) -> dict[tuple[int, int], int]:
        if not self._ids:
            self._ids.update({key: i for i, key in enumerate(zip(self.piece_of, self.masks, strict=True))})
        return self._ids

    def buildable_now(self, pid: int, occupied: int) -> bool:
        """Whether placement `pid` fits, can be lowered straight down and rests on the floor or on cubes."""
        return (
            self.can_rest[pid]
            and not occupied & (self.masks[pid] | self.above[pid])
            and occupied & self.support[pid] == self.support[pid]
        )


@cache
def _cell_positions(cells: tuple[Cell, ...]) -> dict[Cell, int]:
    return {c: i for i, c in enumerate(cells)}


def _column_above(cells: list[list[int]], dtype: type) -> np.ndarray:
    """For each figure cell (in (z, y, x) order), the mask of the figure cells above it in its column."""
    running: dict[tuple[int, int], int] = {}
    above = [0] * len(cells)
    # Walking the cells backwards meets every column top-down.
    for i in range(len(cells) - 1, -1, -1):
        x, y, _ = cells[i]
        above[i] = running.get((x, y), 0)
        running[(x, y)] = above[i] | 1 << i
    return np.array(above, dtype=dtype)


def position_masks(positions: np.ndarray, n_cells: int) -> list[int]:
    """The cell mask of each row of cell positions (k, n), as Python ints; repeated positions are fine."""
    if n_cells <= _INT64_CELLS:
        return np.bitwise_or.reduce(np.int64(1) << positions, axis=-1).tolist()
    return [sum(1 << p for p in set(row)) for row in positions.tolist()]


@cache
def board_for(cells: frozenset[Cell]) -> Board:
    """The (cached) board of a figure given as a frozenset of cells."""
    grid = figure_grid(cells)
    rows = placement_arrays(grid)
    figure = grid.cells.tolist() if grid is not None else []
    dtype = np.int64 if len(figure) <= _INT64_CELLS else object
    one, zero = np.array(1, dtype=dtype), np.array(0, dtype=dtype)
    positions = rows.positions.astype(dtype) if dtype is object else rows.positions
    masks = np.bitwise_or.reduce(one << positions, axis=1)  # V's repeated cell sets its bit twice
    if grid is None:
        above = support = masks
        can_rest = np.ones(0, dtype=bool)
    else:
        above = np.bitwise_or.reduce(_column_above(figure, dtype)[rows.positions], axis=1) & ~masks
        under, under_inside = grid.below(rows.positions)
        under_obj = under.astype(dtype) if dtype is object else under
        own = (masks[:, None] >> under_obj) & 1 != 0
        # A lowest cell (nothing of the piece under it) above z = 0 must rest on a figure cell.
        lowest = (grid.cells[rows.positions, 2] > 0) & ~(own & under_inside)
        support = np.bitwise_or.reduce(np.where(lowest & under_inside, one << under_obj, zero), axis=1)
        can_rest = ~(lowest & ~under_inside).any(axis=1)
    counts = np.bincount(rows.piece, minlength=len(PIECES)).tolist()
    starts = np.cumsum([0] + counts).tolist()
    return Board(
        cells=tuple(map(tuple, figure)),
        piece_of=tuple(rows.piece.tolist()),
        masks=tuple(masks.tolist()),
        above=tuple(above.tolist()),
        support=tuple(support.tolist()),
        can_rest=tuple(can_rest.tolist()),
        ids_of_piece=tuple(tuple(range(starts[i], starts[i + 1])) for i in range(len(PIECES))),
        full=(1 << len(figure)) - 1,
        lowest=tuple(rows.positions.min(axis=1).tolist()),
        rows=rows,
        placements=PlacementList(rows),
    )


def board_of(cells: Iterable[Cell]) -> Board:
    """The (cached) board of a figure given as any iterable of integer cells."""
    return board_for(frozenset(tuple(int(v) for v in c) for c in cells))


PIECE_COUNT = len(PIECES)
ALL_PIECES = (1 << PIECE_COUNT) - 1
