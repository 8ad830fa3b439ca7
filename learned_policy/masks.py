"""Legal-action masks from switchable predicates, batched over states: (B,) states -> (B, 2484) bool.

Predicates (each a vectorised bit test over all actions):
- inside + no overlap (always on): the action lies in the cube and covers no occupied cell;
- piece available: agent mode, any remaining piece; random mode, only the current piece;
- vertical access: every cell above the piece in its columns is empty, so it can be lowered straight down;
- supported: in every column the piece occupies, its bottom cell is on the floor or on a filled cell
  (no overhang; the same build rule as world_model.puzzle's oracle and solver, so the policy and its
  exact fallback agree);
- graspable: a callable (occupancy (B,) int64 -> (B, n_actions) bool) supplied by the caller; the default
  is `GridFingerClearance`, the documented grid rule below;
- completable (oracle, off by default): after the action the remaining pieces can still fill the cube.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from learned_policy.action_tables import action_tables

GraspPredicate = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class MaskConfig:
    """Which predicates make an action legal. The default is the paper's mask (no oracle)."""

    vertical_access: bool = True
    supported: bool = True
    graspable: bool = False
    completable: bool = False
    # Replaces the grid rule when `graspable` is on (e.g. the robot model's own check).
    grasp_predicate: GraspPredicate | None = None


PAPER_MASK = MaskConfig()  # the default: inside + no overlap, vertical access, supported


class GridFingerClearance:
    """Default grasp rule for a parallel gripper grasping a piece from above, fingers closing along x or y.

    A placement is graspable if, on the piece's top layer, some straight run of piece cells along x
    (or y) has, just beyond both ends of the run, cells that are outside the cube or empty in that
    layer and every layer above it (the fingers come down from above beside the piece).
    """

    def __init__(self) -> None:
        t = action_tables()
        candidates: list[list[int]] = [[] for _ in range(len(t.bits))]
        for a in np.flatnonzero(t.inside):
            own = {int(i) for i in t.cells[a] if i >= 0}
            top = int(t.max_z[a])
            for axis in (0, 1):
                for i in own:
                    x, y, z = i % 3, (i // 3) % 3, i // 9
                    if z != top:
                        continue
                    pos = [x, y]
                    lo = hi = pos[axis]
                    while _cell_of(pos, axis, lo - 1, z) in own:
                        lo -= 1
                    while _cell_of(pos, axis, hi + 1, z) in own:
                        hi += 1
                    clearance = _finger_column(pos, axis, lo - 1, z) | _finger_column(pos, axis, hi + 1, z)
                    if clearance not in candidates[a]:
                        candidates[a].append(clearance)
        width = max(len(c) for c in candidates)
        self.clearance = np.zeros((len(t.bits), width), dtype=np.int64)
        self.valid = np.zeros((len(t.bits), width), dtype=bool)
        for a, cands in enumerate(candidates):
            self.clearance[a, : len(cands)] = cands
            self.valid[a, : len(cands)] = True

    def __call__(self, occupancy: np.ndarray) -> np.ndarray:
        """(B,) occupancy -> (B, n_actions): some finger pair has clear space."""
        occ = np.asarray(occupancy, dtype=np.int64).reshape(-1, 1, 1)
        return (self.valid & ((occ & self.clearance) == 0)).any(axis=2)


def _cell_of(pos: list[int], axis: int, value: int, z: int) -> int:
    p = list(pos)
    p[axis] = value
    if not all(0 <= v < 3 for v in p):
        return -1
    return p[0] + 3 * p[1] + 9 * z


def _finger_column(pos: list[int], axis: int, value: int, z: int) -> int:
    """Bits of the finger's cell beside the run and the cells above it (0 when outside the cube)."""
    p = list(pos)
    p[axis] = value
    if not all(0 <= v < 3 for v in p):
        return 0
    return sum(1 << (p[0] + 3 * p[1] + 9 * zz) for zz in range(z, 3))


@cache
def default_grasp_rule() -> GridFingerClearance:
    """The shared instance of the grid finger-clearance rule."""
    return GridFingerClearance()


@cache
def _inside_tables() -> tuple[np.ndarray, ...]:
    t = action_tables()
    c = t.compact
    return (t.bits[c].astype(np.int32), t.above[c].astype(np.int32), t.support[c].astype(np.int32),
            t.piece[c].astype(np.int32))


def legal_masks_compact(occupancy: np.ndarray, remaining: np.ndarray, current: np.ndarray,
                        config: MaskConfig = PAPER_MASK) -> np.ndarray:
    """Like `legal_masks` but over the 688 inside actions only (`action_tables().compact` order)."""
    bits, above, support, piece = _inside_tables()
    occ = np.asarray(occupancy, dtype=np.int32).reshape(-1, 1)
    rem = np.asarray(remaining, dtype=np.int32).reshape(-1, 1)
    cur = np.asarray(current, dtype=np.int32).reshape(-1, 1)
    piece_ok = np.where(cur < 0, ((rem >> piece) & 1).astype(bool), piece == cur)
    legal = piece_ok & ((occ & bits) == 0)
    if config.vertical_access:
        legal &= (occ & above) == 0
    if config.supported:
        legal &= (occ & support) == support
    if config.graspable:
        rule = config.grasp_predicate or default_grasp_rule()
        legal &= rule(occ.ravel())[:, action_tables().compact]
    if config.completable:
        legal &= _completable_after(occ.ravel(), rem.ravel(), legal)
    return legal


def legal_masks(occupancy: np.ndarray, remaining: np.ndarray, current: np.ndarray,
                config: MaskConfig = PAPER_MASK) -> np.ndarray:
    """Legal actions for a batch of states, (B, 2484) bool.

    occupancy: (B,) int cell bits; remaining: (B,) 7-bit piece sets; current: (B,) the piece that must
    be placed (random mode) or -1 (agent mode: any remaining piece).
    """
    compact = legal_masks_compact(occupancy, remaining, current, config)
    out = np.zeros((compact.shape[0], len(action_tables().bits)), dtype=bool)
    out[:, action_tables().compact] = compact
    return out


def legal_mask(occupancy: int, remaining: int, current: int, config: MaskConfig = PAPER_MASK) -> np.ndarray:
    """Legal actions of one state as a (2484,) bool array."""
    return legal_masks(np.array([occupancy]), np.array([remaining]), np.array([current]), config)[0]


def _completable_after(occ: np.ndarray, rem: np.ndarray, legal: np.ndarray) -> np.ndarray:
    from world_model.puzzle.solver import completable

    t = action_tables()
    keep = np.zeros_like(legal)
    for row, k in zip(*np.nonzero(legal), strict=True):
        action = t.compact[k]
        after_occ = int(occ[row]) | int(t.bits[action])
        after_rem = int(rem[row]) & ~(1 << int(t.piece[action]))
        keep[row, k] = completable(after_occ, after_rem)
    return keep
