"""The paper's ablation with our numbers: each arm trains from scratch for the same wall time and is
evaluated greedily at level 3; mean and worst over seeds, with Wilson intervals per run.

Arms, each adding one thing to the previous: plain DQN without the mask (illegal actions end the episode
with the `invalid` penalty), + legal-action mask, + curriculum, then the head compared (flat -> the
paper's split Q_ori + Q_pos -> our cells head -> the afterstate network); the cells head and the
afterstate network also with exact-planner demonstrations (DQfD; both also with the consistent
agent-mode demonstrator, the cells head also with DQfD's pre-training phase on them, and with pre-training only on
the exhaustive demonstrator's 24,061 states). Arms without demonstrations are the pure-RL results. Every arm but
the exhaustive one uses the gravity-symmetry replay augmentation of FAST_PRESET (its tie-breaks are not symmetric).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.agent import AFTERSTATE_PRESET, FAST_PRESET, DQNConfig
from learned_policy.evaluation import evaluate
from learned_policy.policy import PlacementPolicy
from learned_policy.training import TrainSettings, train

_BASE = replace(FAST_PRESET, demo_episodes=0)
ARMS: dict[str, DQNConfig] = {
    "plain": replace(_BASE, use_mask=False, curriculum=False, head="flat"),
    "mask": replace(_BASE, curriculum=False, head="flat"),
    "mask+curriculum": replace(_BASE, head="flat"),
    "split-head": replace(_BASE, head="split"),
    "cells-head": replace(_BASE, head="cells"),
    "cells+demos": replace(_BASE, head="cells", demo_episodes=2000),
    "cells+consistent-demos": replace(_BASE, head="cells", demo_episodes=2000, demonstrator="consistent"),
    # Session 3's recipe at ablation scale: DQfD pre-training on consistent demonstrations, then RL.
    "cells+consistent-pretrain": replace(_BASE, head="cells", demo_episodes=2000, demonstrator="consistent",
                                         pretrain_updates=2000, batch_size=128, epsilon_start=0.1,
                                         epsilon_decay_episodes=2000),
    # Session 4's recipe: pre-training only, on the exhaustive demonstrations (every completable state once).
    "cells+exhaustive-pretrain": replace(_BASE, head="cells", demo_episodes=1, demonstrator="exhaustive",
                                         pretrain_updates=10**9, batch_size=256, symmetry_augment=False),
    "afterstate": replace(AFTERSTATE_PRESET, demo_episodes=0),
    "afterstate+demos": replace(AFTERSTATE_PRESET, demo_episodes=2000),
    "afterstate+consistent-demos": replace(AFTERSTATE_PRESET, demo_episodes=2000, demonstrator="consistent"),
}
EVAL_SEED = 1


def run_ablation(order: str, arms: list[str], minutes: float, seeds: int, episodes: int, out: Path,
                 progress: bool = True) -> list[dict]:
    """Train and evaluate every arm x seed; print the table and write ablation.json into `out`."""
    rows = []
    for arm in arms:
        config = ARMS[arm]
        rates = []
        for seed in range(seeds):
            run_dir = Path(out) / f"{order}_{arm}_s{seed}"
            result = train(TrainSettings(order=order, seed=seed, minutes=minutes, out_dir=run_dir, config=config,
                                         validate_every_s=max(30.0, 60 * minutes / 4), validate_episodes=200),
                           progress=progress)
            policy = PlacementPolicy.load(result.best_path)
            # The unmasked arm is judged as it acts: greedy over every inside action.
            everything = action_tables().inside

            def decide(occ, rem, cur, legal, policy=policy, masked=config.use_mask, everything=everything):
                return policy.decide(occ, rem, cur, legal if masked else everything)

            rates.append(evaluate(decide, order, 3, episodes, EVAL_SEED).success_rate)
            row = {"arm": arm, "seed": seed, "success": rates[-1], "env_steps": result.env_steps,
                   "updates": result.updates, "episodes": result.episodes, "wall_s": result.wall_s}
            if order == "agent":  # agent mode must also solve L1 and L2
                for level in (1, 2):
                    row[f"success_L{level}"] = evaluate(decide, order, level, episodes, EVAL_SEED).success_rate
            rows.append(row)
        lower = ""
        if order == "agent":
            mine = rows[-seeds:]
            lower = "".join(f"  L{k} mean {100 * np.mean([r[f'success_L{k}'] for r in mine]):5.1f}%" for k in (1, 2))
        print(f"{arm:22s} L3 mean {100 * np.mean(rates):5.1f}%  worst {100 * np.min(rates):5.1f}%{lower}  "
              f"({seeds} seed(s), {minutes:g} min each, {episodes} greedy episodes per level, order={order}, "
              f"{int(np.mean([r['updates'] for r in rows[-seeds:]]))} updates)", flush=True)
    Path(out).mkdir(parents=True, exist_ok=True)
    (Path(out) / "ablation.json").write_text(json.dumps(rows, indent=2))
    return rows
