"""The afterstate network: Q of (state, placement) pairs, its numpy copy, masked evaluation, checkpoints."""

from dataclasses import replace

import numpy as np
import torch

from learned_policy.action_tables import action_tables
from learned_policy.agent import DQNConfig, MaskedDQN, build_network
from learned_policy.checkpoint import load_checkpoint, save_checkpoint
from learned_policy.masks import MaskConfig, legal_masks_compact
from learned_policy.networks import AfterstateNetwork, NumpyAfterstatePolicy, afterstate_inputs
from learned_policy.observation import encode_observation, encode_observations
from learned_policy.policy import PlacementPolicy

CFG = DQNConfig(head="afterstate", hidden=(32, 16))


def test_inputs_are_the_cells_and_the_piece():
    t = action_tables()
    c = t.compact
    x = afterstate_inputs(t.piece[c], t.cells[c])
    assert x.shape == (688, 34)
    assert (x[:, :27].sum(axis=1) == np.where(t.piece[c] == 0, 3, 4)).all()
    bits = (x[:, :27] * (1 << np.arange(27))).sum(axis=1).astype(np.int64)
    assert (bits == t.bits[c]).all() and (x[:, 27:].argmax(axis=1) == t.piece[c]).all()


def test_pairs_equal_a_plain_mlp_over_state_and_placement():
    net = build_network(CFG)
    assert isinstance(net, AfterstateNetwork)
    obs = torch.from_numpy(encode_observations(np.array([0, 511, 7]), np.array([127, 0b1110000, 126]),
                                               np.array([-1, -1, 3])))
    rows, acts = torch.tensor([0, 1, 2, 2]), torch.tensor([0, 5, 100, 687])
    x = torch.cat([obs[rows], net.action_inputs[acts]], dim=1)
    w = torch.cat([net.state_in.weight, net.action_in.weight], dim=1)
    expected = net.rest(torch.relu(x @ w.T + net.state_in.bias))[:, 0]
    assert torch.allclose(net.pairs(obs, rows, acts), expected, atol=1e-5)


def test_masked_values_numpy_copy_and_greedy_agree():
    net = build_network(CFG).eval()
    occ, rem = 0b111_000_111, 0b1011011
    obs = encode_observation(occ, rem, -1)
    legal = legal_masks_compact(np.array([occ]), np.array([rem]), np.array([-1]))[0]
    with torch.no_grad():
        full = net(torch.from_numpy(obs[None]))[0].numpy()
        masked = net.q_masked(torch.from_numpy(obs[None]), torch.from_numpy(legal[None]), -1e9)[0].numpy()
    assert np.allclose(masked[legal], full[legal], atol=1e-5) and (masked[~legal] == -1e9).all()
    numpy_net = NumpyAfterstatePolicy(net)
    assert np.allclose(numpy_net.q_values(obs), full, atol=1e-4)
    q = numpy_net.q_masked(obs, legal)
    assert np.isinf(q[~legal]).all() and np.allclose(q[legal], full[legal], atol=1e-4)
    agent = MaskedDQN(CFG)
    agent.online.load_state_dict(net.state_dict())
    full_mask = np.zeros(len(action_tables().bits), dtype=bool)
    full_mask[action_tables().compact] = legal
    best = action_tables().compact[np.flatnonzero(legal)[np.argmax(full[legal])]]
    assert agent.greedy(obs, full_mask) == best


def test_checkpoint_round_trip_and_policy_decides_legal(tmp_path):
    net = build_network(CFG)
    save_checkpoint(tmp_path / "a.pt", net, CFG, MaskConfig(), "agent", {"seed": 1})
    loaded, cfg, _mask, _order, _meta = load_checkpoint(tmp_path / "a.pt")
    obs = torch.from_numpy(encode_observation(0, 127, -1)[None])
    with torch.no_grad():
        assert torch.equal(net.eval()(obs), loaded(obs)) and cfg.head == "afterstate"
    policy = PlacementPolicy.load(tmp_path / "a.pt")
    a = policy.decide(0, 127, -1)
    assert a in set(action_tables().compact[legal_masks_compact(np.array([0]), np.array([127]), np.array([-1]))[0]])


def test_update_lowers_the_loss_on_a_fixed_batch():
    from learned_policy.demonstrations import demonstration_transitions

    agent = MaskedDQN(replace(CFG, demo_loss_weight=0.0), seed=0)
    batch = demonstration_transitions("agent", 8, np.random.default_rng(0))
    weights = np.ones(len(batch["occ"]), dtype=np.float32)
    first = agent.update(batch, weights)[0]
    for _ in range(100):
        last = agent.update(batch, weights)[0]
    assert last < 0.3 * first
