"""The exhaustive demonstrator: every completable executable state once, labelled like the consistent one."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from learned_policy.action_tables import FULL, action_tables
from learned_policy.curriculum import ALL_PIECES, start_state
from learned_policy.demonstrations import demonstration_transitions
from learned_policy.exhaustive import exhaustive_demonstrations, greedy_coverage, history_free_rewards
from learned_policy.expectimax import agent_completion_table
from learned_policy.masks import legal_masks_compact
from learned_policy.reward import PlacementHistory, reward_terms

DEMOS = exhaustive_demonstrations()
KEYS = DEMOS.occ | (DEMOS.rem << 27)


def _is_state(occ, rem) -> np.ndarray:
    key = np.asarray(occ, dtype=np.int64) | (np.asarray(rem, dtype=np.int64) << 27)
    return np.isin(key, KEYS)


def test_counts_one_empty_cube_and_no_duplicates():
    assert len(DEMOS.occ) == 24_061 and len(np.unique(KEYS)) == len(KEYS)
    left, counts = np.unique(DEMOS.pieces_left(), return_counts=True)
    assert dict(zip(left.tolist(), counts.tolist(), strict=True)) == {
        1: 116, 2: 2568, 3: 9346, 4: 9346, 5: 2568, 6: 116, 7: 1}
    assert _is_state(0, ALL_PIECES)


def test_every_label_is_legal_and_keeps_a_completion_and_the_set_is_closed():
    t, table = action_tables(), agent_completion_table()
    legal = legal_masks_compact(DEMOS.occ, DEMOS.rem, np.full(len(DEMOS.occ), -1))
    assert legal[np.arange(len(DEMOS.occ)), t.compact_of[DEMOS.action]].all()
    after_occ = DEMOS.occ | t.bits[DEMOS.action]
    after_rem = DEMOS.rem & ~(np.int64(1) << t.piece[DEMOS.action])
    assert (table.value(after_occ, after_rem) > 0).all()
    unfinished = after_rem != 0
    assert _is_state(after_occ[unfinished], after_rem[unfinished]).all()
    assert (after_occ[~unfinished] == FULL).all()


@given(st.integers(0, 24_060))
def test_label_is_the_best_history_free_reward_among_completable_moves_lowest_index_on_ties(i):
    t, table = action_tables(), agent_completion_table()
    occ, rem = int(DEMOS.occ[i]), int(DEMOS.rem[i])
    legal = t.compact[legal_masks_compact(np.array([occ]), np.array([rem]), np.array([-1]))[0]]
    alive = legal[table.value(occ | t.bits[legal], rem & ~(1 << t.piece[legal])) > 0]
    scores = [sum(reward_terms(occ, int(a), PlacementHistory()).values()) for a in alive]
    assert int(DEMOS.action[i]) == int(alive[int(np.argmax(scores))])
    assert DEMOS.reward[i] == max(scores)
    assert np.allclose(history_free_rewards(np.full(len(alive), occ), alive), scores)


def test_consistent_demonstrations_are_a_subset_with_the_same_labels():
    demos = demonstration_transitions("agent", 60, np.random.default_rng(5), demonstrator="consistent")
    label = dict(zip(KEYS.tolist(), DEMOS.action.tolist(), strict=True))
    for o, r, a in zip(demos["occ"], demos["rem"], demos["action"], strict=True):
        assert label[int(o) | int(r) << 27] == int(a)


def test_evaluation_start_states_are_all_covered():
    rng = np.random.default_rng(11)
    starts = [start_state(level, rng, order="agent") for level in (1, 2, 3) for _ in range(100)]
    assert _is_state([o for o, _ in starts], [r for _, r in starts]).all()


def test_exhaustive_replay_columns():
    cols = demonstration_transitions("agent", 1, np.random.default_rng(0), demonstrator="exhaustive")
    assert len(cols["occ"]) == 24_061 and cols["demo"].all() and (cols["cur"] == -1).all()
    assert cols["done"].sum() == 116 and (cols["next_occ"][cols["done"]] == FULL).all()


def test_greedy_coverage_is_exact_for_the_demonstrator_and_catches_a_bad_policy():
    compact_of = action_tables().compact_of

    def oracle(obs: np.ndarray) -> np.ndarray:
        occ = (obs[:, :27] > 0.5) @ (1 << np.arange(27))
        rem = (obs[:, 27:34] > 0.5) @ (1 << np.arange(7))
        q = np.zeros((len(obs), 688), dtype=np.float32)
        order = np.argsort(KEYS)
        idx = order[np.searchsorted(KEYS[order], occ | (rem << 27))]
        q[np.arange(len(obs)), compact_of[DEMOS.action[idx]]] = 1.0
        return q

    report = greedy_coverage(oracle)
    assert report.states == 24_061 and report.fatal == 0 and report.rate == 1.0
    # Always the lowest legal index: fatal somewhere (the paper's mask allows dead-end moves by design).
    lowest = greedy_coverage(lambda obs: np.tile(-np.arange(688, dtype=np.float32), (len(obs), 1)))
    assert 0 < lowest.fatal < lowest.states and sum(lowest.fatal_by_pieces_left.values()) == lowest.fatal


def test_weights_repeat_the_states_with_that_many_pieces_left():
    from learned_policy.exhaustive import exhaustive_transitions

    cols = exhaustive_transitions(weights={4: 3, 7: 0})
    assert len(cols["occ"]) == 24_061 + 2 * 9_346 - 1
    left = np.bitwise_count(cols["rem"].astype(np.int64))
    assert (left == 4).sum() == 3 * 9_346 and (left == 7).sum() == 0
