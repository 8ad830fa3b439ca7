"""Run-log benchmark: logging overhead, bytes per minute at the default rates, and `soma logs info` /
`tree --at` times on a 10-minute log.

The representative run is logs.sample_run: a tree of 36 nodes ticked at 10 Hz, joint states at 50 Hz, /tf at
20 Hz, a 640x480 colour frame at 1 Hz (JPEG) with depth (16UC1, 2 mm noise) every 5 s, the map at 0.2 Hz,
status changes, world snapshots on change, placements, grasp plans, a fault and a failure.

Overhead (last line) is the CPU time the logger adds per second of run time (the same script with and
without a logger, frames made in both): the share of a real-time run's budget. Where the MuJoCo backend
imports, a second figure puts the same logger cost against a run that steps the real simulation and renders
its camera: the share when the simulation runs as fast as it can, with no perception or planning work
(an upper bound, since real runs spend far more CPU in their skills).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from logs.inspection import info_text, tree_at_text  # noqa: E402
from logs.reader import open_log  # noqa: E402
from logs.sample_run import drive, write_sample_run  # noqa: E402
from logs.writer import open_run_log  # noqa: E402


def _timed(fn) -> float:  # noqa: ANN001
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _cpu(fn) -> float:  # noqa: ANN001
    """CPU seconds of this process (all threads): less disturbed than wall time on a shared machine."""
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def overhead(seconds: float, repeats: int, tmp: Path) -> tuple[float, float, float, Path]:
    """Median CPU seconds without and with the logger for `seconds` of run, the median extra CPU time as a
    share of the run time in %, and the last log."""
    without, with_log = [], []
    path = tmp / "overhead.mcap"
    for _ in range(repeats):
        without.append(_cpu(lambda: drive(None, seconds)))

        def logged() -> None:
            with open_run_log(path, "bench") as log:
                drive(log, seconds)

        with_log.append(_cpu(logged))
    extra = statistics.median(w - o for w, o in zip(with_log, without, strict=True))
    return statistics.median(without), statistics.median(with_log), 100.0 * extra / seconds, path


def sim_overhead(seconds: float, repeats: int, tmp: Path) -> tuple[float, float, float] | None:
    """(CPU s without, with, overhead %) of the script driving the MuJoCo backend; None if it cannot load."""
    try:
        from drivers.sim.backend import make_sim
    except Exception as exc:  # no MuJoCo or no GL here: the figure is skipped, with the reason
        print(f"(sim comparison skipped: {type(exc).__name__}: {exc})")
        return None
    sim = make_sim(0, randomize=False)

    def capture(_t: float) -> tuple:
        frame = sim.camera.capture()
        return frame.rgb, frame.depth

    try:
        capture(0.0)
    except Exception as exc:  # headless GL missing
        print(f"(sim comparison skipped: cannot render: {type(exc).__name__}: {exc})")
        return None
    without, with_log = [], []
    for _ in range(repeats):
        without.append(_cpu(lambda: drive(None, seconds, step=sim.step, capture=capture)))

        def logged() -> None:
            with open_run_log(tmp / "sim.mcap", "bench_sim") as log:
                drive(log, seconds, step=sim.step, capture=capture)

        with_log.append(_cpu(logged))
    extra = statistics.median(w - o for w, o in zip(with_log, without, strict=True))
    return statistics.median(without), statistics.median(with_log), 100.0 * extra / statistics.median(without)


def channel_bytes(path: Path) -> list[tuple[str, int, int]]:
    """(topic, messages, payload bytes) per channel, largest first."""
    from mcap.reader import make_reader

    sizes: dict[str, list[int]] = {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            entry = sizes.setdefault(channel.topic, [0, 0])
            entry[0] += 1
            entry[1] += len(message.data)
    return sorted(((t, n, b) for t, (n, b) in sizes.items()), key=lambda r: -r[2])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="run length for the overhead (s)")
    parser.add_argument("--minutes", type=float, default=10.0, help="length of the long log for info/tree (min)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of each timing (median reported)")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        base, logged, pct, short_log = overhead(args.seconds, args.repeats, tmp)
        mb_min = short_log.stat().st_size / 1e6 / (args.seconds / 60.0)
        print(f"representative run of {args.seconds:.0f} s, median of {args.repeats}")
        print(f"{'':<34}{'CPU s':>10}")
        print(f"{'script without logger':<34}{base:>10.3f}")
        print(f"{'script with logger':<34}{logged:>10.3f}")
        print(f"{'logger CPU per run second':<34}{pct * 10:>9.1f} ms")
        print(f"{'overhead (share of run time)':<34}{pct:>9.2f} %")
        print(f"{'bytes per minute (default rates)':<34}{mb_min:>8.2f} MB")
        sim = sim_overhead(min(args.seconds, 20.0), args.repeats, tmp)
        if sim is not None:
            print(f"{'MuJoCo run without logger':<34}{sim[0]:>10.3f}")
            print(f"{'MuJoCo run with logger':<34}{sim[1]:>10.3f}")
            print(f"{'overhead vs bare MuJoCo run':<34}{sim[2]:>9.2f} %")
        print()
        print(f"{'channel':<38}{'msgs':>7}{'payload MB':>12}{'share':>8}")
        rows = channel_bytes(short_log)
        total = sum(b for _, _, b in rows)
        for topic, n, b in rows[:10]:
            print(f"{topic:<38}{n:>7}{b / 1e6:>12.3f}{100 * b / total:>7.1f}%")

        long_log = tmp / "long.mcap"
        t_write = _timed(lambda: write_sample_run(long_log, args.minutes * 60.0))
        info_s, tree_s = [], []
        at = args.minutes * 60.0 * 0.9
        for _ in range(max(3, args.repeats)):
            def info() -> None:
                with open_log(long_log) as log:
                    info_text(log)

            def tree() -> None:
                with open_log(long_log) as log:
                    tree_at_text(log, at)

            info_s.append(_timed(info))
            tree_s.append(_timed(tree))
        cli_s = [_timed(lambda: subprocess.run([sys.executable, "-m", "trees.cli.main", "logs", "info",
                                                str(long_log)], check=True, capture_output=True,
                                               cwd=Path(__file__).resolve().parents[1]))
                 for _ in range(3)]
        print()
        print(f"{args.minutes:.0f}-minute log: {long_log.stat().st_size / 1e6:.1f} MB, written in {t_write:.1f} s")
        print(f"{'':<40}{'median s':>10}")
        print(f"{'info (open + summary, in process)':<40}{statistics.median(info_s):>10.3f}")
        print(f"{f'tree --at {at:.0f} (in process)':<40}{statistics.median(tree_s):>10.3f}")
        print(f"{'soma logs info (new interpreter)':<40}{statistics.median(cli_s):>10.3f}")
        print(f"overhead {pct:.2f}%; {mb_min:.2f} MB/min; info {statistics.median(info_s):.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
