"""Q heads (additive decomposition exact, numpy forward equal to torch), prioritized replay."""

import numpy as np
import pytest
import torch

from learned_policy.action_tables import action_tables
from learned_policy.agent import DQNConfig, build_network
from learned_policy.networks import NumpyPolicy
from learned_policy.observation import OBS_DIM, encode_observation
from learned_policy.replay import PrioritizedReplay


def test_split_head_is_q_ori_plus_q_pos():
    net = build_network(DQNConfig(head="split", dueling=False, hidden=(16,)))
    obs = torch.rand(3, OBS_DIM)
    q = net(obs)
    out = net.head(net.trunk(obs))
    t = action_tables()
    c = t.compact
    expected = out[:, t.orientation[c]] + out[:, 92 + t.anchor[c]]
    assert q.shape == (3, 688)
    assert torch.allclose(q, expected, atol=1e-5)


def test_numpy_forward_matches_torch_for_every_head():
    for head in ("flat", "split", "cells"):
        for dueling in (False, True):
            net = build_network(DQNConfig(head=head, dueling=dueling, hidden=(32, 32))).eval()
            obs = encode_observation(12345, 0b1010101, 2)
            with torch.no_grad():
                q_torch = net(torch.from_numpy(obs[None]))[0].numpy()
            assert np.allclose(NumpyPolicy(net).q_values(obs), q_torch, atol=1e-4)


def test_replay_samples_in_proportion_to_priority_and_keeps_demos():
    replay = PrioritizedReplay(10, {"x": np.int64}, alpha=1.0, eps=0.0, demo_eps=0.0, seed=0)
    replay.add(as_demo=True, x=np.array([100]))
    replay.add(x=np.arange(20))  # wraps: the demo in slot 0 is never overwritten
    assert replay.data["x"][0] == 100 and len(replay) == 10
    replay.update_priorities(np.arange(10), np.array([1.0] + [0.0] * 8 + [3.0]))
    idx, batch, weights = replay.sample(4000, beta=1.0)
    share = np.bincount(idx, minlength=10) / 4000
    assert abs(share[0] - 0.25) < 0.03 and abs(share[9] - 0.75) < 0.03 and share[1:9].sum() == 0
    assert weights.max() == 1.0 and np.all(weights[idx == 9] < weights[idx == 0][0])


def test_demo_only_sampling_draws_demonstrations_in_proportion_to_priority():
    replay = PrioritizedReplay(10, {"x": np.int64}, alpha=1.0, eps=0.0, demo_eps=0.0, seed=0)
    with pytest.raises(ValueError, match="no demonstrations"):
        replay.sample(4, beta=1.0, demo_only=True)
    replay.add(as_demo=True, x=np.array([100, 101]))
    replay.add(x=np.arange(5))
    replay.update_priorities(np.arange(7), np.array([1.0, 3.0, 50.0, 50.0, 50.0, 50.0, 50.0]))
    idx, batch, weights = replay.sample(4000, beta=1.0, demo_only=True)
    assert set(np.unique(idx)) == {0, 1} and set(np.unique(batch["x"])) == {100, 101}
    assert abs(np.mean(idx == 1) - 0.75) < 0.03
    assert weights.max() == 1.0 and np.all(weights[idx == 1] < weights[idx == 0][0])


def test_single_and_batched_observations_agree():
    from learned_policy.observation import encode_observations

    rng = np.random.default_rng(0)
    occ, rem, cur = rng.integers(0, 2**27, 50), rng.integers(0, 128, 50), rng.integers(-1, 7, 50)
    batch = encode_observations(occ, rem, cur)
    for i in range(50):
        assert np.array_equal(encode_observation(int(occ[i]), int(rem[i]), int(cur[i])), batch[i])
