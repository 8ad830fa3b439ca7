"""Run-log benchmark: the logging overhead on the representative run's wall time, bytes per minute of run, and
`soma logs info` / `tree --at` times on a 10-minute log.

The representative run is `make run`: `soma run trees/missions/assemble_cube.yaml`, seed 7, in simulation
(110-125 s of robot time in 10-30 s of wall time, so the logger's per-message cost weighs 4-10x more than on
the real-time cell). The same run is repeated without a log, with the mission's `log:` section (as shipped: no
camera frames) and with every rate at the logger's defaults (camera frames at 1 Hz when the skills capture),
interleaved, each in a fresh interpreter as `make run` is (so first-run costs such as the logging modules'
imports and schema parsing count). Two measures of the cost:

- the logger's own CPU time: the share of the run's CPU time spent in the logging code (imports included),
  from a sampling profile of the logged runs (LoggerSampler, SIGPROF), over the run's CPU time without a
  log. This is the overhead figure: it is measured inside each run, so other processes on a shared machine
  disturb it far less than a difference of two runs.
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


@dataclass(frozen=True, slots=True)
class Pass:
    """One execution of the representative run: wall and CPU seconds of `execute`, robot seconds, log bytes,
    and the CPU seconds spent logging (the sampled share of the CPU time)."""

    wall: float
    cpu: float
    robot_time: float
    log_bytes: int
    logger_cpu: float


class LoggerSampler:
    """A statistical profiler of the run: every `interval` s of process CPU time (SIGPROF) it looks at the
    interpreter's stack and counts the sample as logging when the innermost frame from the logging code (logs/,
    trees/run_log.py and the mcap libraries they call) is not LoggedCamera.capture, which renders the camera
    for the skills. No wrapper changes the calls measured; the handler's own cost falls on all code alike."""

    LOGGING = ("/logs/", "/trees/run_log.py", "/mcap/", "/mcap_ros2/", "/zstandard/")

    def __init__(self, interval: float = 0.001) -> None:
        self.interval = interval
        self.total = 0
        self.logging = 0

    def _sample(self, _signum: int, frame: object) -> None:
        self.total += 1
        f = frame
        while f is not None:
            name = f.f_code.co_filename  # type: ignore[attr-defined]
            if any(part in name for part in self.LOGGING):
                if not (name.endswith("run_log.py") and f.f_code.co_name == "capture"):  # type: ignore[attr-defined]
                    self.logging += 1
                return
            f = f.f_back  # type: ignore[attr-defined]

    def __enter__(self) -> LoggerSampler:
        import signal

        self.total = self.logging = 0
        signal.signal(signal.SIGPROF, self._sample)
        signal.setitimer(signal.ITIMER_PROF, self.interval, self.interval)
        return self

    def __exit__(self, *exc: object) -> None:
        import signal

        signal.setitimer(signal.ITIMER_PROF, 0.0, 0.0)
        signal.signal(signal.SIGPROF, signal.SIG_DFL)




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
    with LoggerSampler() as sampler:
        cpu0, wall0 = time.process_time(), time.perf_counter()
        report = execute(run)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    size = log_path.stat().st_size if log_path else 0
    return Pass(wall, cpu, report.robot_time, size, cpu * sampler.logging / max(1, sampler.total))


def snapshot_sources(tmp: Path) -> Path:
    """A copy of the source tree: every pass runs the same code while others keep editing the checkout."""
    import shutil

    target = tmp / "src"
    shutil.copytree(REPO, target, ignore=shutil.ignore_patterns(".venv", ".git", "runs", "__pycache__", "*.mcap",
                                                                 "*.egg-info", ".hypothesis", ".pytest_cache"))
    return target


def fresh_pass(sources: Path, log_path: Path | None, log_config: dict | None) -> Pass:
    """make_run_pass in a new interpreter (as `make run` runs) on the copied sources, through --one-pass."""
    import json

    command = [sys.executable, str(sources / "benchmarks" / "logs.py"), "--one-pass", json.dumps(
        {"log_path": str(log_path) if log_path else None, "log_config": log_config})]
    done = subprocess.run(command, check=True, capture_output=True, text=True, cwd=sources)
    return Pass(**json.loads(done.stdout.strip().splitlines()[-1]))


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

    variants: list[tuple[str, dict | None]] = [("no log", None), ("as shipped", None), ("no log", None),
                                               ("default rates", {})]
    plan = variants * repeats + [("no log", None)]
    runs: list[tuple[str, Pass]] = []
    sources = snapshot_sources(tmp)
    for name, config in tqdm(plan, desc="make-run passes", unit="run", file=sys.stderr):
        path = None if name == "no log" else tmp / f"{name.replace(' ', '_')}.mcap"
        runs.append((name, fresh_pass(sources, path, config)))
    load = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else ["?"] * 3
    base = [p for n, p in runs if n == "no log"]
    base_wall, base_cpu = statistics.median(p.wall for p in base), statistics.median(p.cpu for p in base)
    robot = {round(p.robot_time, 3) for _, p in runs}
    print(f"representative run: {MISSION.relative_to(REPO)} seed {SEED}, robot time "
          f"{', '.join(f'{r:.1f}' for r in sorted(robot))} s; {repeats} interleaved repetitions, each run in a fresh "
          f"interpreter; load average at the end {' '.join(load)}")
    if len(robot) > 1:
        print("  (warning: the runs differ in robot time, so the pairs are not the same run)")
    print(f"{'':<22}{'wall s':>8}{'CPU s':>8}{'logger CPU s':>14}{'overhead':>10}{'paired wall':>13}{'MB/min':>8}")
    print(f"{'no log':<22}{base_wall:>8.2f}{base_cpu:>8.2f}")
    result = (0.0, 0.0)
    for variant in ("as shipped", "default rates"):
        mine = [p for n, p in runs if n == variant]
        logger_cpu = statistics.median(p.logger_cpu for p in mine)
        pct = 100.0 * logger_cpu / base_cpu
        wall_pct = 100.0 * paired_extra(runs, variant, "wall") / base_wall
        mb_min = statistics.median(p.log_bytes / 1e6 / (p.robot_time / 60.0) for p in mine)
        print(f"{'log, ' + variant:<22}{statistics.median(p.wall for p in mine):>8.2f}"
              f"{statistics.median(p.cpu for p in mine):>8.2f}{logger_cpu:>14.3f}{pct:>9.2f}%{wall_pct:>12.2f}%"
              f"{mb_min:>8.2f}")
        result = (pct, mb_min)
    print("(logger CPU: the sampled share of each logged run's CPU in the logging code, imports included, median "
          "over the runs; overhead = that over the CPU time without a log; paired wall: the median paired wall "
          "difference over the wall time without a log)")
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
    parser.add_argument("--one-pass", metavar="JSON", help=argparse.SUPPRESS)  # internal: one fresh-process pass
    args = parser.parse_args()
    if args.one_pass:
        import dataclasses
        import json

        spec = json.loads(args.one_pass)
        import trees.wiring

        if not Path(trees.wiring.__file__).resolve().is_relative_to(REPO):  # the copy, not the checkout
            raise SystemExit(f"--one-pass imported {trees.wiring.__file__}, not the sources under {REPO}")
        result = make_run_pass(Path(spec["log_path"]) if spec["log_path"] else None, spec["log_config"])
        print(json.dumps(dataclasses.asdict(result)))
        return 0
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        pct, mb_min = make_run_table(args.repeats, tmp)
        real_time_table(args.seconds, 3, tmp)
        info_s = long_log_table(args.minutes, 3, tmp)
    print(f"overhead {pct:.2f}%; {mb_min:.2f} MB/min; info {info_s:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
