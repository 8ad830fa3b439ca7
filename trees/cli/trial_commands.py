"""`soma trial`: randomised trials of a mission in parallel workers, with the paper's tables."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _error(message: str) -> int:
    print(f"soma trial: error: {message}", file=sys.stderr)
    return 2


def cmd_trial(args: argparse.Namespace) -> int:
    """Handler of `soma trial`."""
    if args.trials < 1:
        return _error(f"--trials must be >= 1, got {args.trials}")
    if args.jobs < 1:
        return _error(f"--jobs must be >= 1, got {args.jobs}")
    if not Path(args.mission).is_file():
        return _error(f"{args.mission}: no such mission file")
    from tqdm import tqdm

    from trees.mission import MissionError
    from trees.trial import (
        ABLATIONS,
        TrialSpec,
        append_report,
        format_tables,
        run_trials,
        success_line,
        summarize,
    )
    from trees.wiring import build_run

    try:
        build_run(args.mission, seed=args.seed, overrides={"log_path": None}).backend.close()
    except MissionError as exc:
        return _error(str(exc))
    configs = ["full", *([a for a in ABLATIONS if a != "full"] if args.ablations else [])]
    stats = []
    for name in configs:
        specs = [TrialSpec(args.mission, args.seed + i, dict(ABLATIONS[name]), args.faults)
                 for i in range(args.trials)]
        bar = tqdm(total=len(specs), desc=name, file=sys.stderr, unit="trial")

        def progress(report, bar=bar, name=name) -> None:
            bar.update(1)
            if args.reports:
                append_report(args.reports, name, report)

        reports = run_trials(specs, args.jobs, progress=progress)
        bar.close()
        stats.append(summarize(name, reports))
    print(format_tables(stats))
    print(success_line(stats[0]))
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `trial` to the `soma` parser."""
    trial = subparsers.add_parser(
        "trial", help="run randomised trials of a mission and print the result tables",
        description="Run N independent randomised trials (layout, domain randomisation, optionally one random "
                    "injected fault each) in K worker processes; print success with a Wilson 95% interval, "
                    "robot and wall time, regrasps, TCP travel, the failure taxonomy, and with --ablations "
                    "the exact planner, guard-off and recovery-off variants. The last line is "
                    "'success <k>/<n> (<x>%, Wilson 95% <lo>-<hi>)'.",
    )
    trial.add_argument("--mission", required=True, help="mission YAML, e.g. trees/missions/assemble_cube.yaml")
    trial.add_argument("--trials", type=int, default=20, metavar="N", help="trials per configuration (default 20)")
    trial.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the first trial (default 0)")
    trial.add_argument("--faults", choices=("random",), default=None, help="inject one random fault per trial")
    trial.add_argument("--jobs", type=int, default=1, metavar="K", help="worker processes (default 1)")
    trial.add_argument("--ablations", action="store_true",
                       help="also run exact planner / guard off / recovery off")
    trial.add_argument("--reports", type=Path, default=None, metavar="FILE",
                       help="append one JSON line per finished trial (configuration, seed, outcome, failures, "
                            "remedies) to FILE, as each trial ends, so a crash loses nothing")
    trial.set_defaults(func=cmd_trial)
