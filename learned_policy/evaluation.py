"""Greedy evaluation: success with a Wilson 95 % interval, legal-mask sizes per step, dead-end statistics."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from learned_policy.env import SomaAssemblyEnv
from learned_policy.masks import PAPER_MASK, MaskConfig
from world_model.success_rate import wilson_interval

# (occupancy, remaining, current, legal mask) -> action
Decider = Callable[[int, int, int, np.ndarray], int]


@dataclass
class EvalResult:
    """Outcome of `evaluate`: counts, interval, mask sizes, dead ends by pieces left."""

    level: int
    order: str
    episodes: int
    successes: int
    invalid: int
    mean_mask_size: float
    mask_size_by_step: list[float]
    dead_ends: int
    dead_end_pieces_left: dict[int, int] = field(default_factory=dict)
    mean_reward: float = 0.0
    distinct_starts: int = 0           # different (occupancy, remaining) start states
    distinct_episodes: int = 0         # different (start state, arrival order, action sequence) episodes
    starts_by_pieces_left: dict[int, int] = field(default_factory=dict)

    @property
    def success_rate(self) -> float:
        """Fraction of episodes that completed the cube."""
        return self.successes / self.episodes if self.episodes else 0.0

    @property
    def wilson(self) -> tuple[float, float]:
        """Wilson 95 % interval of the success rate."""
        return wilson_interval(self.successes, self.episodes)

    def summary_line(self) -> str:
        """`level <L> greedy success: <x>% (Wilson 95% CI <lo>-<hi>)`."""
        lo, hi = self.wilson
        return (f"level {self.level} greedy success: {100 * self.success_rate:.1f}% "
                f"(Wilson 95% CI {100 * lo:.1f}-{100 * hi:.1f})")


def evaluate(decide: Decider, order: str, level: int, episodes: int, seed: int,
             mask: MaskConfig = PAPER_MASK, progress: bool = False) -> EvalResult:
    """Run `episodes` fresh episodes (seeds seed, seed+1, ...) with a deterministic decider."""
    env = SomaAssemblyEnv(order=order, level=level, mask=mask)
    successes = invalid = dead = 0
    step_sizes: dict[int, list[int]] = {}
    dead_left: Counter[int] = Counter()
    rewards = []
    starts: set[tuple[int, int]] = set()
    played: set[tuple[int, ...]] = set()
    start_left: Counter[int] = Counter()
    iterator = range(episodes)
    if progress:
        from tqdm import tqdm

        iterator = tqdm(iterator, desc=f"eval L{level} {order}", unit="ep")
    for ep in iterator:
        _obs, info = env.reset(seed=seed + ep)
        starts.add((env.occupancy, env.remaining))
        start_left[info["pieces_left"]] += 1
        trace = [env.occupancy, env.remaining]
        done, step, total = not info["action_mask"].any(), 0, 0.0
        if done:
            dead += 1
            dead_left[info["pieces_left"]] += 1
        while not done:
            mask_now = info["action_mask"]
            step_sizes.setdefault(step, []).append(int(mask_now.sum()))
            action = decide(env.occupancy, env.remaining, env.current, mask_now)
            trace += [env.current, action]
            _obs, reward, done, _trunc, info = env.step(action)
            total += reward
            step += 1
        rewards.append(total)
        played.add(tuple(trace))
        successes += info["success"]
        invalid += info["invalid"]
        if info["dead_end"]:
            dead += 1
            dead_left[info["pieces_left"]] += 1
    all_sizes = [s for sizes in step_sizes.values() for s in sizes]
    return EvalResult(
        level=level, order=order, episodes=episodes, successes=int(successes), invalid=int(invalid),
        mean_mask_size=float(np.mean(all_sizes)) if all_sizes else 0.0,
        mask_size_by_step=[float(np.mean(step_sizes[k])) for k in sorted(step_sizes)],
        dead_ends=dead, dead_end_pieces_left=dict(sorted(dead_left.items())),
        mean_reward=float(np.mean(rewards)) if rewards else 0.0,
        distinct_starts=len(starts), distinct_episodes=len(played),
        starts_by_pieces_left=dict(sorted(start_left.items())),
    )


def random_legal_decider(seed: int) -> Decider:
    """The random legal policy (the baseline): uniform over the mask."""
    rng = np.random.default_rng(seed)

    def decide(_occ: int, _rem: int, _cur: int, legal: np.ndarray) -> int:
        options = np.flatnonzero(legal)
        return int(options[rng.integers(len(options))])

    return decide
