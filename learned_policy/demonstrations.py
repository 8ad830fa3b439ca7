"""DQfD-style demonstrations from the exact planner, as replay columns.

Agent mode, two demonstrators: "random" — a random solution built in a random executable order (each
step legal under the mask) is an optimal episode, since it completes the cube; "consistent" — from a
random executable partial build (2-7 pieces left, like the curriculum's starts) the exact planner
always plays the same move in the same state: among the legal moves after which an executable
completion exists (`expectimax.agent_completion_table`), the one with the highest shaped reward,
ties to the lowest action index. Many moves are optimal in agent mode, and the large-margin loss
("the demonstrated move beats every other") is only well-posed when the demonstrator is a function
of the state; the random demonstrator picks different optimal moves in the same state.
"exhaustive" (exhaustive.py): the consistent demonstrator's move in every completable executable state
once (24,061 states), coverage by construction instead of by sampling.
Random mode: the pieces' arrival order is not the agent's to choose, so the demonstrator is the exact
expectimax policy (learned_policy.expectimax) playing random-order episodes.
"""

from __future__ import annotations

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.curriculum import ALL_PIECES, cube_solutions, random_build_order, start_state
from learned_policy.masks import PAPER_MASK, MaskConfig
from learned_policy.reward import PAPER_REWARD, PlacementHistory, RewardConfig, advance_history, reward_terms

DEMONSTRATORS: tuple[str, ...] = ("random", "consistent", "exhaustive")


def demonstration_transitions(order: str, episodes: int, rng: np.random.Generator,
                              mask: MaskConfig = PAPER_MASK, reward: RewardConfig = PAPER_REWARD,
                              demonstrator: str = "random") -> dict[str, np.ndarray]:
    """Replay columns (occ, rem, cur, action, reward, next_*, done, demo) of `episodes` planner episodes."""
    starts: list[tuple[int, int]] | None = None
    if order == "agent" and demonstrator == "exhaustive":
        from learned_policy.exhaustive import exhaustive_transitions

        return exhaustive_transitions(mask, reward)  # every completable state once; `episodes` is unused
    if order == "agent" and demonstrator == "consistent":
        starts, episodes_actions = _consistent_agent_episodes(episodes, rng, mask, reward)
    elif order == "agent":
        episodes_actions = _agent_episodes(episodes, rng, mask)
    else:
        from learned_policy.expectimax import expectimax_episodes

        episodes_actions = expectimax_episodes(episodes, rng, mask)
    t = action_tables()
    cols: dict[str, list] = {k: [] for k in ("occ", "rem", "cur", "action", "reward", "next_occ", "next_rem",
                                             "next_cur", "done", "demo")}
    for n, steps in enumerate(episodes_actions):
        occ, rem = starts[n] if starts is not None else (0, ALL_PIECES)
        history = PlacementHistory()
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


def _consistent_agent_episodes(episodes: int, rng: np.random.Generator, mask: MaskConfig,
                               reward: RewardConfig) -> tuple[list[tuple[int, int]], list[list[tuple[int, int]]]]:
    from learned_policy.expectimax import agent_completion_table
    from learned_policy.masks import legal_masks_compact

    table = agent_completion_table(mask)
    t = action_tables()
    starts, out = [], []
    for _ in range(episodes):
        occ, rem = start_state(int(rng.integers(1, 4)), rng, mask=mask, order="agent")
        starts.append((occ, rem))
        steps = []
        while rem:
            legal = t.compact[legal_masks_compact(np.array([occ]), np.array([rem]), np.array([-1]), mask)[0]]
            alive = legal[table.value(occ | t.bits[legal], rem & ~(1 << t.piece[legal])) > 0]
            # Scored without the placement history (not part of the state), so the choice is a function
            # of the state; argmax takes the first maximum, the lowest action index.
            scores = [sum(reward_terms(occ, int(a), PlacementHistory(), reward).values()) for a in alive]
            a = int(alive[int(np.argmax(scores))])
            steps.append((-1, a))
            occ |= int(t.bits[a])
            rem &= ~(1 << int(t.piece[a]))
        out.append(steps)
    return starts, out
