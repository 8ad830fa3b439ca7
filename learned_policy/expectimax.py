"""Exact optimum of the random-order mode by expectimax over (occupancy, remaining pieces), cached.

W(occ, rem) = mean over the next piece p in rem of max over legal placements a of p of W(occ | a, rem - p),
with W(full cube) = 1. A state can only be completed if its placed pieces are part of some solution, so
only the states "a subset of a solution's placements" (at most 11,520 * 128) can have W > 0; every other
child counts 0. The recursion is evaluated bottom-up over those states with vectorised edge lists
(solution, placed subset, next piece), about 5 M edges, in seconds. The value of the empty cube is the
best achievable success rate; the table also gives the optimal random-mode policy (for demonstrations).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.curriculum import ALL_PIECES, cube_solutions
from learned_policy.masks import PAPER_MASK, MaskConfig, legal_masks_compact

CACHE_VERSION = 2


@dataclass(frozen=True)
class ExpectimaxTable:
    """Sorted state keys (occ | rem << 27) and their optimal success probabilities."""

    keys: np.ndarray
    values: np.ndarray

    def value(self, occupancy: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """W for a batch of states (0 for states that are not part of any solution)."""
        key = np.asarray(occupancy, dtype=np.int64) | (np.asarray(remaining, dtype=np.int64) << 27)
        pos = np.clip(np.searchsorted(self.keys, key), 0, len(self.keys) - 1)
        return np.where(self.keys[pos] == key, self.values[pos], 0.0)

    def best_action(self, occupancy: int, remaining: int, current: int, mask: MaskConfig = PAPER_MASK) -> int | None:
        """An optimal legal action for the current piece (None when it has no legal placement)."""
        t = action_tables()
        legal = legal_masks_compact(np.array([occupancy]), np.array([remaining]), np.array([current]), mask)[0]
        actions = t.compact[legal]
        if len(actions) == 0:
            return None
        after = self.value(occupancy | t.bits[actions], np.full(len(actions), remaining & ~(1 << current)))
        return int(actions[int(np.argmax(after))])


def _cache_path(cache: Path | None, mask: MaskConfig, kind: str = "expectimax") -> Path:
    tag = hashlib.sha1(f"{CACHE_VERSION}-{mask.vertical_access}-{mask.supported}".encode()).hexdigest()[:10]
    if cache is not None:
        return Path(cache)
    root = Path(os.environ.get("SOMA_CACHE", Path.home() / ".cache" / "soma-bt"))
    return root / f"{kind}_{tag}.npz"


def solve_expectimax(mask: MaskConfig = PAPER_MASK, chooser: bool = False) -> ExpectimaxTable:
    """Compute the table from scratch (about 5 M vectorised edges).

    chooser=False: the next piece is uniformly random (the random-order optimum W); chooser=True: the
    agent also picks the piece, so the value is max instead of mean over pieces, i.e. 1 exactly when an
    executable completion exists (agent mode's exact planner).
    """
    if mask.graspable or mask.completable:
        raise ValueError("the expectimax supports the vertical-access and support predicates only")
    t = action_tables()
    sol = cube_solutions()
    n = len(sol)
    sol_bits = t.bits[sol]                                     # (n, 7)
    subsets = np.arange(128)
    occ_sub = np.zeros((128, n), dtype=np.int64)
    for s in subsets:
        for p in range(7):
            if s >> p & 1:
                occ_sub[s] |= sol_bits[:, p]
    keys_sub = occ_sub | ((ALL_PIECES ^ subsets)[:, None].astype(np.int64) << 27)
    keys = np.unique(keys_sub)
    index_sub = np.searchsorted(keys, keys_sub)
    values = np.zeros(len(keys), dtype=np.float64)
    values[index_sub[ALL_PIECES]] = 1.0
    best = np.zeros(len(keys), dtype=np.float64)
    sizes = np.array([bin(s).count("1") for s in subsets])
    for placed in range(6, -1, -1):
        level = subsets[sizes == placed]
        total: dict[int, float] = {}
        top: dict[int, np.ndarray] = {}
        for s in level:
            parent = index_sub[s]
            for p in range(7):
                if s >> p & 1:
                    continue
                a = sol[:, p]
                occ = occ_sub[s]
                legal = (occ & t.bits[a]) == 0
                if mask.vertical_access:
                    legal &= (occ & t.above[a]) == 0
                if mask.supported:
                    legal &= (occ & t.support[a]) == t.support[a]
                child_value = np.where(legal, values[index_sub[s | 1 << p]], 0.0)
                best[parent] = 0.0
                np.maximum.at(best, parent, child_value)
                total[s] = total.get(s, 0.0) + best[parent]
                top[s] = np.maximum(top.get(s, 0.0), best[parent])
        for s in level:
            parent = index_sub[s]
            values[parent] = top[s] if chooser else total[s] / (7 - placed)
    return ExpectimaxTable(keys, values)


@cache
def expectimax_table(cache: Path | None = None, mask: MaskConfig = PAPER_MASK) -> ExpectimaxTable:
    """The table, from the cache file if present (computed and saved otherwise)."""
    path = _cache_path(cache, mask)
    if path.is_file():
        with np.load(path) as data:
            if int(data["version"]) == CACHE_VERSION:
                return ExpectimaxTable(data["keys"], data["values"])
    table = solve_expectimax(mask)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, keys=table.keys, values=table.values, version=CACHE_VERSION)
    return table


@cache
def agent_completion_table(mask: MaskConfig = PAPER_MASK) -> ExpectimaxTable:
    """1 for the states an executable completion exists from (agent mode), cached like the expectimax."""
    path = _cache_path(None, mask, "agent_completion")
    if path.is_file():
        with np.load(path) as data:
            if int(data["version"]) == CACHE_VERSION:
                return ExpectimaxTable(data["keys"], data["values"])
    table = solve_expectimax(mask, chooser=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, keys=table.keys, values=table.values, version=CACHE_VERSION)
    return table


def random_order_limit(cache: Path | None = None, mask: MaskConfig = PAPER_MASK,
                       progress: bool = False) -> tuple[float, int]:
    """(optimal random-order success rate, number of solution-consistent states)."""
    table = expectimax_table(cache, mask)
    return float(table.value(np.array([0]), np.array([ALL_PIECES]))[0]), len(table.keys)


def expectimax_episodes(episodes: int, rng: np.random.Generator,
                        mask: MaskConfig = PAPER_MASK) -> list[list[tuple[int, int]]]:
    """Random-order episodes played by the optimal policy: per step (current piece, action)."""
    table = expectimax_table(None, mask)
    t = action_tables()
    out = []
    for _ in range(episodes):
        occ, rem, steps = 0, ALL_PIECES, []
        while rem:
            left = [p for p in range(7) if rem >> p & 1]
            cur = left[rng.integers(len(left))]
            action = table.best_action(occ, rem, cur, mask)
            if action is None:
                break
            steps.append((cur, action))
            occ |= int(t.bits[action])
            rem &= ~(1 << cur)
        if steps:
            out.append(steps)
    return out
