"""The exact random-order limit and the optimal policy it defines."""

import numpy as np

from learned_policy.evaluation import evaluate, wilson_interval
from learned_policy.expectimax import expectimax_table, random_order_limit


def test_random_order_optimum_is_67_5_percent(tmp_path):
    value, states = random_order_limit(cache=tmp_path / "x.npz")
    assert abs(value - 0.6752) < 5e-4
    assert 100_000 < states < 11520 * 128
    assert (tmp_path / "x.npz").is_file()


def test_expectimax_policy_achieves_its_value(tmp_path):
    table = expectimax_table(tmp_path / "x.npz")
    result = evaluate(lambda o, r, c, _m: table.best_action(o, r, c), "random", 3, 300, seed=3)
    lo, hi = wilson_interval(result.successes, result.episodes)
    assert lo <= 0.6752 <= hi
    assert table.value(np.array([(1 << 27) - 1]), np.array([0]))[0] == 1.0


def test_agent_completion_table_matches_the_solver_and_the_consistent_demonstrator_completes():
    from learned_policy.action_tables import action_tables
    from learned_policy.curriculum import start_state
    from learned_policy.demonstrations import demonstration_transitions
    from learned_policy.expectimax import agent_completion_table
    from learned_policy.masks import legal_masks_compact
    from world_model.puzzle.solver import completable

    table, t = agent_completion_table(), action_tables()
    assert table.value(np.array([0]), np.array([127]))[0] == 1.0
    rng = np.random.default_rng(3)
    for _ in range(25):
        occ, rem = start_state(int(rng.integers(1, 4)), rng, order="agent")
        legal = t.compact[legal_masks_compact(np.array([occ]), np.array([rem]), np.array([-1]))[0]]
        after_occ, after_rem = occ | t.bits[legal], rem & ~(1 << t.piece[legal])
        got = table.value(after_occ, after_rem) > 0
        assert list(got) == [completable(int(o), int(r)) for o, r in zip(after_occ, after_rem, strict=True)]
    demos = demonstration_transitions("agent", 40, rng, demonstrator="consistent")
    assert demos["done"].sum() == 40 and (demos["next_occ"][demos["done"]] == (1 << 27) - 1).all()
    # One move per state: the same (occ, rem) always gets the same action.
    seen = {}
    for o, r, a in zip(demos["occ"], demos["rem"], demos["action"], strict=True):
        assert seen.setdefault((int(o), int(r)), int(a)) == int(a)
