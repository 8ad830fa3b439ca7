"""A figure as bitsets: every placement of every piece as an integer cell mask, plus the masks that say
whether it can be lowered straight down and rests on something.

Bit i of a mask is `cells[i]`, the figure's cells in (z, y, x) order, so for the 3x3x3 cube bit i is cell
x + 3y + 9z, as in `action_space`. Placement ids are positions in `placements`, which lists the pieces in
PIECES order (each piece's placements in `placements(letter, cells)` order).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import cache

from world_model.puzzle.pieces import PIECE_LETTERS, PIECES
from world_model.puzzle.placements import Cell, Placement, placements, zyx_key


# eq=False: boards are cached per figure, so identity is equality and hashing is cheap.
@dataclass(frozen=True, slots=True, eq=False)
class Board:
    """Bitset tables of one figure: cell bits, placement masks, and the masks the build rules use."""

    cells: tuple[Cell, ...]
    placements: tuple[Placement, ...]
    piece_of: tuple[int, ...]  # piece index (into PIECES) of each placement id
    masks: tuple[int, ...]
    above: tuple[int, ...]  # figure cells above the placement's cells: must be empty to lower it
    support: tuple[int, ...]  # cells directly under its lowest cells (not on the floor): must be filled
    can_rest: tuple[bool, ...]  # False when a lowest cell hangs over a cell outside the figure
    ids_of_piece: tuple[tuple[int, ...], ...]
    full: int
    id_by_cells: dict[tuple[str, tuple[Cell, ...]], int] = field(compare=False, hash=False, repr=False)

    @property
    def n_cells(self) -> int:
        """Number of cells in the figure."""
        return len(self.cells)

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
        return self.id_by_cells[(placement.piece, placement.cells)]

    def id_of_cells(self, letter: str, cells: Iterable[Cell]) -> int | None:
        """The id of the placement of `letter` filling exactly `cells`, or None if there is none."""
        return self.id_by_cells.get((letter, tuple(sorted(tuple(c) for c in cells))))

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


@cache
def board_for(cells: frozenset[Cell]) -> Board:
    """The (cached) board of a figure given as a frozenset of cells."""
    ordered = tuple(sorted(cells, key=zyx_key))
    positions = {c: i for i, c in enumerate(ordered)}
    columns: dict[tuple[int, int], list[Cell]] = {}
    for x, y, z in ordered:
        columns.setdefault((x, y), []).append((x, y, z))
    found: list[Placement] = []
    piece_of: list[int] = []
    masks: list[int] = []
    above: list[int] = []
    support: list[int] = []
    can_rest: list[bool] = []
    ids_of_piece: list[tuple[int, ...]] = []
    for piece_index, letter in enumerate(PIECE_LETTERS):
        start = len(found)
        for p in placements(letter, ordered):
            own = set(p.cells)
            mask = up = under = 0
            rests = True
            for x, y, z in p.cells:
                mask |= 1 << positions[(x, y, z)]
                for cx, cy, cz in columns[(x, y)]:
                    if cz > z and (cx, cy, cz) not in own:
                        up |= 1 << positions[(cx, cy, cz)]
                below = (x, y, z - 1)
                if z > 0 and below not in own:
                    if below in positions:
                        under |= 1 << positions[below]
                    else:
                        rests = False
            found.append(p)
            piece_of.append(piece_index)
            masks.append(mask)
            above.append(up)
            support.append(under)
            can_rest.append(rests)
        ids_of_piece.append(tuple(range(start, len(found))))
    return Board(
        cells=ordered,
        placements=tuple(found),
        piece_of=tuple(piece_of),
        masks=tuple(masks),
        above=tuple(above),
        support=tuple(support),
        can_rest=tuple(can_rest),
        ids_of_piece=tuple(ids_of_piece),
        full=(1 << len(ordered)) - 1,
        id_by_cells={(p.piece, p.cells): i for i, p in enumerate(found)},
    )


def board_of(cells: Iterable[Cell]) -> Board:
    """The (cached) board of a figure given as any iterable of integer cells."""
    return board_for(frozenset(tuple(int(v) for v in c) for c in cells))


PIECE_COUNT = len(PIECES)
ALL_PIECES = (1 << PIECE_COUNT) - 1
