"""The shipped checkpoints load by default and play as documented in learned_policy/README.md."""

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.checkpoint import shipped_checkpoint
from learned_policy.evaluation import evaluate
from learned_policy.policy import PlacementPolicy


def test_shipped_agent_checkpoint_builds_the_cube_from_empty():
    policy = PlacementPolicy.load(order="agent")
    assert shipped_checkpoint("agent").stat().st_size < 5_000_000 and policy.order == "agent"
    occ, rem = 0, 127
    while rem:  # the deterministic empty-cube episode, placed greedily to the end
        a = policy.decide(occ, rem)
        assert a is not None, f"dead end with pieces {rem:07b} left"
        occ, rem = occ | int(action_tables().bits[a]), rem & ~(1 << int(action_tables().piece[a]))
    assert occ == (1 << 27) - 1
    assert evaluate(policy.decide, "agent", 1, 200, seed=1).success_rate >= 0.95


def test_shipped_random_checkpoint_is_near_the_optimum():
    policy = PlacementPolicy.load(order="random")
    assert policy.order == "random"
    result = evaluate(policy.decide, "random", 3, 400, seed=500)
    assert result.wilson[1] >= 0.60 and result.success_rate >= 0.55


def test_ranked_actions_start_with_the_decision_and_fall_in_q():
    import random

    from world_model.puzzle import cube_oracle

    policy = PlacementPolicy.load(order="agent")
    rng = random.Random(5)
    for _ in range(20):
        occ, rem = cube_oracle.random_played_state(rng, max_pieces=5)
        actions, q = policy.ranked(occ, rem)
        chosen = policy.decide(occ, rem)
        if chosen is None:
            assert len(actions) == 0
            continue
        assert int(actions[0]) == chosen
        assert list(q) == sorted(q, reverse=True)
        legal = set(np.flatnonzero(cube_oracle.legal_actions(occ, rem)).tolist())
        assert set(actions.tolist()) == legal


def test_shipped_agent_checkpoint_keeps_a_completion_in_every_completable_state():
    from learned_policy.exhaustive import greedy_coverage

    policy = PlacementPolicy.load(order="agent")
    report = greedy_coverage(policy.network.q_values, mask=policy.mask)
    assert report.states == 24_061 and report.fatal == 0, report.fatal_by_pieces_left
