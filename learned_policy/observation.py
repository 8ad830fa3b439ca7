"""The observation vector (float32, 42 values), batched: a pure function of the compact state.

| slice  | meaning                                                             |
|--------|---------------------------------------------------------------------|
| 0:27   | occupancy of cube cell i = x + 3y + 9z (1 = filled)                 |
| 27:34  | remaining pieces, PIECES order V L T Z A B P (1 = still to place)   |
| 34:41  | current piece one-hot (random mode); all zero in agent mode         |
| 41     | progress: filled cells / 27                                         |
The paper's state (occupancy + current piece) omits the remaining pieces and is not Markov; ours has them.
"""

from __future__ import annotations

import numpy as np

OBS_DIM = 42
_CELL_SHIFTS = np.arange(27, dtype=np.int64)
_PIECE_SHIFTS = np.arange(7, dtype=np.int64)


def encode_observations(occupancy: np.ndarray, remaining: np.ndarray, current: np.ndarray) -> np.ndarray:
    """(B,) compact states -> (B, 42) float32 observations."""
    occ = np.asarray(occupancy, dtype=np.int64).reshape(-1, 1)
    rem = np.asarray(remaining, dtype=np.int64).reshape(-1, 1)
    cur = np.asarray(current, dtype=np.int64).reshape(-1, 1)
    out = np.zeros((occ.shape[0], OBS_DIM), dtype=np.float32)
    cells = (occ >> _CELL_SHIFTS) & 1
    out[:, 0:27] = cells
    out[:, 27:34] = (rem >> _PIECE_SHIFTS) & 1
    out[:, 34:41] = cur == _PIECE_SHIFTS
    out[:, 41] = cells.sum(axis=1) / 27.0
    return out


# Bits of every 9-bit value (one cube layer) and every 7-bit piece set, for the batch-1 fast path.
_LAYER_BITS = ((np.arange(512)[:, None] >> np.arange(9)) & 1).astype(np.float32)
_PIECE_BITS = ((np.arange(128)[:, None] >> np.arange(7)) & 1).astype(np.float32)


def encode_observation(occupancy: int, remaining: int, current: int) -> np.ndarray:
    """One compact state -> (42,) float32 observation (table look-ups; same values as the batch version)."""
    out = np.zeros(OBS_DIM, dtype=np.float32)
    out[0:9] = _LAYER_BITS[occupancy & 511]
    out[9:18] = _LAYER_BITS[(occupancy >> 9) & 511]
    out[18:27] = _LAYER_BITS[(occupancy >> 18) & 511]
    out[27:34] = _PIECE_BITS[remaining & 127]
    if current >= 0:
        out[34 + current] = 1.0
    out[41] = int(occupancy & 0x7FFFFFF).bit_count() / 27.0
    return out
