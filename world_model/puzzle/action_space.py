"""The fixed action index space of the 3x3x3 cube that `learned_policy` uses.

Cells: cell (x, y, z), each coordinate in 0..2, has index x + 3*y + 9*z and is bit (1 << index) of an
occupancy mask (27 bits).
Actions: the 92 orientations are numbered in PIECES order (V 0-11, L 12-35, T 36-47, Z 48-59, A 60-71,
B 72-83, P 84-91), orientation k of a piece being `orientations(piece.cells)[k]`. Action
= (piece's orientation offset + orientation) * 27 + anchor cell index, so there are 92 * 27 = 2,484 actions.
The action puts the orientation's bounding-box origin (0, 0, 0) on the anchor cell; its cells are the
orientation's cells plus the anchor. 688 actions lie wholly inside the cube (the cube placements);
for the other 1,796, ACTION_INSIDE is False and ACTION_BITS is 0.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from world_model.puzzle.pieces import PIECE_LETTERS, PIECES, piece_by_name
from world_model.puzzle.placements import Cell, Placement, orientation_table, placements
from world_model.puzzle.rotations import orientation_array, orientations

CUBE_SIDE = 3
N_CELLS = 27
FULL_MASK = (1 << N_CELLS) - 1
ALL_PIECES_MASK = (1 << len(PIECES)) - 1

ORIENTATION_COUNTS: tuple[int, ...] = tuple(len(orientation_array(p.cells)) for p in PIECES)
ORIENTATION_OFFSETS: tuple[int, ...] = tuple(int(v) for v in np.cumsum((0,) + ORIENTATION_COUNTS[:-1]))
N_ORIENTATIONS = sum(ORIENTATION_COUNTS)
N_ACTIONS = N_ORIENTATIONS * N_CELLS


def cell_index(cell: Cell) -> int:
    """Index x + 3y + 9z of a cube cell; raises ValueError outside the cube."""
    x, y, z = cell
    if not all(0 <= v < CUBE_SIDE for v in (x, y, z)):
        raise ValueError(f"cell {cell} is outside the 3x3x3 cube (coordinates must be 0..2)")
    return x + CUBE_SIDE * y + CUBE_SIDE * CUBE_SIDE * z


def index_cell(index: int) -> Cell:
    """The cube cell (x, y, z) of a cell index 0..26."""
    if not 0 <= index < N_CELLS:
        raise ValueError(f"cell index {index} is outside 0..26")
    return (index % 3, (index // 3) % 3, index // 9)


def cells_mask(cells) -> int:
    """The 27-bit occupancy mask of some cube cells."""
    mask = 0
    for cell in cells:
        mask |= 1 << cell_index(tuple(cell))
    return mask


def mask_cells(mask: int) -> tuple[Cell, ...]:
    """The cube cells set in a 27-bit mask, in index order."""
    return tuple(index_cell(i) for i in range(N_CELLS) if mask >> i & 1)


def encode(letter: str, orientation: int, anchor: Cell | int) -> int:
    """The action index of (piece, orientation, anchor cell or anchor cell index)."""
    piece_index = PIECE_LETTERS.index(piece_by_name(letter).letter)
    if not 0 <= orientation < ORIENTATION_COUNTS[piece_index]:
        raise ValueError(
            f"orientation {orientation} out of range for piece {PIECE_LETTERS[piece_index]} "
            f"(0..{ORIENTATION_COUNTS[piece_index] - 1})"
        )
    anchor_index = anchor if isinstance(anchor, int) else cell_index(anchor)
    if not 0 <= anchor_index < N_CELLS:
        raise ValueError(f"anchor cell index {anchor_index} is outside 0..26")
    return (ORIENTATION_OFFSETS[piece_index] + orientation) * N_CELLS + anchor_index


def decode(index: int) -> tuple[str, int, Cell]:
    """The (piece letter, orientation, anchor cell) of an action index."""
    if not 0 <= index < N_ACTIONS:
        raise ValueError(f"action index {index} is outside 0..{N_ACTIONS - 1}")
    return (
        PIECE_LETTERS[int(ACTION_PIECE[index])],
        int(ACTION_ORIENTATION[index]),
        index_cell(int(ACTION_ANCHOR[index])),
    )


def action_cells(index: int) -> tuple[Cell, ...]:
    """The cells an action fills (sorted); some may lie outside the cube."""
    letter, orientation, (ax, ay, az) = decode(index)
    shape = orientations(piece_by_name(letter).cells)[orientation]
    return tuple(sorted((x + ax, y + ay, z + az) for x, y, z in shape))


def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    # All 92 orientations x 27 anchors at once; action = orientation row * 27 + anchor index.
    table = orientation_table()
    anchors = np.array(CUBE_CELLS, dtype=np.int64)  # row a is cell index a
    cells = anchors[None, :, None, :] + table.shapes[:, None, :, :]  # (92, 27, 4, 3); V padded by a repeat
    inside = ((cells >= 0) & (cells < CUBE_SIDE)).all(axis=(2, 3)).reshape(-1)
    index = cells @ np.array((1, CUBE_SIDE, CUBE_SIDE * CUBE_SIDE), dtype=np.int64)
    bits = np.bitwise_or.reduce(np.int64(1) << np.where(inside.reshape(-1, N_CELLS, 1), index, 0), axis=2)
    bits = np.where(inside, bits.reshape(-1), 0).astype(np.uint32)
    piece = np.repeat(table.piece, N_CELLS)
    orientation = np.repeat(table.orientation, N_CELLS)
    anchor = np.tile(np.arange(N_CELLS, dtype=np.int64), N_ORIENTATIONS)
    for array in (piece, orientation, anchor, inside, bits):
        array.setflags(write=False)
    return piece, orientation, anchor, inside, bits


CUBE_CELLS: tuple[Cell, ...] = tuple(index_cell(i) for i in range(N_CELLS))
ACTION_PIECE, ACTION_ORIENTATION, ACTION_ANCHOR, ACTION_INSIDE, ACTION_BITS = _tables()
INSIDE_ACTIONS: np.ndarray = np.flatnonzero(ACTION_INSIDE)
INSIDE_ACTIONS.setflags(write=False)


def placement_action(placement: Placement) -> int:
    """The action index of a placement in the cube."""
    return encode(placement.piece, placement.orientation, placement.anchor)


def action_placement(index: int) -> Placement:
    """The cube Placement of an inside action (its `index` is its position in `placements(letter, cube)`)."""
    if not ACTION_INSIDE[index]:
        raise ValueError(f"action {index} {decode(index)} does not lie inside the cube")
    return _cube_placements_by_action()[index]


@cache
def _cube_placements_by_action() -> dict[int, Placement]:
    return {placement_action(p): p for letter in PIECE_LETTERS for p in placements(letter, CUBE_CELLS)}
