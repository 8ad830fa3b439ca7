"""Run-log benchmark: the logging overhead on the representative run's wall time, bytes per minute of run, and
`soma logs info` / `tree --at` times on a 10-minute log.

The representative run is `make run`: `soma run trees/missions/assemble_cube.yaml`, seed 7, in simulation
(about 77 s of robot time in ~10 s of wall time, so the logger's per-message cost weighs ~7x more than on the
real-time cell). The same run is repeated without a log, with the mission's `log:` section (as shipped: no
camera frames) and with every rate at the logger's defaults (camera frames at 1 Hz when the skills capture),
interleaved in one process (one warm-up run first). Two measures of the cost:

- the logger's own CPU time: the thread CPU time spent in every entry point of the logger and of the run's
  log feed (outermost calls only; the background flush thread counted too), plus the logging modules' import
  time (measured in a fresh interpreter that already holds the run's modules: a run without a log never
  imports them), as a share of the run's CPU time without a log. This is the overhead figure: on a shared
  machine it moves little with the load.
- the paired wall-time difference (each logged run minus the mean of its neighbouring runs without a log),
  median over the repetitions, as a cross-check that nothing outside those calls costs time; it is only as
  precise as the machine is quiet.

A second table keeps the real-time-paced figure: the scripted run of logs.sample_run (joint states 50 Hz, /tf
20 Hz, camera 1 Hz with depth every 5 s, map 0.2 Hz), the logger's CPU time per second of run time.

Last line: `overhead <x>%; <m> MB/min; info <s> s` with the make-run overhead at default rates, its bytes per
minute of robot time, and `info` on the 10-minute log.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

MISSION = REPO / "trees" / "missions" / "assemble_cube.yaml"
SEED = 7
IMPORT_PROBE = ("import time, trees.wiring, skills.nodes, drivers.sim, trees.runner; t = time.perf_counter(); "
                "import logs.writer; print(time.perf_counter() - t)")


@dataclass(frozen=True, slots=True)
class Pass:
    """One execution of the representative run: wall and CPU seconds of `execute`, robot seconds, log bytes,
    and the logger's own CPU seconds."""

    wall: float
    cpu: float
    robot_time: float
    log_bytes: int
    logger_cpu: float


class LoggerClock:
    """Accumulates the thread CPU time spent in the logger's and the feed's entry points (outermost calls only,
    per thread), by wrapping those methods on their classes."""

    def __init__(self) -> None:
        import threading

        self.seconds = 0.0
        self._depth = threading.local()
        self._lock = threading.Lock()

    def install(self) -> None:
        from logs.writer import RunLogger
        from trees.run_log import RunLogFeed

        for cls, names in ((RunLogger, ("__init__", "__exit__", "on_status_change", "on_tick", "log_tree",
                                        "log_world", "log_placement", "log_grasp_plan", "on_fault", "on_failure",
                                        "log_joint_state", "log_transforms", "log_robot_description",
                                        "log_camera", "log_map", "log_console", "capture_logging", "finish",
                                        "_flush_loop")),
                           (RunLogFeed, ("start", "feed", "on_tick"))):
            for name in names:
                setattr(cls, name, self._wrap(getattr(cls, name)))

    def _wrap(self, fn: Callable) -> Callable:
        import functools

        @functools.wraps(fn)
        def timed(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
            depth = getattr(self._depth, "n", 0)
            if depth:
                return fn(*args, **kwargs)
            self._depth.n = 1
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent = time.thread_time() - t0
                self._depth.n = 0
                with self._lock:
                    self.seconds += spent

        return timed


CLOCK = LoggerClock()


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def make_run_pass(log_path: Path | None, log_config: dict | None) -> Pass:
    """Build and execute the representative run; `log_path` None runs it without a log."""
    from trees.wiring import build_run, execute

    overrides: dict = {"log_path": str(log_path) if log_path else None}
    if log_config is not None:
        overrides["log_config"] = log_config
    run = build_run(MISSION, seed=SEED, overrides=overrides)
    CLOCK.seconds = 0.0
    cpu0, wall0 = time.process_time(), time.perf_counter()
    report = execute(run)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    time.sleep(0.05)  # the flush thread ends within its period after finish(); let it add its time
    size = log_path.stat().st_size if log_path else 0
    return Pass(wall, cpu, report.robot_time, size, CLOCK.seconds)


def import_seconds(repeats: int) -> float:
    """Median seconds to import the logging modules in a fresh interpreter that holds the run's modules."""
    out = [float(subprocess.run([sys.executable, "-c", IMPORT_PROBE], check=True, capture_output=True, text=True,
                                cwd=REPO).stdout.strip().splitlines()[-1]) for _ in range(repeats)]
    return statistics.median(out)


def paired_extra(runs: list[tuple[str, Pass]], variant: str, attr: str) -> float:
    """Median over the variant's runs of its time minus the mean of the nearest runs without a log."""
    extras = []
    for i, (name, p) in enumerate(runs):
        if name != variant:
            continue
        before = next((q for n, q in reversed(runs[:i]) if n == "no log"), None)
        after = next((q for n, q in runs[i + 1:] if n == "no log"), None)
        refs = [getattr(q, attr) for q in (before, after) if q is not None]
        extras.append(getattr(p, attr) - statistics.fmean(refs))
    return statistics.median(extras)


def make_run_table(repeats: int, tmp: Path) -> tuple[float, float]:
    """Run the interleaved make-run comparison, print its table; returns (overhead % at default rates, MB/min)."""
    from tqdm import tqdm

    CLOCK.install()
    variants: list[tuple[str, dict | None]] = [("no log", None), ("as shipped", None), ("no log", None),
                                               ("default rates", {})]
    plan = [("warm-up", None)] + variants * repeats + [("no log", None)]
    runs: list[tuple[str, Pass]] = []
    for name, config in tqdm(plan, desc="make-run passes", unit="run", file=sys.stderr):
        path = None if name in ("no log", "warm-up") else tmp / f"{name.replace(' ', '_')}.mcap"
        result = make_run_pass(path, config)
        if name != "warm-up":
            runs.append((name, result))
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else ["?"] * 3
    imports = import_seconds(3)
    base = [p for n, p in runs if n == "no log"]
    base_wall, base_cpu = statistics.median(p.wall for p in base), statistics.median(p.cpu for p in base)
    robot = {round(p.robot_time, 3) for _, p in runs}
    print(f"representative run: {MISSION.relative_to(REPO)} seed {SEED}, robot time "
          f"{', '.join(f'{r:.1f}' for r in sorted(robot))} s; {repeats} interleaved repetitions after a warm-up; "
          f"load average at the end {' '.join(load)}")
    if len(robot) > 1:
        print("  (warning: the runs differ in robot time, so the pairs are not the same run)")
    print(f"{'':<22}{'wall s':>8}{'CPU s':>8}{'logger CPU s':>14}{'overhead':>10}{'paired wall':>13}{'MB/min':>8}")
    print(f"{'no log':<22}{base_wall:>8.2f}{base_cpu:>8.2f}")
    result = (0.0, 0.0)
    for variant in ("as shipped", "default rates"):
        mine = [p for n, p in runs if n == variant]
        logger_cpu = statistics.median(p.logger_cpu for p in mine) + imports
        pct = 100.0 * logger_cpu / base_cpu
        wall_pct = 100.0 * (paired_extra(runs, variant, "wall") + imports) / base_wall
        mb_min = statistics.median(p.log_bytes / 1e6 / (p.robot_time / 60.0) for p in mine)
        print(f"{'log, ' + variant:<22}{statistics.median(p.wall for p in mine):>8.2f}"
              f"{statistics.median(p.cpu for p in mine):>8.2f}{logger_cpu:>14.3f}{pct:>9.2f}%{wall_pct:>12.2f}%"
              f"{mb_min:>8.2f}")
        result = (pct, mb_min)
    print(f"(logger CPU: median over the runs, plus {imports:.3f} s to import the logging modules; overhead = that "
          "over the CPU time without a log; paired wall: the same import time plus the median paired wall "
          "difference, over the wall time without a log)")
    return result


def real_time_table(seconds: float, repeats: int, tmp: Path) -> None:
    """The scripted run paced as on the real cell: the logger's CPU time per second of run time."""
    from logs.sample_run import drive
    from logs.writer import open_run_log

    def cpu(fn: Callable[[], object]) -> float:
        t0 = time.process_time()
        fn()
        return time.process_time() - t0

    without, with_log = [], []
    path = tmp / "scripted.mcap"
    for _ in range(repeats):
        without.append(cpu(lambda: drive(None, seconds)))

        def logged() -> None:
            with open_run_log(path, "bench") as log:
                drive(log, seconds)

        with_log.append(cpu(logged))
    extra = statistics.median(w - o for w, o in zip(with_log, without, strict=True))
    print(f"\nreal-time-paced scripted run ({seconds:.0f} s, logs.sample_run, median of {repeats}): logger CPU "
          f"{1000 * extra / seconds:.1f} ms per run second = {100 * extra / seconds:.2f}% of a real-time run; "
          f"{path.stat().st_size / 1e6 / (seconds / 60):.2f} MB/min at default rates")


def long_log_table(minutes: float, repeats: int, tmp: Path) -> float:
    """Write a long scripted log, time `info` and `tree --at` in process and `soma logs info` / `tree --at` as
    commands; returns the in-process `info` seconds."""
    from logs.inspection import info_text, tree_at_text
    from logs.reader import open_log
    from logs.sample_run import write_sample_run

    long_log = tmp / "long.mcap"
    t_write = _timed(lambda: write_sample_run(long_log, minutes * 60.0))
    at = minutes * 60.0 * 0.9

    def info() -> None:
        with open_log(long_log) as log:
            info_text(log)

    def tree() -> None:
        with open_log(long_log) as log:
            tree_at_text(log, at)

    info_s = [_timed(info) for _ in range(repeats)]
    tree_s = [_timed(tree) for _ in range(repeats)]

    def command(*args: str) -> float:
        return _timed(lambda: subprocess.run([sys.executable, "-m", "trees.cli.main", "logs", *args],
                                             check=True, capture_output=True, cwd=REPO))

    cli_info = [command("info", str(long_log)) for _ in range(repeats)]
    cli_tree = [command("tree", str(long_log), "--at", f"{at:.0f}") for _ in range(repeats)]
    print(f"\n{minutes:.0f}-minute scripted log: {long_log.stat().st_size / 1e6:.1f} MB, written in {t_write:.1f} s")
    print(f"{'':<44}{'median s':>10}")
    print(f"{'info (open + summary, in process)':<44}{statistics.median(info_s):>10.3f}")
    print(f"{f'tree --at {at:.0f} (in process)':<44}{statistics.median(tree_s):>10.3f}")
    print(f"{'soma logs info (new interpreter)':<44}{statistics.median(cli_info):>10.3f}")
    print(f"{f'soma logs tree --at {at:.0f} (new interpreter)':<44}{statistics.median(cli_tree):>10.3f}")
    return statistics.median(info_s)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repetitions of the make-run variants")
    parser.add_argument("--seconds", type=float, default=30.0, help="length of the real-time-paced scripted run (s)")
    parser.add_argument("--minutes", type=float, default=10.0, help="length of the long log for info/tree (min)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        pct, mb_min = make_run_table(args.repeats, tmp)
        real_time_table(args.seconds, 3, tmp)
        info_s = long_log_table(args.minutes, 3, tmp)
    print(f"overhead {pct:.2f}%; {mb_min:.2f} MB/min; info {info_s:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
