"""Randomised trials of a mission in parallel worker processes, and the paper's tables with our numbers.

Each trial is an independent run (its own seed: layout, domain randomisation, optional random fault plan).
Statistics: success with a Wilson 95 % interval (not the paper's Wald interval, see ERRATA), robot time
mean / median / spread, wall time, regrasps per assembly, TCP travel, the failure taxonomy, safety counts.
"""

from __future__ import annotations

import dataclasses
import json
import math
import statistics
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drivers.faults import FAULT_KINDS
from world_model.success_rate import wilson_interval

# Ablations: name -> run-setting overrides.
ABLATIONS: dict[str, dict[str, Any]] = {
    "full": {},
    "exact_planner": {"chooser": "exact"},
    "guard_off": {"guard": False},
    "recovery_off": {"recovery": False},
}
# One random fault per trial: fault kind -> trigger and parameters (drivers.faults plan entries).
RANDOM_FAULTS: tuple[str, ...] = tuple(FAULT_KINDS)  # one random fault of any kind the drivers inject


def random_fault_plan(rng: np.random.Generator) -> list[dict[str, Any]]:
    """One random fault, triggered at a random moment of the assembly (a plan for drivers.faults). Joint-move and
    capture faults count from the first grip: counted from the start, they all fired inside the opening hand-eye
    calibration (12-16 joint moves and captures) and never touched the build; arm faults fire up to 0.8 s into
    their move, so a stop or timeout interrupts a motion."""
    kind = str(rng.choice(RANDOM_FAULTS))
    nth = int(rng.integers(1, 6))
    if kind in ("grasp_slip",):
        when: Any = {"event": "transport", "count": nth, "delay": float(rng.uniform(0.1, 0.6))}
    elif kind == "failed_grasp":
        when = {"event": "grip", "count": nth}
    elif kind in ("camera_blackout", "missed_detection", "swapped_detection", "pose_noise"):
        when = {"event": "capture", "count": nth, "after": "grip"}
    elif kind == "knocked_piece":
        when = float(rng.uniform(3.0, 40.0))
    else:
        when = {"event": "move_joint", "count": int(rng.integers(2, 12)), "after": "grip",
                "delay": float(rng.uniform(0.0, 0.8))}
    params: dict[str, Any] = {}
    if kind == "arm_timeout":
        params = {"duration": 3.0}
    if kind == "operator_stop":
        params = {"duration": 4.0}
    return [{"when": when, "fault": kind, "params": params}]


@dataclass(frozen=True)
class TrialSpec:
    """One trial to run in a worker."""

    mission: str
    seed: int
    overrides: dict[str, Any]
    faults: str | None  # None or "random"


def run_trial(spec: TrialSpec) -> Any:
    """Run one trial (in a worker process) and return its RunReport; a crash becomes a failed report."""
    from trees.wiring import RunReport, run_mission_file

    overrides = dict(spec.overrides, log_path=None)
    if spec.faults == "random":
        overrides["faults"] = random_fault_plan(np.random.default_rng([spec.seed, 4242]))
    try:
        return run_mission_file(spec.mission, seed=spec.seed, overrides=overrides)
    except Exception as exc:  # noqa: BLE001 - one broken trial must not end the whole evaluation
        return RunReport(spec.mission, spec.seed, False, "ERROR", f"error: {type(exc).__name__}: {exc}", 0, 7, 0,
                         0.0, 0.0, 0, 0.0, {}, {"execution/driver_error": 1}, [], [], 0, 0, 0, None)


def run_trials(specs: Sequence[TrialSpec], jobs: int = 1, progress: Callable[[Any], None] | None = None) -> list:
    """Run every trial, `jobs` at a time in worker processes; reports in the order of `specs`."""
    if jobs <= 1:
        out = []
        for spec in specs:
            out.append(run_trial(spec))
            if progress:
                progress(out[-1])
        return out
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(run_trial, s) for s in specs]
        out = []
        for future in futures:
            out.append(future.result())
            if progress:
                progress(out[-1])
        return out


def append_report(path: Path, configuration: str, report: Any) -> None:
    """Append one trial's RunReport as a JSON line (with its configuration name) to `path`."""
    record = {"configuration": configuration, **dataclasses.asdict(report)}
    with open(path, "a", encoding="utf-8") as out:
        out.write(json.dumps(record, default=str) + "\n")


@dataclass(frozen=True)
class TrialStats:
    """The numbers of one configuration over its trials."""

    name: str
    n: int
    successes: int
    wilson: tuple[float, float]
    robot_time_mean: float
    robot_time_median: float
    robot_time_std: float
    wall_time_median: float
    regrasps_per_assembly: float
    trajectory_length_mean: float
    pieces_placed_mean: float
    failures: dict[str, int]
    failure_kinds: dict[str, int]
    collisions: int
    joint_limit_violations: int
    lost_pieces: int
    errors: int
    verified_successes: int = 0  # successes whose every piece the simulator confirms within tolerance
    by_fault: dict[str, tuple[int, int]] = dataclasses.field(default_factory=dict)  # injected fault -> (trials, successes)


NO_FAULT_FIRED = "(none fired)"


def fault_key(report: Any) -> str:
    """The fault kinds a trial's plan injected, joined (the random plan has one), or NO_FAULT_FIRED."""
    return "+".join(report.faults) if report.faults else NO_FAULT_FIRED


def by_fault(reports: Sequence[Any]) -> dict[str, tuple[int, int]]:
    """Injected fault kind -> (trials, successes) over the reports that had a fault plan."""
    out: dict[str, tuple[int, int]] = {}
    for r in reports:
        n, k = out.get(fault_key(r), (0, 0))
        out[fault_key(r)] = (n + 1, k + int(r.success))
    return dict(sorted(out.items()))


def summarize(name: str, reports: Sequence[Any]) -> TrialStats:
    """Statistics of one configuration's reports (robot time over successful assemblies)."""
    n = len(reports)
    ok = [r for r in reports if r.success]
    times = [r.robot_time for r in ok] or [math.nan]
    failures: Counter = Counter()
    kinds: Counter = Counter()
    for r in reports:
        failures.update({k: v for k, v in r.failures.items() if v})
        kinds.update(r.failure_kinds)
    return TrialStats(
        name=name, n=n, successes=len(ok), wilson=wilson_interval(len(ok), n),
        robot_time_mean=statistics.fmean(times), robot_time_median=statistics.median(times),
        robot_time_std=statistics.pstdev(times) if len(times) > 1 else 0.0,
        wall_time_median=statistics.median([r.wall_time for r in reports]) if reports else math.nan,
        regrasps_per_assembly=statistics.fmean([r.regrasps for r in ok]) if ok else math.nan,
        trajectory_length_mean=statistics.fmean([r.trajectory_length for r in reports]) if reports else math.nan,
        pieces_placed_mean=statistics.fmean([r.pieces_placed for r in reports]) if reports else math.nan,
        failures=dict(failures), failure_kinds=dict(kinds),
        collisions=sum(r.collisions for r in reports),
        joint_limit_violations=sum(r.joint_limit_violations for r in reports),
        lost_pieces=sum(r.lost_pieces for r in reports),
        errors=sum(1 for r in reports if r.status == "ERROR"),
        verified_successes=sum(1 for r in ok if r.verified_placed == r.pieces_total),
        by_fault=by_fault(reports) if any(r.faults for r in reports) else {},
    )


def format_tables(stats: Sequence[TrialStats]) -> str:
    """The results table, the ablation table and the failure taxonomy, as text."""
    lines = ["Results (success with Wilson 95% interval; robot time over successful assemblies)", ""]
    head = (f"{'configuration':15s} {'success':>9s} {'rate':>7s} {'Wilson 95%':>13s} {'robot min (mean/med/sd)':>24s} "
            f"{'wall s med':>10s} {'regrasps':>8s} {'TCP m':>6s} {'placed':>6s} {'coll':>4s} {'limit':>5s} {'lost':>4s}")
    lines.append(head)
    lines.append("-" * len(head))
    for s in stats:
        lo, hi = s.wilson
        lines.append(
            f"{s.name:15s} {s.successes:>4d}/{s.n:<4d} {100 * s.successes / max(s.n, 1):6.1f}% "
            f"{100 * lo:5.1f}-{100 * hi:5.1f}% "
            f"{s.robot_time_mean / 60:7.2f}/{s.robot_time_median / 60:5.2f}/{s.robot_time_std / 60:5.2f}      "
            f"{s.wall_time_median:10.1f} {s.regrasps_per_assembly:8.2f} {s.trajectory_length_mean:6.2f} "
            f"{s.pieces_placed_mean:6.2f} {s.collisions:4d} {s.joint_limit_violations:5d} {s.lost_pieces:4d}")
    lines.append("")
    for s in stats:
        lines.append(f"{s.name}: {s.verified_successes}/{s.successes} successes verified against the simulator "
                     f"(every cube within 6 mm of its cell)")
    for s in stats:
        if not s.by_fault:
            continue
        lines += ["", f"{s.name}: recovery per injected fault (trials, successes)", ""]
        lines.append(f"  {'fault':20s} {'trials':>6s} {'ok':>4s} {'failed':>6s}")
        for kind, (n, k) in s.by_fault.items():
            lines.append(f"  {kind:20s} {n:6d} {k:4d} {n - k:6d}")
    lines += ["", "Failure taxonomy (all failures, recovered or not)", ""]
    for s in stats:
        total = sum(s.failure_kinds.values())
        lines.append(f"{s.name}: {total} failures" + (f", {s.errors} trial errors" if s.errors else ""))
        for kind, count in sorted(s.failure_kinds.items(), key=lambda kv: -kv[1]):
            lines.append(f"  {kind:32s} {count:5d}  {100 * count / max(total, 1):5.1f}%")
    return "\n".join(lines)


def success_line(stats: TrialStats) -> str:
    """`success <k>/<n> (<x>%, Wilson 95% <lo>-<hi>)`."""
    lo, hi = stats.wilson
    return (f"success {stats.successes}/{stats.n} ({100 * stats.successes / max(stats.n, 1):.1f}%, "
            f"Wilson 95% {100 * lo:.1f}-{100 * hi:.1f})")
