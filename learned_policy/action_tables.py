"""Per-action bitsets derived once from the cube action space, so every mask and reward term is a
vectorised bit operation over all 2,484 actions (and over a batch of states) with no Python loop.

All masks are int64 with bit i = cell i = x + 3y + 9z (world_model.puzzle.action_space).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from world_model.puzzle.action_space import (
    ACTION_ANCHOR,
    ACTION_BITS,
    ACTION_INSIDE,
    ACTION_ORIENTATION,
    ACTION_PIECE,
    N_ACTIONS,
    ORIENTATION_OFFSETS,
)

N_PIECES = 7
N_CELLS = 27
FULL = (1 << N_CELLS) - 1


def _cell(i: int) -> tuple[int, int, int]:
    return (i % 3, (i // 3) % 3, i // 9)


def _bit(x: int, y: int, z: int) -> int:
    return 1 << (x + 3 * y + 9 * z)


@dataclass(frozen=True)
class ActionTables:
    """Bitsets per action: its cells, the column above it, the cells below it, its face neighbours, ..."""

    piece: np.ndarray          # piece index 0..6
    orientation: np.ndarray    # global orientation index 0..91
    anchor: np.ndarray         # anchor cell index 0..26
    inside: np.ndarray         # bool: wholly inside the cube
    bits: np.ndarray           # cells the action fills
    cells: np.ndarray          # (n, 4) cell indices, -1 padded (V has 3)
    above: np.ndarray          # cells above the piece in its columns, not the piece: must be empty to lower it
    support: np.ndarray        # cells under the bottom cell of each of the piece's columns: all must be filled
    on_ground: np.ndarray      # bool: some cell at z = 0
    neighbours: np.ndarray     # face-adjacent cells that are not the piece (the "adjacent blocks")
    min_z: np.ndarray
    max_z: np.ndarray
    mean_z: np.ndarray
    compact: np.ndarray        # (688,) the inside actions: the only ones that can ever be legal
    compact_of: np.ndarray     # (n,) position of an action in `compact`, -1 if it is outside the cube


@cache
def action_tables() -> ActionTables:
    """The tables for the cube action space (built once, ~30 ms)."""
    bits = ACTION_BITS.astype(np.int64)
    n = N_ACTIONS
    cells = -np.ones((n, 4), dtype=np.int64)
    above = np.zeros(n, dtype=np.int64)
    support = np.zeros(n, dtype=np.int64)
    neighbours = np.zeros(n, dtype=np.int64)
    on_ground = np.zeros(n, dtype=bool)
    min_z = np.zeros(n, dtype=np.int64)
    max_z = np.zeros(n, dtype=np.int64)
    mean_z = np.zeros(n, dtype=np.float64)
    for a in np.flatnonzero(ACTION_INSIDE):
        b = int(bits[a])
        own = [i for i in range(N_CELLS) if b >> i & 1]
        cells[a, : len(own)] = own
        up = down = near = 0
        zs = [_cell(i)[2] for i in own]
        for i in own:
            x, y, z = _cell(i)
            for zz in range(z + 1, 3):
                up |= _bit(x, y, zz)
            # The bottom cell of each of the piece's columns must rest on the floor or a filled cell.
            if z > 0 and (i - 9) not in own:
                down |= _bit(x, y, z - 1)
            for dx, dy, dz in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
                if 0 <= x + dx < 3 and 0 <= y + dy < 3 and 0 <= z + dz < 3:
                    near |= _bit(x + dx, y + dy, z + dz)
        above[a], support[a], neighbours[a] = up & ~b, down, near & ~b
        on_ground[a] = min(zs) == 0
        min_z[a], max_z[a], mean_z[a] = min(zs), max(zs), float(np.mean(zs))
    tables = ActionTables(
        piece=ACTION_PIECE.astype(np.int64), orientation=ACTION_ORIENTATION.astype(np.int64)
        + np.asarray(ORIENTATION_OFFSETS, dtype=np.int64)[ACTION_PIECE],
        anchor=ACTION_ANCHOR.astype(np.int64), inside=ACTION_INSIDE.copy(), bits=bits, cells=cells,
        above=above, support=support, on_ground=on_ground, neighbours=neighbours, min_z=min_z, max_z=max_z,
        mean_z=mean_z, compact=np.flatnonzero(ACTION_INSIDE),
        compact_of=np.where(ACTION_INSIDE, np.cumsum(ACTION_INSIDE) - 1, -1),
    )
    for value in vars(tables).values():
        value.setflags(write=False)
    return tables


def popcount(x: np.ndarray) -> np.ndarray:
    """Number of set bits of each int64."""
    return np.bitwise_count(x)
