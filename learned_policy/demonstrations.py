"""DQfD-style demonstrations from the exact planner, as replay columns.

Agent mode: the planner is the exact solver plus executable orders: a random solution built in a random
executable order (each step legal under the mask) is an optimal episode, since it completes the cube.
Random mode: the pieces' arrival order is not the agent's to choose, so the demonstrator is the exact
expectimax policy (learned_policy.expectimax) playing random-order episodes.
"""

from __future__ import annotations

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.curriculum import ALL_PIECES, cube_solutions, random_build_order
from learned_policy.masks import PAPER_MASK, MaskConfig
from learned_policy.reward import PAPER_REWARD, PlacementHistory, RewardConfig, advance_history, reward_terms


def demonstration_transitions(order: str, episodes: int, rng: np.random.Generator,
                              mask: MaskConfig = PAPER_MASK,
                              reward: RewardConfig = PAPER_REWARD) -> dict[str, np.ndarray]:
    """Replay columns (occ, rem, cur, action, reward, next_*, done, demo) of `episodes` planner episodes."""
    if order == "agent":
        episodes_actions = _agent_episodes(episodes, rng, mask)
    else:
        from learned_policy.expectimax import expectimax_episodes

        episodes_actions = expectimax_episodes(episodes, rng, mask)
    t = action_tables()
    cols: dict[str, list] = {k: [] for k in ("occ", "rem", "cur", "action", "reward", "next_occ", "next_rem",
                                             "next_cur", "done", "demo")}
    for steps in episodes_actions:
        occ, rem, history = 0, ALL_PIECES, PlacementHistory()
        for k, (cur, action) in enumerate(steps):
            terms = reward_terms(occ, action, history, reward)
            history = advance_history(history, action)
            next_occ = occ | int(t.bits[action])
            next_rem = rem & ~(1 << int(t.piece[action]))
            next_cur = steps[k + 1][0] if k + 1 < len(steps) else -1
            last = k + 1 == len(steps)
            for name, value in (("occ", occ), ("rem", rem), ("cur", cur), ("action", action),
                                ("reward", sum(terms.values())), ("next_occ", next_occ), ("next_rem", next_rem),
                                ("next_cur", next_cur), ("done", last), ("demo", True)):
                cols[name].append(value)
            occ, rem = next_occ, next_rem
    return {name: np.asarray(values) for name, values in cols.items()}


def _agent_episodes(episodes: int, rng: np.random.Generator, mask: MaskConfig) -> list[list[tuple[int, int]]]:
    table = cube_solutions()
    out: list[list[tuple[int, int]]] = []
    while len(out) < episodes:
        build = random_build_order(table[rng.integers(len(table))], rng, mask)
        if build is not None:
            out.append([(-1, a) for a in build])
    return out
