"""Placements of a piece in a target figure: an orientation translated so that all its cells lie in the figure.

A placement is named by (piece letter, orientation index into `orientations(piece.cells)`, anchor), where the
anchor is the figure cell coordinate that the orientation's bounding-box origin (0, 0, 0) is moved to; the
anchor itself need not be a cell of the piece. Placements are listed orientation-major, then by anchor in
(z, y, x) order, and `index` is the position in that list, so it is stable for a given figure.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.rotations import orientations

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


def placements(letter: str, figure_cells: Iterable[Cell]) -> tuple[Placement, ...]:
    """Every placement of one piece inside the figure, orientation-major then anchor in (z, y, x) order."""
    piece = piece_by_name(letter)
    figure = frozenset(tuple(int(v) for v in c) for c in figure_cells)
    found: list[Placement] = []
    for orientation_index, shape in enumerate(orientations(piece.cells)):
        # Anchors that put some cell of the shape on some figure cell; the rest must then fit too.
        anchors = {(fx - sx, fy - sy, fz - sz) for fx, fy, fz in figure for sx, sy, sz in shape[:1]}
        for anchor in sorted(anchors, key=zyx_key):
            ax, ay, az = anchor
            # A translation keeps the (sorted) shape sorted.
            cells = tuple((x + ax, y + ay, z + az) for x, y, z in shape)
            if all(c in figure for c in cells):
                found.append(Placement(piece.letter, orientation_index, anchor, cells, len(found)))
    return tuple(found)


def all_placements(figure_cells: Iterable[Cell]) -> dict[str, tuple[Placement, ...]]:
    """The placements of every piece in the figure, keyed by letter in PIECES order."""
    figure = tuple(figure_cells)
    return {letter: placements(letter, figure) for letter in PIECE_LETTERS}
