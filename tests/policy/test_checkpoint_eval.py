"""Checkpoint round trips and clear errors; Wilson intervals; the eval CLI's last line."""

import pytest
import torch

from learned_policy.agent import DQNConfig, build_network
from learned_policy.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from learned_policy.evaluation import evaluate, random_legal_decider, wilson_interval
from learned_policy.masks import MaskConfig
from learned_policy.observation import encode_observation
from learned_policy.policy import PlacementPolicy
from trees.cli.main import main


def small_checkpoint(path, order="agent"):
    cfg = DQNConfig(head="cells", hidden=(16,))
    net = build_network(cfg)
    save_checkpoint(path, net, cfg, MaskConfig(), order, {"seed": 7})
    return net


def test_round_trip_gives_identical_q_values(tmp_path):
    net = small_checkpoint(tmp_path / "a.pt")
    loaded, cfg, mask, order, meta = load_checkpoint(tmp_path / "a.pt")
    obs = torch.from_numpy(encode_observation(511, 0b1111000, -1)[None])
    with torch.no_grad():
        assert torch.equal(net.eval()(obs), loaded(obs))
    assert cfg.head == "cells" and cfg.hidden == (16,) and order == "agent" and meta["seed"] == 7
    assert mask == MaskConfig()


def test_wrong_version_shape_and_format_are_clear_errors(tmp_path):
    small_checkpoint(tmp_path / "a.pt")
    blob = torch.load(tmp_path / "a.pt", weights_only=True)
    torch.save({**blob, "version": 99}, tmp_path / "v.pt")
    with pytest.raises(CheckpointError, match="version 99"):
        load_checkpoint(tmp_path / "v.pt")
    blob["config"]["hidden"] = [32]
    torch.save(blob, tmp_path / "s.pt")
    with pytest.raises(CheckpointError, match="do not fit"):
        load_checkpoint(tmp_path / "s.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a torch checkpoint"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save({"format": "other"}, tmp_path / "o.pt")
    with pytest.raises(CheckpointError, match="not a soma-masked-dqn"):
        load_checkpoint(tmp_path / "o.pt")


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and abs(hi - 0.2775) < 1e-3
    lo, hi = wilson_interval(1000, 1000)
    assert hi == 1.0 and abs(lo - 0.99617) < 1e-4
    lo, hi = wilson_interval(50, 100)
    assert abs(lo - 0.4038) < 1e-3 and abs(hi - 0.5962) < 1e-3


def test_policy_decides_a_legal_action(tmp_path):
    small_checkpoint(tmp_path / "a.pt")
    policy = PlacementPolicy.load(tmp_path / "a.pt")
    from learned_policy.masks import legal_mask

    a = policy.decide(0, 127, -1)
    assert legal_mask(0, 127, -1)[a]
    assert policy.decide((1 << 27) - 1, 0, -1) is None


def test_random_policy_evaluation_counts():
    result = evaluate(random_legal_decider(0), "agent", 1, 200, seed=5)
    assert result.episodes == 200 and result.successes + result.dead_ends == 200
    assert 0.1 < result.success_rate < 0.9
    assert result.mask_size_by_step[0] > result.mask_size_by_step[1] > 0


def test_eval_cli_last_line_and_bad_policy(tmp_path, capsys):
    small_checkpoint(tmp_path / "a.pt")
    assert main(["eval", "--policy", str(tmp_path / "a.pt"), "--level", "1", "--episodes", "20"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.startswith("level 1 greedy success: ") and "(Wilson 95% CI " in last
    assert main(["eval", "--policy", str(tmp_path / "a.pt"), "--order", "agent", "--level", "1", "--episodes", "5"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-2].startswith("exact coverage: the greedy move keeps a completion in ") and "of 24061" in lines[-2]
    assert main(["eval", "--policy", str(tmp_path / "missing.pt"), "--episodes", "5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no such checkpoint" in err[0]
