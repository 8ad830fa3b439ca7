"""Benchmark: our masked DQN vs sb3-contrib MaskablePPO at equal wall time, plus the random legal policy,
the exact random-order optimum, and the decision latency (forward + mask, batch 1).

Usage: .venv/bin/python benchmarks/policy.py --order random --minutes 10 --episodes 1000 [--side-by-side]
With --side-by-side the two agents train at the same time (our DQN in a second process, one thread each),
so the whole run takes --minutes of wall time instead of twice that; both get the same wall time.
Prints a table; the last line is
`dqn <x>% vs maskable-ppo <y>% (ratio <r>) at <m> min, order=<order>, level 3`.
`--latency-of CHECKPOINT` only measures that checkpoint's batch-1 decision latency (no training).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch


def _train_dqn(order: str, minutes: float, seed: int, out: Path, demos: int):
    from dataclasses import replace

    from learned_policy.agent import AFTERSTATE_PRESET, FAST_PRESET
    from learned_policy.policy import PlacementPolicy
    from learned_policy.training import TrainSettings, train

    cfg = replace(AFTERSTATE_PRESET if order == "agent" else FAST_PRESET, demo_episodes=demos)
    result = train(TrainSettings(order=order, seed=seed, minutes=minutes, out_dir=out / f"dqn_{order}_s{seed}",
                                 config=cfg, validate_every_s=max(30.0, 15 * minutes)), progress=False)
    policy = PlacementPolicy.load(result.best_path)
    return policy, result.env_steps


def _train_dqn_job(order: str, minutes: float, seed: int, out: Path, demos: int) -> tuple[str, int]:
    """`_train_dqn` for a worker process: returns (checkpoint path, env steps)."""
    torch.set_num_threads(1)
    policy, steps = _train_dqn(order, minutes, seed, out, demos)
    return str(out / f"dqn_{order}_s{seed}" / "best.pt"), steps


def _train_ppo(order: str, minutes: float, seed: int):
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.callbacks import BaseCallback

    from learned_policy.env import SomaAssemblyEnv

    class WallClock(BaseCallback):
        def __init__(self, seconds: float) -> None:
            super().__init__()
            self.deadline = time.monotonic() + seconds

        def _on_step(self) -> bool:
            return time.monotonic() < self.deadline

    env = SomaAssemblyEnv(order=order)
    model = MaskablePPO("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    model.learn(total_timesteps=10**9, callback=WallClock(60 * minutes))
    return model, model.num_timesteps


def _ppo_decider(model):
    from learned_policy.observation import encode_observation

    def decide(occ: int, rem: int, cur: int, legal: np.ndarray) -> int:
        action, _ = model.predict(encode_observation(occ, rem, cur), action_masks=legal, deterministic=True)
        return int(action)

    return decide


def _latency_us(decide, repeats: int = 2000) -> float:
    """Median seconds (in us) of decide(occ, rem) over states of random legal play."""
    from learned_policy.action_tables import action_tables
    from learned_policy.masks import legal_mask

    t = action_tables()

    rng = np.random.default_rng(0)
    states = []
    occ, rem = 0, 127
    for _ in range(repeats):
        legal = np.flatnonzero(legal_mask(occ, rem, -1))
        if len(legal) == 0 or rem == 0:
            occ, rem = 0, 127
            continue
        states.append((occ, rem))
        a = int(legal[rng.integers(len(legal))])
        occ |= int(t.bits[a])
        rem &= ~(1 << int(t.piece[a]))
    times = []
    for occ, rem in states:
        t0 = time.perf_counter()
        decide(occ, rem)
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def _print_latency(checkpoint: Path, order: str) -> None:
    """Median batch-1 decision latency of a checkpoint, and of the mask alone."""
    from learned_policy.masks import legal_mask
    from learned_policy.policy import PlacementPolicy

    policy = PlacementPolicy.load(checkpoint, order)

    def first_piece(rem: int) -> int:
        return -1 if order == "agent" else (rem & -rem).bit_length() - 1

    ours_us = _latency_us(lambda o, r: policy.decide(o, r, first_piece(r)))
    mask_us = _latency_us(lambda o, r: legal_mask(o, r, first_piece(r)))
    print(f"{checkpoint}: decision latency (median, batch 1) forward+mask {ours_us:.1f} us (mask alone {mask_us:.1f} us)")


def main() -> None:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--order", choices=("random", "agent"), default="random")
    parser.add_argument("--minutes", type=float, default=10.0, help="training wall time per agent")
    parser.add_argument("--episodes", type=int, default=1000, help="greedy evaluation episodes")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--demos", type=int, default=2000, help="planner demonstrations for our DQN (0 = pure RL)")
    parser.add_argument("--out", type=Path, default=Path("runs/bench_policy"))
    parser.add_argument("--side-by-side", action="store_true",
                        help="train both agents at the same time (DQN in a second process)")
    parser.add_argument("--latency-of", type=Path, default=None, metavar="CHECKPOINT",
                        help="only measure a checkpoint's decision latency (forward + mask, batch 1) and exit")
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.latency_of is not None:
        _print_latency(args.latency_of, args.order)
        return

    from learned_policy.evaluation import evaluate, random_legal_decider, wilson_interval
    from learned_policy.expectimax import random_order_limit
    from learned_policy.masks import legal_mask

    optimum = random_order_limit()[0] if args.order == "random" else 1.0
    rows = []
    for seed in range(args.seeds):
        if args.side_by_side:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            from learned_policy.policy import PlacementPolicy

            with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
                job = pool.submit(_train_dqn_job, args.order, args.minutes, seed, args.out, args.demos)
                model, ppo_steps = _train_ppo(args.order, args.minutes, seed)
                path, dqn_steps = job.result()
            policy = PlacementPolicy.load(path)
        else:
            policy, dqn_steps = _train_dqn(args.order, args.minutes, seed, args.out, args.demos)
            model, ppo_steps = _train_ppo(args.order, args.minutes, seed)
        dqn = evaluate(policy.decide, args.order, 3, args.episodes, seed=1)
        ppo = evaluate(_ppo_decider(model), args.order, 3, args.episodes, seed=1)
        rows.append((seed, dqn.successes, dqn_steps, ppo.successes, ppo_steps))
    rnd = evaluate(random_legal_decider(0), args.order, 3, 10_000, seed=1)

    n = args.episodes
    mode = "side by side" if args.side_by_side else "one after the other"
    print(f"order={args.order}, level 3, {args.minutes:g} min training each ({mode}), {n} greedy episodes, "
          f"optimum {100 * optimum:.1f}%")
    print(f"{'agent':14s} {'seed':>4s} {'success %':>10s} {'Wilson 95% CI':>16s} {'% of optimum':>13s} {'env steps':>10s}")
    for seed, ds, dsteps, ps, psteps in rows:
        for name, s, steps in (("masked-dqn", ds, dsteps), ("maskable-ppo", ps, psteps)):
            lo, hi = wilson_interval(s, n)
            print(f"{name:14s} {seed:4d} {100 * s / n:10.1f} {100 * lo:7.1f}-{100 * hi:<7.1f} "
                  f"{100 * s / n / optimum:13.1f} {steps:10d}")
    lo, hi = wilson_interval(rnd.successes, rnd.episodes)
    print(f"{'random-legal':14s} {'-':>4s} {100 * rnd.success_rate:10.2f} {100 * lo:7.2f}-{100 * hi:<7.2f} "
          f"{100 * rnd.success_rate / optimum:13.2f} {'-':>10s}   ({rnd.successes} of {rnd.episodes})")

    def first_piece(rem: int) -> int:
        return -1 if args.order == "agent" else (rem & -rem).bit_length() - 1

    ours_us = _latency_us(lambda o, r: policy.decide(o, r, first_piece(r)))
    mask_us = _latency_us(lambda o, r: legal_mask(o, r, -1))
    ppo_decide = _ppo_decider(model)
    ppo_us = _latency_us(lambda o, r: ppo_decide(o, r, first_piece(r), legal_mask(o, r, first_piece(r))),
                         repeats=500)
    print(f"decision latency (median, batch 1): dqn forward+mask {ours_us:.1f} us (mask alone {mask_us:.1f} us); "
          f"maskable-ppo predict+mask {ppo_us:.1f} us")
    dqn_mean = float(np.mean([r[1] for r in rows])) / n
    ppo_mean = float(np.mean([r[3] for r in rows])) / n
    ratio = dqn_mean / ppo_mean if ppo_mean > 0 else float("inf")
    print(f"dqn {100 * dqn_mean:.1f}% vs maskable-ppo {100 * ppo_mean:.1f}% (ratio {ratio:.2f}) "
          f"at {args.minutes:g} min, order={args.order}, level 3")


if __name__ == "__main__":
    main()
