"""`soma train`, `soma eval`, `soma ablation` and `soma limit`: the learned placement policy's commands.

Heavy imports (torch, the env) stay inside the handlers so `soma --help` answers at once.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the policy commands to the `soma` parser."""
    train = subparsers.add_parser(
        "train", help="train the masked DQN placement policy from scratch",
        description="Train the legal-action masked double DQN on the assembly environment. Writes best.pt, "
                    "last.pt, metrics.csv, summary.json and training_*.png into --out.")
    train.add_argument("--order", choices=("agent", "random"), default="agent",
                       help="agent: the policy also picks the next piece; random: pieces arrive in random order")
    train.add_argument("--seed", type=int, default=0, help="seed of the whole run (default 0)")
    train.add_argument("--minutes", type=float, default=30.0, help="wall-clock budget in minutes (default 30)")
    train.add_argument("--episodes", type=int, default=10_000_000, help="stop after this many episodes")
    train.add_argument("--preset", choices=("fast", "afterstate", "paper"), default="fast",
                       help="hyperparameter preset: ours (fast: cells head, the default), the afterstate "
                            "network (afterstate), or the paper's table (paper)")
    train.add_argument("--head", choices=("flat", "split", "cells", "afterstate"),
                       help="Q head (default: the preset's); afterstate scores each legal (state, placement) "
                            "pair with one MLP")
    train.add_argument("--hidden", default=None,
                       help="hidden layer widths, comma-separated (e.g. 256,128; default: the preset's)")
    train.add_argument("--dueling", choices=("on", "off"), help="dueling value stream (default: the preset's)")
    train.add_argument("--demos", type=int, default=None, help="exact-planner demonstration episodes (DQfD)")
    train.add_argument("--demonstrator", choices=("random", "consistent", "exhaustive"), default=None,
                       help="agent mode: random solutions in random orders, the exact planner's one move per "
                            "state (consistent) from random partial builds, or that move in every completable "
                            "state once (exhaustive, 24,061 transitions; --demos only needs to be > 0) "
                            "(default: random)")
    train.add_argument("--symmetry", choices=("on", "off"), default=None,
                       help="gravity-symmetry augmentation of replay batches (default: the preset's; off for the "
                            "exhaustive demonstrator, whose tie-breaks are not symmetric)")
    train.add_argument("--stop-when-exact", action="store_true",
                       help="agent mode: stop at the first validation where the greedy move keeps a completion in "
                            "every completable state (proves 100%% at every level)")
    train.add_argument("--demo-loss-weight", type=float, default=None,
                       help="weight of the DQfD large-margin loss on demonstrations (0: demonstrations are "
                            "replayed transitions only; default: the preset's)")
    train.add_argument("--pretrain-updates", type=int, default=None,
                       help="DQfD pre-training: gradient updates on demonstration batches only before the first "
                            "environment step (default 0)")
    train.add_argument("--batch-size", type=int, default=None, help="replay batch size (default: the preset's)")
    train.add_argument("--epsilon-start", type=float, default=None,
                       help="exploration rate at the first episode (default: the preset's)")
    train.add_argument("--buffer", type=int, default=None, help="replay capacity (default: the preset's)")
    train.add_argument("--no-curriculum", action="store_true", help="train on level 3 only")
    train.add_argument("--no-mask", action="store_true",
                       help="ablation: ignore the legal mask; illegal actions end the episode with a penalty")
    train.add_argument("--promote-at", type=float, default=None,
                       help="rolling success (over 200 episodes) that promotes to the next level (default 0.9)")
    train.add_argument("--epsilon-episodes", type=int, default=None, help="episodes of epsilon decay")
    train.add_argument("--final-mix", type=float, default=None,
                       help="at level 3, chance an episode starts at a lower level (default: the preset's)")
    train.add_argument("--validate-every", type=float, default=120.0, help="seconds between greedy validations")
    train.add_argument("--validate-episodes", type=int, default=300,
                       help="greedy validation episodes (per level in agent mode; default 300)")
    train.add_argument("--out", type=Path, default=None, help="output folder (default runs/dqn_<order>_s<seed>)")
    train.add_argument("--ship", action="store_true",
                       help="copy best.pt to learned_policy/checkpoints/dqn_<order>.pt when done")
    train.set_defaults(func=_train)

    ev = subparsers.add_parser(
        "eval", help="greedy evaluation of a policy with a Wilson 95%% interval",
        description="Play fresh episodes greedily and report success (Wilson 95% CI), mean legal-mask size per "
                    "step, dead ends and how many episodes were distinct. Level 1/2: a random solution with the "
                    "last 2/3 pieces of a random executable build order removed; level 3: the empty cube "
                    "(order random), or in agent mode the empty cube or an executable partial build with 1-3 "
                    "pieces placed, a quarter each. Last line: "
                    "'level <L> greedy success: <x>% (Wilson 95% CI <lo>-<hi>)'.")
    ev.add_argument("--policy", type=Path, default=None,
                    help="checkpoint (default: the shipped one for --order); 'random' for the random legal policy")
    ev.add_argument("--level", type=int, choices=(1, 2, 3), default=3, help="curriculum level (default 3)")
    ev.add_argument("--episodes", type=int, default=1000, help="number of episodes (default 1000)")
    ev.add_argument("--order", choices=("agent", "random"), default="agent", help="order mode (default agent)")
    ev.add_argument("--seed", type=int, default=1, help="first episode seed (default 1)")
    ev.set_defaults(func=_eval)

    ab = subparsers.add_parser(
        "ablation", help="regenerate the paper's ablation with our numbers",
        description="Train each arm (no mask, + mask, + curriculum, flat vs split vs cells head, with/without "
                    "demonstrations) for the same budget and evaluate greedily; prints a table.")
    ab.add_argument("--order", choices=("agent", "random"), default="random")
    ab.add_argument("--minutes", type=float, default=5.0, help="training minutes per arm and seed")
    ab.add_argument("--seeds", type=int, default=1, help="seeds per arm (mean and worst are reported)")
    ab.add_argument("--episodes", type=int, default=1000, help="evaluation episodes per run")
    ab.add_argument("--arms", default="", help="comma-separated subset of arm names (default: all)")
    ab.add_argument("--out", type=Path, default=Path("runs/ablation"))
    ab.set_defaults(func=_ablation)

    lim = subparsers.add_parser(
        "limit", help="exact optimum of the random-order mode (expectimax, cached)",
        description="Compute the best possible success rate when pieces arrive in random order, by exact "
                    "expectimax over (occupancy, remaining pieces) under the default mask.")
    lim.add_argument("--cache", type=Path, default=None, help="cache file (default: learned_policy/cache/)")
    lim.set_defaults(func=_limit)


def _fail(message: str) -> int:
    print(f"soma: {message}", file=sys.stderr)
    return 2



# Numeric `soma train` options: (argument, DQNConfig field, valid, what is expected), all checked the same way.
NUMERIC_OVERRIDES: tuple[tuple[str, str, Callable[[float], bool], str], ...] = (
    ("demos", "demo_episodes", lambda v: v >= 0, ">= 0"),
    ("demo_loss_weight", "demo_loss_weight", lambda v: v >= 0, ">= 0"),
    ("pretrain_updates", "pretrain_updates", lambda v: v >= 0, ">= 0"),
    ("batch_size", "batch_size", lambda v: v >= 1, ">= 1"),
    ("epsilon_start", "epsilon_start", lambda v: 0 <= v <= 1, "in [0, 1]"),
    ("buffer", "buffer_size", lambda v: v >= 1000, ">= 1000"),
    ("promote_at", "promote_threshold", lambda v: 0 < v <= 1, "in (0, 1]"),
)

def _train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from learned_policy.agent import PRESETS
    from learned_policy.plots import plot_training
    from learned_policy.training import TrainSettings, train

    if args.minutes <= 0:
        return _fail(f"--minutes must be > 0, got {args.minutes}")
    if args.validate_episodes <= 0:
        return _fail(f"--validate-episodes must be > 0, got {args.validate_episodes}")
    cfg = PRESETS[args.preset]
    changes: dict = {}
    if args.head:
        changes["head"] = args.head
    if args.dueling:
        changes["dueling"] = args.dueling == "on"
    if args.hidden is not None:
        try:
            widths = tuple(int(w) for w in args.hidden.split(","))
        except ValueError:
            widths = ()
        if not widths or min(widths) < 1:
            return _fail(f"--hidden must be positive integers separated by commas, got {args.hidden!r}")
        changes["hidden"] = widths
    for option, field, valid, expected in NUMERIC_OVERRIDES:
        value = getattr(args, option)
        if value is None:
            continue
        if not valid(value):
            return _fail(f"--{option.replace('_', '-')} must be {expected}, got {value}")
        changes[field] = value
    if args.demonstrator is not None:
        changes["demonstrator"] = args.demonstrator
    if args.symmetry is not None:
        changes["symmetry_augment"] = args.symmetry == "on"
    if args.no_curriculum:
        changes["curriculum"] = False
    if args.no_mask:
        changes["use_mask"] = False
    if args.epsilon_episodes is not None:
        changes["epsilon_decay_episodes"] = args.epsilon_episodes
    if args.final_mix is not None:
        changes["final_mix"] = args.final_mix
    cfg = replace(cfg, **changes)
    out = args.out or Path(f"runs/dqn_{args.order}_s{args.seed}")
    command = "soma " + " ".join(sys.argv[1:]) if sys.argv and sys.argv[0].endswith("soma") else ""
    settings = TrainSettings(order=args.order, seed=args.seed, minutes=args.minutes, max_episodes=args.episodes,
                             out_dir=out, config=cfg, validate_every_s=args.validate_every,
                             validate_episodes=args.validate_episodes, stop_when_exact=args.stop_when_exact,
                             command=command)
    result = train(settings)
    plot_training(result.metrics_path, out)
    print(f"episodes {result.episodes}, env steps {result.env_steps}, updates {result.updates}, "
          f"wall {result.wall_s / 60:.1f} min, final level {result.final_level}, "
          f"best validation {100 * result.best_validation:.1f}%"
          + (" (stopped: greedy move completable in every state)" if result.exact else ""))
    print(f"checkpoints: {result.best_path} {result.last_path}; metrics: {result.metrics_path}")
    if args.ship:
        import shutil

        from learned_policy.checkpoint import shipped_checkpoint

        target = shipped_checkpoint(args.order)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(result.best_path, target)
        print(f"shipped {target}")
    return 0


def _eval(args: argparse.Namespace) -> int:
    from learned_policy.checkpoint import CheckpointError
    from learned_policy.evaluation import evaluate, random_legal_decider
    from learned_policy.policy import PlacementPolicy

    if args.episodes <= 0:
        return _fail(f"--episodes must be > 0, got {args.episodes}")
    policy = None
    if args.policy is not None and str(args.policy) == "random":
        decide, label = random_legal_decider(args.seed), "random legal policy"
    else:
        try:
            policy = PlacementPolicy.load(args.policy, order=args.order)
        except CheckpointError as exc:
            return _fail(str(exc))
        if policy.order != args.order:
            print(f"note: checkpoint was trained with order={policy.order}, evaluating with order={args.order}")
        decide, label = policy.decide, str(args.policy or f"shipped checkpoint ({args.order})")
    result = evaluate(decide, args.order, args.level, args.episodes, args.seed, progress=True)
    print(f"policy: {label}; order {args.order}; level {args.level}; {args.episodes} episodes from seed {args.seed}")
    print(_episode_description(args.order, args.level))
    starts = ", ".join(f"{k} pieces to place: {v}" for k, v in result.starts_by_pieces_left.items())
    print(f"distinct start states: {result.distinct_starts}; distinct episodes: {result.distinct_episodes} "
          f"of {result.episodes} ({starts})")
    print(f"mean legal-mask size per step: {result.mean_mask_size:.1f} "
          f"(by step: {', '.join(f'{s:.1f}' for s in result.mask_size_by_step)})")
    left = ", ".join(f"{k} pieces left: {v}" for k, v in result.dead_end_pieces_left.items()) or "none"
    print(f"dead ends: {result.dead_ends} ({left}); invalid actions: {result.invalid}; "
          f"mean reward {result.mean_reward:.1f}")
    if args.order == "agent" and policy is not None:
        _print_coverage(policy)
    print(result.summary_line())
    return 0


def _print_coverage(policy) -> None:
    """Agent mode: the greedy move checked in every completable executable state (exact, ~1 s)."""
    from learned_policy.exhaustive import greedy_coverage
    from learned_policy.networks import NumpyPolicy

    if not isinstance(policy.network, NumpyPolicy) or policy.mask.graspable or policy.mask.completable:
        return
    report = greedy_coverage(policy.network.q_values, mask=policy.mask)
    by_left = ", ".join(f"{k} left: {v}" for k, v in report.fatal_by_pieces_left.items() if v) or "none"
    print(f"exact coverage: the greedy move keeps a completion in {report.states - report.fatal} of "
          f"{report.states} completable states ({100 * report.rate:.2f}%; fatal: {by_left})"
          + (" -> 100% at every agent-mode level" if report.fatal == 0 else ""))


def _episode_description(order: str, level: int) -> str:
    """How this level's episodes start, in one line (README: curriculum)."""
    if level in (1, 2):
        return (f"episodes: a random one of the 11,520 solutions built in a random executable order, the last "
                f"{level + 1} pieces removed")
    if order == "agent":
        return ("episodes: a quarter start from the empty cube, the rest from an executable partial build "
                "(random solution, random executable order) with 1-3 pieces in place, as the robot resumes "
                "after Recover or a restart")
    return "episodes: the empty cube, pieces arriving in uniformly random order"


def _ablation(args: argparse.Namespace) -> int:
    from learned_policy.ablation import ARMS, run_ablation

    arms = [a for a in args.arms.split(",") if a] or list(ARMS)
    unknown = [a for a in arms if a not in ARMS]
    if unknown:
        return _fail(f"unknown ablation arm(s) {', '.join(unknown)}; expected some of {', '.join(ARMS)}")
    run_ablation(args.order, arms, args.minutes, args.seeds, args.episodes, args.out)
    return 0


def _limit(args: argparse.Namespace) -> int:
    from learned_policy.expectimax import random_order_limit

    value, states = random_order_limit(cache=args.cache, progress=True)
    print(f"random-order optimum: {100 * value:.2f}% of episodes ({states} states)")
    return 0
