"""The paper's curriculum: start from a random solution with 2 (L1), 3 (L2) or all 7 (L3) pieces removed,
and promote automatically when the rolling success rate reaches a threshold.

The removed pieces are the last ones of a random *executable* build order of that solution (each piece
legal under the mask when placed), so every start state is one the robot could really have built.

Level 3 in agent mode: from the empty cube a greedy policy is deterministic, so "1,000 episodes" would be
one episode replayed. There, level 3 removes 4, 5, 6 or all 7 pieces (uniformly): a quarter of the
episodes is the paper's empty cube, the rest are executable partial builds with 1-3 pieces in place,
which is what the robot resumes from after Recover took a piece back out, after a restart, or after the
exact fallback placed the first pieces. Random mode keeps the empty cube (the random arrival order
already makes its episodes differ, and the 67.52 % optimum is for the empty cube).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from functools import cache

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.masks import PAPER_MASK, MaskConfig, default_grasp_rule

LEVEL_PIECES_REMOVED: dict[int, int] = {1: 2, 2: 3, 3: 7}
AGENT_LEVEL3_REMOVED: tuple[int, ...] = (4, 5, 6, 7)
ALL_PIECES = (1 << 7) - 1


@cache
def cube_solutions() -> np.ndarray:
    """All 11,520 cube solutions as (n, 7) action indices, column j = piece j (PIECES order)."""
    from world_model.puzzle.action_space import CUBE_CELLS, placement_action
    from world_model.puzzle.solver import solutions

    rows = []
    for solution in solutions(CUBE_CELLS):
        by_piece = {p.piece: placement_action(p) for p in solution}
        rows.append([by_piece[letter] for letter in "VLTZABP"])
    table = np.asarray(rows, dtype=np.int64)
    table.setflags(write=False)
    return table


def random_build_order(solution: np.ndarray, rng: np.random.Generator,
                       mask: MaskConfig = PAPER_MASK) -> list[int] | None:
    """A uniformly-chosen-at-each-step executable order of a solution's 7 actions (None if none exists)."""
    t = action_tables()
    grasp = None
    if mask.graspable:
        grasp = mask.grasp_predicate or default_grasp_rule()
    actions = [int(a) for a in solution]
    bits = {a: int(t.bits[a]) for a in actions}
    above = {a: int(t.above[a]) for a in actions}
    support = {a: int(t.support[a]) for a in actions}

    def legal(a: int, occ: int) -> bool:
        if occ & bits[a] or (mask.vertical_access and occ & above[a]):
            return False
        if mask.supported and occ & support[a] != support[a]:
            return False
        return grasp is None or bool(grasp(np.array([occ]))[0, a])

    def extend(order: list[int], occ: int, left: list[int]) -> list[int] | None:
        if not left:
            return order
        options = [a for a in left if legal(a, occ)]
        for k in rng.permutation(len(options)):
            a = options[k]
            found = extend(order + [a], occ | bits[a], [b for b in left if b != a])
            if found is not None:
                return found
        return None

    return extend([], 0, actions)


def pieces_removed(level: int, order: str, rng: np.random.Generator) -> int:
    """How many pieces a fresh episode at `level` starts without (agent-mode L3 draws 4-7, see above)."""
    if level not in LEVEL_PIECES_REMOVED:
        raise ValueError(f"unknown curriculum level {level}; expected 1, 2 or 3")
    if level == 3 and order == "agent":
        return AGENT_LEVEL3_REMOVED[int(rng.integers(len(AGENT_LEVEL3_REMOVED)))]
    return LEVEL_PIECES_REMOVED[level]


def start_state(level: int, rng: np.random.Generator, solutions: np.ndarray | None = None,
                mask: MaskConfig = PAPER_MASK, order: str = "random") -> tuple[int, int]:
    """(occupancy, remaining pieces) of a fresh episode at a curriculum level and order mode."""
    removed = pieces_removed(level, order, rng)
    if removed == 7:
        return 0, ALL_PIECES
    table = cube_solutions() if solutions is None else solutions
    t = action_tables()
    while True:
        order = random_build_order(table[rng.integers(len(table))], rng, mask)
        if order is not None:
            break
    occ, rem = 0, ALL_PIECES
    for a in order[: 7 - removed]:
        occ |= int(t.bits[a])
        rem &= ~(1 << int(t.piece[a]))
    return occ, rem


@dataclass
class Curriculum:
    """Automatic promotion L1 -> L2 -> L3 once the rolling success over `window` episodes >= threshold."""

    level: int = 1
    threshold: float = 0.9
    window: int = 200
    final_level: int = 3

    def __post_init__(self) -> None:
        self._results: deque[bool] = deque(maxlen=self.window)

    def record(self, success: bool) -> bool:
        """Record one episode's outcome; returns True when this promoted the level."""
        self._results.append(success)
        if (self.level < self.final_level and len(self._results) == self.window
                and self.rolling_success >= self.threshold):
            self.level += 1
            self._results.clear()
            return True
        return False

    @property
    def rolling_success(self) -> float:
        """Success rate over the episodes recorded at the current level (up to `window`)."""
        return float(np.mean(self._results)) if self._results else 0.0
