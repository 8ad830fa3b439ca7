"""Placements of a piece in a target figure: an orientation translated so that all its cells lie in the figure.

A placement is named by (piece letter, orientation index into `orientations(piece.cells)`, anchor), where the
anchor is the figure cell coordinate that the orientation's bounding-box origin (0, 0, 0) is moved to; the
anchor itself need not be a cell of the piece. Placements are listed orientation-major, then by anchor in
(z, y, x) order, and `index` is the position in that list, so it is stable for a given figure.

The tables are computed with numpy over every orientation and anchor at once (`placement_arrays`), and
`Placement` objects are only made where a caller asks for them, since making them dominates a cold start.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache

import numpy as np

from world_model.puzzle.pieces import PIECE_LETTERS, PIECES, piece_by_name
from world_model.puzzle.rotations import orientation_arrays

Cell = tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class Placement:
    """One piece in one orientation at one anchor: the cells it fills (sorted) and its index for its figure."""

    piece: str
    orientation: int
    anchor: Cell
    cells: tuple[Cell, ...]
    index: int


def zyx_key(cell: Cell) -> tuple[int, int, int]:
    """Sort key that orders cells layer by layer, then by row, then by column (matches x + 3y + 9z)."""
    return (cell[2], cell[1], cell[0])


def translate(cells: Iterable[Cell], offset: Cell) -> tuple[Cell, ...]:
    """The cells moved by an integer offset, sorted."""
    ox, oy, oz = offset
    return tuple(sorted((x + ox, y + oy, z + oz) for x, y, z in cells))


PIECE_SIZE = 4  # cells of every piece but V; V's rows in the tables repeat its first cell to this width


@dataclass(frozen=True, slots=True, eq=False)
class OrientationTable:
    """The orientations of all seven pieces in one padded array, in PIECES order then orientation order."""

    shapes: np.ndarray  # (92, 4, 3), each orientation's cells sorted, V's padded by repeating its first cell
    piece: np.ndarray  # (92,) index into PIECES
    orientation: np.ndarray  # (92,) index into orientations(piece.cells)


@cache
def orientation_table() -> OrientationTable:
    """The (cached) orientation table of the seven pieces."""
    sizes = sorted({p.size for p in PIECES})
    by_size = {n: iter(orientation_arrays(tuple(p.cells for p in PIECES if p.size == n))) for n in sizes}
    shapes, piece, orientation = [], [], []
    for piece_index, p in enumerate(PIECES):
        arr = next(by_size[p.size])
        pad = np.repeat(arr[:, :1], PIECE_SIZE - p.size, axis=1)
        shapes.append(np.concatenate((arr, pad), axis=1))
        piece.append(np.full(len(arr), piece_index))
        orientation.append(np.arange(len(arr)))
    table = OrientationTable(np.concatenate(shapes), np.concatenate(piece), np.concatenate(orientation))
    for array in (table.shapes, table.piece, table.orientation):
        array.setflags(write=False)
    return table


# Every cell a lookup is asked about (a placement's cells, the cell under one) lies within 2 of a figure
# cell along each axis, so a box grown by 2 holds them all.
_MARGIN = 2
# Figures whose grown box has more cells than this are looked up by coordinate ranks instead.
_DENSE_LIMIT = 1 << 16


@dataclass(frozen=True, slots=True, eq=False)
class FigureGrid:
    """A figure's cells in (z, y, x) order and a fast map from a cell to its position in that order.

    Normally a dense array over the figure's box grown by 2 cells, indexed by a cell's linear index in that
    box (z fastest), so a piece's cells are a fixed linear offset from its anchor. A very spread-out figure
    instead numbers its cells by their coordinates' ranks among the figure's own values, which sort the
    same way, and finds them with `searchsorted`.
    """

    cells: np.ndarray  # (m, 3) int64, (z, y, x) order
    origin: np.ndarray  # (3,) the grown box's lowest corner
    strides: np.ndarray  # (3,) linear-index step along x, y, z (z is 1)
    dense: np.ndarray | None  # flat: position of each cell of the grown box, -1 off the figure
    linear: np.ndarray | None  # (m,) linear index of each figure cell
    axis_values: tuple[np.ndarray, ...]  # sparse case: the distinct x, y and z values, ascending
    keys: np.ndarray  # sparse case: (m,) the key of cells[i], ascending

    def lookup(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For cells (any leading shape, last axis x, y, z, each within 2 of a figure cell along each axis):
        their positions in the figure's cell order, and whether they are figure cells at all (where one is
        not, its position is some valid index, to be masked out)."""
        if self.dense is not None:
            pos = self.dense[(cells - self.origin) @ self.strides]
            return np.maximum(pos, 0), pos >= 0
        key = np.zeros(cells.shape[:-1], dtype=np.int64)
        inside = np.ones(cells.shape[:-1], dtype=bool)
        for axis in (2, 1, 0):
            values = self.axis_values[axis]
            rank = np.searchsorted(values, cells[..., axis])
            np.minimum(rank, len(values) - 1, out=rank)
            inside &= values[rank] == cells[..., axis]
            key = key * len(values) + rank
        pos = np.searchsorted(self.keys, key)
        np.minimum(pos, len(self.keys) - 1, out=pos)
        inside &= self.keys[pos] == key
        return pos, inside

    def fits(self, shapes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every placement of some shapes (o, n, 3) in the figure: (shape row, positions (k, n) of its cells),
        shape-major, then by anchor in (z, y, x) order."""
        if self.dense is not None:
            offsets = shapes @ self.strides  # (o, n) linear offsets from the anchor
            # Anchors that put a shape's first (smallest) cell on a figure cell; a translation keeps the
            # figure's (z, y, x) order, so the anchors come out in that order too.
            cells = self.linear[None, :, None] + (offsets - offsets[:, :1])[:, None, :]  # (o, m, n)
            pos = self.dense[cells]
            rows, anchors = np.nonzero((pos >= 0).all(axis=2))
            return rows, pos[rows, anchors]
        cells = self.cells[None, :, None, :] + (shapes - shapes[:, :1])[:, None, :, :]  # (o, m, n, 3)
        pos, inside = self.lookup(cells)
        rows, anchors = np.nonzero(inside.all(axis=2))
        return rows, pos[rows, anchors]

    def below(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For figure cells given by position: the position of the cell right under each, and whether that
        cell is in the figure."""
        if self.dense is not None:
            pos = self.dense[self.linear[positions] - 1]
            return np.maximum(pos, 0), pos >= 0
        return self.lookup(self.cells[positions] - np.array((0, 0, 1)))


def figure_grid(figure_cells: Iterable[Cell]) -> FigureGrid | None:
    """The grid of a figure, or None when it has no cells."""
    cells = {tuple(int(v) for v in c) for c in figure_cells}
    if not cells:
        return None
    arr = np.array(sorted(cells, key=zyx_key), dtype=np.int64)
    origin = arr.min(axis=0) - _MARGIN
    size = arr.max(axis=0) - origin + 1 + _MARGIN
    strides = np.array((size[1] * size[2], size[2], 1), dtype=np.int64)
    if float(size[0]) * float(size[1]) * float(size[2]) <= _DENSE_LIMIT:
        linear = (arr - origin) @ strides
        dense = np.full(int(size[0] * strides[0]), -1, dtype=np.int64)
        dense[linear] = np.arange(len(arr))
        return FigureGrid(arr, origin, strides, dense, linear, (), np.empty(0, dtype=np.int64))
    axis_values = tuple(np.unique(arr[:, axis]) for axis in range(3))
    key = np.zeros(len(arr), dtype=np.int64)
    for axis in (2, 1, 0):
        key = key * len(axis_values[axis]) + np.searchsorted(axis_values[axis], arr[:, axis])
    return FigureGrid(arr, origin, strides, None, None, axis_values, key)


@dataclass(frozen=True, slots=True, eq=False)
class PlacementArrays:
    """Placements in one figure as arrays, one row each, ordered by piece (PIECES order), orientation, then
    anchor in (z, y, x) order: the order of `placements` per piece and of board ids."""

    figure_cells: np.ndarray  # (m, 3) the figure's cells in (z, y, x) order
    shape: np.ndarray  # (k,) row of the placement's orientation in `orientation_table()`
    piece: np.ndarray  # (k,) index into PIECES
    orientation: np.ndarray  # (k,) index into orientations(piece.cells)
    positions: np.ndarray  # (k, 4) its cells' positions in figure_cells, in Placement.cells order (V padded)
    index: np.ndarray  # (k,) position among the same piece's placements (Placement.index)

    def __len__(self) -> int:
        return len(self.piece)

    @property
    def cells(self) -> np.ndarray:
        """(k, 4, 3) the cells of every row, sorted like Placement.cells; V's rows end in a repeated cell."""
        return self.figure_cells[self.positions]

    @property
    def anchor(self) -> np.ndarray:
        """(k, 3) the anchor of every row: where the orientation's box corner goes."""
        return self.figure_cells[self.positions[:, 0]] - orientation_table().shapes[self.shape, 0]

    def placement(self, row: int) -> Placement:
        """The Placement object of one row."""
        piece = PIECES[self.piece[row]]
        cells = self.figure_cells[self.positions[row, : piece.size]]
        anchor = cells[0] - orientation_table().shapes[self.shape[row], 0]
        return Placement(
            piece.letter,
            int(self.orientation[row]),
            tuple(anchor.tolist()),
            tuple(map(tuple, cells.tolist())),
            int(self.index[row]),
        )


def placement_arrays(grid: FigureGrid | None, letter: str | None = None) -> PlacementArrays:
    """The placements of one piece (or of all seven, for None) in a figure grid (None = no cells), for every
    orientation and anchor at once."""
    table = orientation_table()
    chosen = np.arange(len(table.piece))
    if letter is not None:
        chosen = np.flatnonzero(table.piece == PIECE_LETTERS.index(piece_by_name(letter).letter))
    if grid is None:
        empty = np.empty(0, dtype=np.int64)
        return PlacementArrays(
            np.empty((0, 3), np.int64), empty, empty, empty, np.empty((0, PIECE_SIZE), np.int64), empty
        )
    rows, positions = grid.fits(table.shapes[chosen])
    shape = chosen[rows]
    piece = table.piece[shape]
    # Rows are grouped by piece, so a row's index within its piece is its distance from the group's start.
    index = np.arange(len(piece)) - np.searchsorted(piece, piece)
    return PlacementArrays(grid.cells, shape, piece, table.orientation[shape], positions, index)


def placements(letter: str, figure_cells: Iterable[Cell]) -> tuple[Placement, ...]:
    """Every placement of one piece inside the figure, orientation-major then anchor in (z, y, x) order."""
    table = placement_arrays(figure_grid(figure_cells), letter)
    return tuple(table.placement(i) for i in range(len(table)))


def all_placements(figure_cells: Iterable[Cell]) -> dict[str, tuple[Placement, ...]]:
    """The placements of every piece in the figure, keyed by letter in PIECES order."""
    figure = tuple(figure_cells)
    return {letter: placements(letter, figure) for letter in PIECE_LETTERS}
