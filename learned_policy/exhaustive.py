"""The exhaustive agent-mode demonstrator: one demonstration per completable executable state.

Coverage by construction instead of by sampling. Every state the agent-mode evaluation can meet while a
completion still exists is reachable from the empty cube by legal moves through completable states only
(every prefix of an executable completion is itself completable), so a forward sweep over the exact
completion table (`expectimax.agent_completion_table`) enumerates them all, level by level. Each gets
the consistent demonstrator's move (demonstrations.py): among the legal moves that keep an executable
completion, the one with the highest shaped reward scored without placement history, ties to the lowest
action index. Vectorised over states and actions; the labels equal the consistent demonstrator's
by construction (a test checks them against `reward_terms`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from learned_policy.action_tables import FULL, action_tables, popcount
from learned_policy.curriculum import ALL_PIECES
from learned_policy.masks import PAPER_MASK, MaskConfig, legal_masks_compact
from learned_policy.reward import PAPER_REWARD, RewardConfig

CHUNK = 8192  # states per vectorised block: (CHUNK, 688) masks stay a few MB


@dataclass(frozen=True)
class ExhaustiveDemonstrations:
    """Every completable executable agent-mode state (occ, rem) with its demonstrated action and reward."""

    occ: np.ndarray
    rem: np.ndarray
    action: np.ndarray
    reward: np.ndarray

    def pieces_left(self) -> np.ndarray:
        """Remaining pieces per state (1..7)."""
        return np.array([bin(int(r)).count("1") for r in self.rem])


def history_free_rewards(occupancy: np.ndarray, actions: np.ndarray,
                         config: RewardConfig = PAPER_REWARD) -> np.ndarray:
    """Shaped reward of placing each action on each occupancy with an empty placement history.

    The same terms as `reward.reward_terms(occ, a, PlacementHistory())`, vectorised: the ground-first
    streak holds and the logic term is ok, because no earlier piece is known.
    """
    t = action_tables()
    occ = np.asarray(occupancy, dtype=np.int64)
    a = np.asarray(actions, dtype=np.int64)
    after = occ | t.bits[a]
    top = np.where(after >> 18 & 0x1FF, 2, np.where(after >> 9 & 0x1FF, 1, 0))
    ground = np.where(t.on_ground[a], config.ground_first, 0.0)
    access = np.where((occ & t.above[a]) == 0, config.access_clear, config.access_blocked)
    contacts = popcount(occ & t.neighbours[a])
    complete = np.where(after == FULL, config.complete, 0.0)
    return (config.base + ground + access + config.height_per_layer * top + config.logic_ok
            + config.structure_per_contact * contacts + complete)


@cache
def exhaustive_demonstrations(mask: MaskConfig = PAPER_MASK,
                              reward: RewardConfig = PAPER_REWARD) -> ExhaustiveDemonstrations:
    """Sweep from the empty cube over completable states; label each with its consistent best move (cached,
    ~0.6 s; the arrays are shared, do not modify them)."""
    from learned_policy.expectimax import agent_completion_table

    table = agent_completion_table(mask)
    t = action_tables()
    c = t.compact
    frontier_occ, frontier_rem = np.array([0], dtype=np.int64), np.array([ALL_PIECES], dtype=np.int64)
    out: dict[str, list[np.ndarray]] = {"occ": [], "rem": [], "action": [], "reward": []}
    while len(frontier_occ) and frontier_rem[0] != 0:
        children: list[np.ndarray] = []
        for lo in range(0, len(frontier_occ), CHUNK):
            occ, rem = frontier_occ[lo:lo + CHUNK], frontier_rem[lo:lo + CHUNK]
            legal = legal_masks_compact(occ, rem, np.full(len(occ), -1), mask)
            rows, cols = np.nonzero(legal)
            actions = c[cols]
            child_occ = occ[rows] | t.bits[actions]
            child_rem = rem[rows] & ~(np.int64(1) << t.piece[actions])
            alive = table.value(child_occ, child_rem) > 0
            rows, actions = rows[alive], actions[alive]
            children.append(child_occ[alive] | (child_rem[alive] << 27))
            scores = history_free_rewards(occ[rows], actions, reward)
            # Highest score per state, then the lowest action index among the ties (nonzero is row-major,
            # so actions are ascending within a row): sort by (row, -score, action) and keep each row's first.
            order = np.lexsort((actions, -scores, rows))
            first = order[np.r_[True, rows[order][1:] != rows[order][:-1]]]
            if len(np.unique(rows)) != len(occ):
                raise RuntimeError("a swept state has no completable move: the completion table is inconsistent")
            out["occ"].append(occ[rows[first]])
            out["rem"].append(rem[rows[first]])
            out["action"].append(actions[first])
            out["reward"].append(scores[first])
        keys = np.unique(np.concatenate(children))
        frontier_occ, frontier_rem = keys & FULL, keys >> 27
    return ExhaustiveDemonstrations(**{k: np.concatenate(v) for k, v in out.items()})


def exhaustive_transitions(mask: MaskConfig = PAPER_MASK, reward: RewardConfig = PAPER_REWARD,
                           weights: dict[int, int] | None = None) -> dict[str, np.ndarray]:
    """Replay columns (demonstrations.demonstration_transitions' format) of every exhaustive state.

    weights: pieces left -> how many copies of each such state to store (default 1 each), to weight the
    replay toward the levels where the policy fails.
    """
    demos = exhaustive_demonstrations(mask, reward)
    t = action_tables()
    copies = np.ones(len(demos.occ), dtype=np.int64)
    if weights:
        left = demos.pieces_left()
        for k, n in weights.items():
            copies[left == k] = n
    take = np.repeat(np.arange(len(demos.occ)), copies)
    occ, rem, action = demos.occ[take], demos.rem[take], demos.action[take]
    next_rem = rem & ~(np.int64(1) << t.piece[action])
    return {"occ": occ, "rem": rem, "cur": np.full(len(occ), -1), "action": action,
            "reward": demos.reward[take].astype(np.float32), "next_occ": occ | t.bits[action], "next_rem": next_rem,
            "next_cur": np.full(len(occ), -1), "done": next_rem == 0, "demo": np.ones(len(occ), dtype=bool)}


@dataclass(frozen=True)
class CoverageReport:
    """How a greedy policy does on every completable executable state."""

    states: int
    fatal: int                 # states where the greedy move leaves no executable completion
    fatal_by_pieces_left: dict[int, int]

    @property
    def rate(self) -> float:
        """Fraction of states whose greedy move keeps a completion (1.0 means every agent-mode episode
        from a completable start succeeds)."""
        return 1.0 - self.fatal / self.states


def greedy_coverage(q_values, demos: ExhaustiveDemonstrations | None = None,
                    mask: MaskConfig = PAPER_MASK) -> CoverageReport:
    """Check a policy's greedy move on every completable executable state.

    q_values: observations (B, 42) -> Q over the 688 inside actions (B, 688), e.g.
    `networks.numpy_policy(net).q_values`. A greedy policy that keeps a completion in every such state
    completes every agent-mode episode that starts completable, so rate 1.0 is 100 % at every level.
    """
    from learned_policy.expectimax import agent_completion_table
    from learned_policy.observation import encode_observations

    demos = demos if demos is not None else exhaustive_demonstrations(mask)
    table = agent_completion_table(mask)
    t = action_tables()
    fatal = np.zeros(len(demos.occ), dtype=bool)
    for lo in range(0, len(demos.occ), CHUNK):
        occ, rem = demos.occ[lo:lo + CHUNK], demos.rem[lo:lo + CHUNK]
        cur = np.full(len(occ), -1)
        legal = legal_masks_compact(occ, rem, cur, mask)
        q = np.where(legal, q_values(encode_observations(occ, rem, cur)), -np.inf)
        action = t.compact[np.argmax(q, axis=1)]
        alive = table.value(occ | t.bits[action], rem & ~(np.int64(1) << t.piece[action])) > 0
        fatal[lo:lo + CHUNK] = ~alive
    left = demos.pieces_left()
    return CoverageReport(len(fatal), int(fatal.sum()),
                          {int(k): int(fatal[left == k].sum()) for k in np.unique(left)})
