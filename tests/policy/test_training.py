"""A short training run must beat the random legal policy; it writes checkpoints, metrics and plots."""

from dataclasses import replace

from learned_policy.agent import FAST_PRESET
from learned_policy.evaluation import evaluate, random_legal_decider
from learned_policy.plots import plot_training
from learned_policy.policy import PlacementPolicy
from learned_policy.training import TrainSettings, train


def test_short_training_beats_random_policy(tmp_path):
    cfg = replace(FAST_PRESET, head="cells", hidden=(64,), demo_episodes=200, warmup_episodes=10,
                  epsilon_start=0.3, epsilon_decay_episodes=100, promote_window=10**6, batch_size=32)
    result = train(TrainSettings(order="agent", seed=0, minutes=3, max_episodes=200, out_dir=tmp_path, config=cfg,
                                 validate_every_s=1e9, validate_episodes=10), progress=False)
    assert result.episodes == 200 and result.updates > 100
    assert result.metrics_path.read_text().count("\n") == 201
    trained = evaluate(PlacementPolicy.load(result.last_path).decide, "agent", 1, 200, seed=77)
    baseline = evaluate(random_legal_decider(0), "agent", 1, 200, seed=77)
    assert trained.success_rate >= baseline.success_rate + 0.15, (trained.success_rate, baseline.success_rate)
    pngs = plot_training(result.metrics_path, tmp_path)
    assert all(p.stat().st_size > 1000 for p in pngs) and len(pngs) == 5


def test_same_seed_same_run(tmp_path):
    cfg = replace(FAST_PRESET, hidden=(16,), demo_episodes=20, warmup_episodes=5, epsilon_decay_episodes=40,
                  batch_size=16)

    def run(name):
        result = train(TrainSettings(order="random", seed=3, minutes=2, max_episodes=60, out_dir=tmp_path / name,
                                     config=cfg, validate_every_s=1e9, validate_episodes=5), progress=False)
        rows = result.metrics_path.read_text().splitlines()
        return [",".join(r.split(",")[:8]) for r in rows]  # everything but the wall-clock columns

    assert run("a") == run("b")


def test_pretraining_alone_learns_from_consistent_demonstrations(tmp_path):
    # DQfD's pre-training phase: every update before the first environment step, on demonstrations only.
    cfg = replace(FAST_PRESET, head="cells", hidden=(64,), demo_episodes=300, demonstrator="consistent",
                  pretrain_updates=300, batch_size=32)
    result = train(TrainSettings(order="agent", seed=0, minutes=3, max_episodes=0, out_dir=tmp_path, config=cfg,
                                 validate_every_s=1e9, validate_episodes=10), progress=False)
    assert result.updates == 300 and result.env_steps == 0 and result.episodes == 0
    trained = evaluate(PlacementPolicy.load(result.best_path).decide, "agent", 1, 200, seed=77)
    baseline = evaluate(random_legal_decider(0), "agent", 1, 200, seed=77)
    assert trained.success_rate >= baseline.success_rate + 0.15, (trained.success_rate, baseline.success_rate)


def test_exhaustive_pretraining_beats_random_and_logs_exact_coverage(tmp_path):
    cfg = replace(FAST_PRESET, head="cells", hidden=(64,), demo_episodes=1, demonstrator="exhaustive",
                  pretrain_updates=300, batch_size=64, symmetry_augment=False)
    # One environment episode after pre-training, so the run ends with a validation row.
    result = train(TrainSettings(order="agent", seed=0, minutes=3, max_episodes=1, out_dir=tmp_path, config=cfg,
                                 validate_every_s=1e9, validate_episodes=10), progress=False)
    assert 300 <= result.updates <= 307 and 1 <= result.env_steps <= 7 and not result.exact
    trained = evaluate(PlacementPolicy.load(result.best_path).decide, "agent", 2, 200, seed=77)
    baseline = evaluate(random_legal_decider(0), "agent", 2, 200, seed=77)
    assert trained.success_rate >= baseline.success_rate + 0.15, (trained.success_rate, baseline.success_rate)
    header, row = (tmp_path / "validation.csv").read_text().splitlines()
    assert header.endswith(",coverage,fatal_states")
    coverage, fatal = row.split(",")[-2:]
    assert 0.0 < float(coverage) < 1.0 and abs(float(coverage) - (1 - int(fatal) / 24_061)) < 1e-5


def test_stop_when_exact_ends_the_run_at_the_first_full_coverage(tmp_path, monkeypatch):
    import learned_policy.training as training
    from learned_policy.exhaustive import CoverageReport

    calls = []

    def fake_coverage(agent, settings):
        calls.append(agent.updates)  # full coverage from the second validation on
        return CoverageReport(24_061, 0 if len(calls) > 1 else 5, {})

    monkeypatch.setattr(training, "_coverage", fake_coverage)
    cfg = replace(FAST_PRESET, hidden=(16,), demo_episodes=1, demonstrator="exhaustive", pretrain_updates=10**6,
                  batch_size=16, symmetry_augment=False)
    result = train(TrainSettings(order="agent", seed=0, minutes=2, out_dir=tmp_path, config=cfg,
                                 validate_every_s=0.5, validate_episodes=5, stop_when_exact=True), progress=False)
    assert result.exact and len(calls) == 2 and result.updates == calls[-1] and result.env_steps == 0
    assert result.wall_s < 60 and len((tmp_path / "validation.csv").read_text().splitlines()) == 3
