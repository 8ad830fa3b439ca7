"""The cube's 8 gravity-preserving symmetries as look-up tables, to augment replay batches.

The mask (vertical access, support) and every reward term depend only on cell heights and face
adjacency, so the 4 quarter turns about the vertical axis and their 4 mirror images (which turn the
screw piece A into B and back) map a transition onto an equally valid one with the same reward.
Sampling each replayed transition under a random one of them shows the network 8 times the states
for the same environment steps; it changes what is learned from, not the MDP.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from learned_policy.action_tables import N_CELLS, N_PIECES, action_tables


@dataclass(frozen=True)
class GravitySymmetries:
    """Per symmetry k: the image of each cell, piece and action, and 9-bit layer look-ups for occupancies."""

    cell_image: np.ndarray     # (8, 27)
    piece_image: np.ndarray    # (8, 7)
    action_image: np.ndarray   # (8, n_actions); actions outside the cube map to themselves
    layer_lut: np.ndarray      # (8, 3, 512) int64: bits of a 9-bit chunk of cells after the symmetry
    pieces_lut: np.ndarray     # (8, 128) int64: image of a 7-bit piece set

    @property
    def count(self) -> int:
        """Number of symmetries (8; index 0 is the identity)."""
        return len(self.cell_image)

    def occupancy(self, k: np.ndarray, occ: np.ndarray) -> np.ndarray:
        """Images of cell bitmasks `occ` under symmetries `k` (arrays of equal length)."""
        occ = np.asarray(occ, dtype=np.int64)
        lut = self.layer_lut
        return lut[k, 0, occ & 511] | lut[k, 1, (occ >> 9) & 511] | lut[k, 2, (occ >> 18) & 511]

    def pieces(self, k: np.ndarray, rem: np.ndarray) -> np.ndarray:
        """Images of 7-bit piece sets."""
        return self.pieces_lut[k, np.asarray(rem, dtype=np.int64) & 127]

    def piece(self, k: np.ndarray, cur: np.ndarray) -> np.ndarray:
        """Images of piece indices (-1, no current piece, stays -1)."""
        cur = np.asarray(cur, dtype=np.int64)
        return np.where(cur < 0, cur, self.piece_image[k, np.maximum(cur, 0)])

    def action(self, k: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Images of action indices."""
        return self.action_image[k, np.asarray(action, dtype=np.int64)]


@cache
def gravity_symmetries() -> GravitySymmetries:
    """The 8 symmetries of the cube that keep z pointing up (identity first)."""
    from world_model.puzzle.action_space import CUBE_CELLS
    from world_model.puzzle.pieces import PIECE_LETTERS
    from world_model.puzzle.symmetry import figure_symmetries

    syms = [s for s in figure_symmetries(CUBE_CELLS, reflections=True)
            if s.matrix[2] == (0, 0, 1) and s.offset[2] == 0]
    t = action_tables()
    by_cells = {(int(t.piece[a]), int(t.bits[a])): int(a) for a in t.compact}
    cell_image = np.zeros((len(syms), N_CELLS), dtype=np.int64)
    piece_image = np.zeros((len(syms), N_PIECES), dtype=np.int64)
    action_image = np.tile(np.arange(len(t.bits), dtype=np.int64), (len(syms), 1))
    for k, s in enumerate(syms):
        for i in range(N_CELLS):
            x, y, z = s.apply((i % 3, (i // 3) % 3, i // 9))
            cell_image[k, i] = x + 3 * y + 9 * z
        piece_image[k] = [PIECE_LETTERS.index(s.letter(letter)) for letter in PIECE_LETTERS]
        for a in t.compact:
            moved = sum(1 << int(cell_image[k, c]) for c in t.cells[a] if c >= 0)
            action_image[k, a] = by_cells[(int(piece_image[k, t.piece[a]]), moved)]
    values = np.arange(512, dtype=np.int64)
    layer_lut = np.zeros((len(syms), 3, 512), dtype=np.int64)
    for k in range(len(syms)):
        for chunk in range(3):
            for bit in range(9):
                layer_lut[k, chunk] |= ((values >> bit) & 1) << cell_image[k, 9 * chunk + bit]
    sets = np.arange(128, dtype=np.int64)
    pieces_lut = np.zeros((len(syms), 128), dtype=np.int64)
    for k in range(len(syms)):
        for p in range(N_PIECES):
            pieces_lut[k] |= ((sets >> p) & 1) << piece_image[k, p]
    return GravitySymmetries(cell_image, piece_image, action_image, layer_lut, pieces_lut)


def augment_batch(batch: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """The batch with every transition moved by a random gravity symmetry (rewards and flags unchanged)."""
    g = gravity_symmetries()
    k = rng.integers(g.count, size=len(batch["occ"]))
    out = dict(batch)
    for name in ("occ", "next_occ"):
        out[name] = g.occupancy(k, batch[name])
    for name in ("rem", "next_rem"):
        out[name] = g.pieces(k, batch[name])
    for name in ("cur", "next_cur"):
        out[name] = g.piece(k, batch[name])
    out["action"] = g.action(k, batch["action"])
    return out
