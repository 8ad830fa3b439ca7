"""The training loop (one function, CleanRL style): masked double DQN with prioritized replay, curriculum,
optional exact-planner demonstrations, periodic greedy validation, checkpoints and a metrics file.

With `DQNConfig.pretrain_updates` > 0 the run starts with DQfD's pre-training phase: that many updates
(TD + large-margin loss) on batches of demonstrations only, before the first environment step; the
wall-clock budget counts demonstration making and pre-training.

Model selection: every `validate_every_s` seconds the greedy policy plays `validate_episodes` episodes
at level 3 (agent mode: at each of L1, L2 and L3, scored by the worst) on validation seeds (disjoint
from the evaluation seeds of `soma eval`); the best is kept as `best.pt`, the last as `last.pt`. Agent mode with the cells/split/flat heads also
checks the greedy move on every completable executable state (exhaustive.greedy_coverage, ~1 s) and
scores the checkpoint by the worst of that and the levels: coverage 1.0 proves 100 % at every level, and
`TrainSettings.stop_when_exact` ends the run there.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from learned_policy.action_tables import action_tables
from learned_policy.agent import DQNConfig, MaskedDQN
from learned_policy.augmentation import augment_batch
from learned_policy.checkpoint import save_checkpoint
from learned_policy.curriculum import Curriculum
from learned_policy.demonstrations import demonstration_transitions
from learned_policy.env import SomaAssemblyEnv
from learned_policy.evaluation import evaluate
from learned_policy.masks import MaskConfig
from learned_policy.networks import numpy_policy
from learned_policy.observation import encode_observation
from learned_policy.policy import PlacementPolicy
from learned_policy.replay import PrioritizedReplay
from learned_policy.reward import RewardConfig

VALIDATION_SEED = 10_000_000
REPLAY_COLUMNS = {
    "occ": np.int64, "rem": np.int64, "cur": np.int64, "action": np.int64, "reward": np.float32,
    "next_occ": np.int64, "next_rem": np.int64, "next_cur": np.int64, "done": bool, "demo": bool,
}


@dataclass
class TrainSettings:
    """What to train and for how long."""

    order: str = "agent"
    seed: int = 0
    minutes: float = 30.0
    max_episodes: int = 10_000_000
    out_dir: Path = Path("runs/dqn")
    config: DQNConfig = field(default_factory=DQNConfig)
    mask: MaskConfig = field(default_factory=MaskConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    validate_every_s: float = 120.0
    validate_episodes: int = 300
    stop_when_exact: bool = False    # agent mode: stop once the greedy move keeps a completion in every state
    command: str = ""


@dataclass
class TrainResult:
    """Summary of a run."""

    episodes: int
    env_steps: int
    updates: int
    wall_s: float
    final_level: int
    best_validation: float
    exact: bool                      # the run stopped because every completable state is covered
    best_path: Path
    last_path: Path
    metrics_path: Path


def train(settings: TrainSettings, progress: bool = True) -> TrainResult:
    """Train from scratch; writes best.pt, last.pt, metrics.csv and summary.json into `out_dir`."""
    torch.set_num_threads(1)
    cfg, out = settings.config, Path(settings.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "validation.csv").write_text(
        "episode,env_steps,updates,wall_s,level,validation_success,by_level,coverage,fatal_states\n")
    rng = np.random.default_rng(settings.seed)
    # The budget includes making the demonstrations.
    start = time.monotonic()
    deadline = start + 60.0 * settings.minutes
    agent = MaskedDQN(cfg, settings.mask, seed=settings.seed)
    replay = PrioritizedReplay(cfg.buffer_size, REPLAY_COLUMNS, alpha=cfg.per_alpha, seed=settings.seed)
    if cfg.demo_episodes > 0:
        demos = demonstration_transitions(settings.order, cfg.demo_episodes, rng, settings.mask, settings.reward,
                                          demonstrator=cfg.demonstrator)
        replay.add(as_demo=True, **demos)
    curriculum = Curriculum(level=1 if cfg.curriculum else 3, threshold=cfg.promote_threshold,
                            window=cfg.promote_window)
    env = SomaAssemblyEnv(order=settings.order, level=curriculum.level, mask=settings.mask,
                          reward=settings.reward)
    bits, pieces = action_tables().bits, action_tables().piece
    next_validation = start + settings.validate_every_s
    best_validation, steps, update_credit, exact = -1.0, 0, 0.0, False
    rows: list[dict] = []
    window: list[bool] = []
    best_path, last_path, metrics_path = out / "best.pt", out / "last.pt", out / "metrics.csv"
    meta = {"seed": settings.seed, "order": settings.order, "command": settings.command}

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=int(60 * settings.minutes), unit="s", desc=f"train {settings.order}")

    def validate_and_save(episode: int) -> float:
        """Greedy validation, last.pt always, best.pt when it is the best so far; returns the score."""
        nonlocal best_validation, next_validation, exact
        now = time.monotonic()
        by_level = _validate(agent, settings)
        coverage = _coverage(agent, settings)
        rate = min([*by_level.values()] + ([coverage.rate] if coverage is not None else []))
        exact = settings.stop_when_exact and coverage is not None and coverage.fatal == 0
        meta_now = {**meta, "episodes": episode, "env_steps": steps, "updates": agent.updates,
                    "wall_s": now - start, "validation_success": rate, "level": curriculum.level}
        save_checkpoint(last_path, agent.online, cfg, settings.mask, settings.order, meta_now)
        if rate >= best_validation:
            best_validation = rate
            save_checkpoint(best_path, agent.online, cfg, settings.mask, settings.order, meta_now)
        with (out / "validation.csv").open("a") as log:
            levels = " ".join(f"L{k}={v:.4f}" for k, v in by_level.items())
            cover = "" if coverage is None else f"{coverage.rate:.5f},{coverage.fatal}"
            log.write(f"{episode},{steps},{agent.updates},{now - start:.1f},{curriculum.level},{rate:.4f},"
                      f"{levels},{cover}\n")
        next_validation = time.monotonic() + settings.validate_every_s
        return rate

    # DQfD's pre-training phase: learn from the demonstrations alone before the first environment step,
    # so exploration starts from the demonstrator's ranking instead of from noise.
    while agent.updates < cfg.pretrain_updates and replay.n_demo and time.monotonic() < deadline and not exact:
        idx, batch, weights = replay.sample(cfg.batch_size, cfg.per_beta_start, demo_only=True)
        if cfg.symmetry_augment:
            batch = augment_batch(batch, rng)
        _loss, td = agent.update(batch, weights)
        replay.update_priorities(idx, td)
        if time.monotonic() >= next_validation:
            validate_and_save(0)
        if bar is not None and agent.updates % 200 == 0:
            bar.n = min(bar.total, int(time.monotonic() - start))
            bar.set_postfix(pretrain=f"{agent.updates}/{cfg.pretrain_updates}", loss=f"{_loss:.3f}", refresh=True)
    if cfg.pretrain_updates > 0 and time.monotonic() >= deadline and not exact:
        validate_and_save(0)  # the budget ended inside pre-training: score what it learned
    episode = 0
    while episode < settings.max_episodes and time.monotonic() < deadline and not exact:
        frac = min(1.0, episode / max(1, cfg.epsilon_decay_episodes))
        epsilon = cfg.epsilon_start + frac * (cfg.epsilon_end - cfg.epsilon_start)
        beta = cfg.per_beta_start + frac * (cfg.per_beta_end - cfg.per_beta_start)
        level = curriculum.level
        if level == curriculum.final_level and level > 1 and rng.random() < cfg.final_mix:
            level = int(rng.integers(1, level))
        _obs, info = env.reset(seed=int(rng.integers(2**31)), options={"level": level})
        done, total, length, losses = not info["action_mask"].any(), 0.0, 0, []
        while not done:
            occ, rem, cur = env.occupancy, env.remaining, env.current
            action = agent.act(encode_observation(occ, rem, cur), info["action_mask"], epsilon, rng)
            _obs, reward, done, _trunc, info = env.step(action)
            valid = not info["invalid"]
            replay.add(occ=[occ], rem=[rem], cur=[cur], action=[action], reward=[reward],
                       next_occ=[occ | int(bits[action]) if valid else occ],
                       next_rem=[rem & ~(1 << int(pieces[action])) if valid else rem],
                       next_cur=[env.current], done=[done], demo=[False])
            total += reward
            length += 1
            steps += 1
            if episode >= cfg.warmup_episodes and len(replay) >= cfg.batch_size:
                update_credit += cfg.updates_per_step
                while update_credit >= 1.0:
                    idx, batch, weights = replay.sample(cfg.batch_size, beta)
                    if cfg.symmetry_augment:
                        batch = augment_batch(batch, rng)
                    loss, td = agent.update(batch, weights)
                    replay.update_priorities(idx, td)
                    losses.append(loss)
                    update_credit -= 1.0
        success = bool(info["success"])
        if level == curriculum.level:
            curriculum.record(success)
        episode += 1
        if cfg.target_update_episodes > 0 and episode % cfg.target_update_episodes == 0:
            agent.sync_target()
        window = (window + [success])[-200:]
        rows.append({"episode": episode, "level": level, "reward": total, "length": length,
                     "success": int(success), "dead_end": int(info["dead_end"]), "epsilon": epsilon,
                     "loss": float(np.mean(losses)) if losses else float("nan"),
                     "env_steps": steps, "wall_s": time.monotonic() - start})
        now = time.monotonic()
        if now >= next_validation or now >= deadline or episode >= settings.max_episodes:
            rows[-1]["validation_success"] = validate_and_save(episode)
        if bar is not None and episode % 50 == 0:
            bar.n = min(bar.total, int(time.monotonic() - start))
            bar.set_postfix(ep=episode, level=curriculum.level, success=f"{np.mean(window):.2f}",
                            loss=f"{rows[-1]['loss']:.3f}", eps=f"{epsilon:.2f}", refresh=True)
    if bar is not None:
        bar.close()
    wall = time.monotonic() - start
    if not best_path.exists():
        save_checkpoint(best_path, agent.online, cfg, settings.mask, settings.order,
                        {**meta, "episodes": episode, "env_steps": steps, "wall_s": wall, "level": curriculum.level})
    _write_metrics(metrics_path, rows)
    result = TrainResult(episode, steps, agent.updates, wall, curriculum.level, best_validation, exact, best_path,
                         last_path, metrics_path)
    (out / "summary.json").write_text(json.dumps(
        {"episodes": episode, "env_steps": steps, "updates": agent.updates, "wall_s": wall,
         "final_level": curriculum.level, "best_validation": best_validation, "exact": exact, "seed": settings.seed,
         "order": settings.order, "config": cfg.to_dict(), "command": settings.command}, indent=2))
    return result


def _validate(agent: MaskedDQN, settings: TrainSettings) -> dict[int, float]:
    """Greedy validation success per level (random mode: level 3 only)."""
    policy = PlacementPolicy(numpy_policy(agent.online), settings.mask, settings.order, {})
    # The unmasked ablation is judged as it acts: greedy over every inside action.
    everything = action_tables().inside

    def decide(occ: int, rem: int, cur: int, legal: np.ndarray) -> int:
        return policy.decide(occ, rem, cur, legal if agent.config.use_mask else everything)

    if settings.order == "random":
        levels = (3,)
    else:  # agent mode: every level must be solved, so a checkpoint is scored by its worst level
        levels = (1, 2, 3)
    return {level: evaluate(decide, settings.order, level, settings.validate_episodes, VALIDATION_SEED,
                            settings.mask).success_rate for level in levels}


def _coverage(agent: MaskedDQN, settings: TrainSettings):
    """Greedy coverage of every completable state (agent mode, vectorisable heads, default-style mask)."""
    from learned_policy.exhaustive import greedy_coverage
    from learned_policy.networks import NumpyPolicy

    m = settings.mask
    if settings.order != "agent" or not agent.config.use_mask or m.graspable or m.completable:
        return None
    policy = numpy_policy(agent.online)
    if not isinstance(policy, NumpyPolicy):
        return None
    return greedy_coverage(policy.q_values, mask=m)


def _write_metrics(path: Path, rows: list[dict]) -> None:
    fields = ["episode", "level", "reward", "length", "success", "dead_end", "epsilon", "loss", "env_steps",
              "wall_s", "validation_success"]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: row.get(k, "") for k in fields})
