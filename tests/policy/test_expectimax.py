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
