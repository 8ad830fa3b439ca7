"""Benchmark of the puzzle model: first cube solution, all 11,520, completion checks, assembly orders.

Prints a table of medians (the machine is noisy) and ends with
`cube: <N> solutions in <S> s; first in <M> ms`, where both S and M are COLD times:
- "fresh process": a new Python process imports `world_model.puzzle.solver`, sleeps 50 ms (see
  _FRESH_PROBE) and then times `first_solution(cube)`, so nothing (orientations, placements, bitset board,
  search tables) is built yet; M on the last line is the median wall time of these runs;
- "cold": in this process after `solver.clear_caches()` (orientations, board, search tables, symmetries);
  S on the last line is the cold time to enumerate all solutions;
- "warm": every table already built.
Import time is timed in fresh processes too: numpy, then our modules, as the environment runs them (with
PYTHONDONTWRITEBYTECODE=1, as on the shared machine, every import compiles) and with .pyc files cached.
Run: .venv/bin/python benchmarks/puzzle.py [--repeats 5] [--fresh 7] [--states 300] [--seed 0] [--expectimax]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np

from world_model.puzzle import assembly, board, solver
from world_model.puzzle.action_space import ACTION_PIECE, CUBE_CELLS
from world_model.puzzle.completion import Completer

TARGETS_MS = {"first": 5.0, "all": 1000.0, "completion": 2.0, "order": 1.0}


def median_ms(fn: Callable[[], object], repeats: int, cold: bool) -> tuple[float, object]:
    """Median wall time of fn in ms over `repeats` runs, and its last result."""
    times, result = [], None
    for _ in range(repeats):
        if cold:
            solver.clear_caches()
        start = time.perf_counter()
        result = fn()
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times), result


# Runs in a new interpreter: wall time of the import, then wall and CPU time of the first cube solution
# (nothing built yet). The short sleep after the import lets the scheduler pay back the import's CPU before
# the timed part; on this shared 2-core machine it otherwise often lands a 10 ms preemption in the middle.
_FRESH_PROBE = """
import json, time
start = time.perf_counter()
import numpy
numpy_done = time.perf_counter()
from world_model.puzzle import solver
imported = time.perf_counter()
time.sleep(0.05)
cube = [(x, y, z) for z in range(3) for y in range(3) for x in range(3)]
wall, cpu = time.perf_counter(), time.process_time()
found = solver.first_solution(cube)
wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
assert found is not None and len(found) == 7
print(json.dumps({
    "numpy_ms": (numpy_done - start) * 1e3,
    "ours_ms": (imported - numpy_done) * 1e3,
    "first_ms": wall * 1e3,
    "first_cpu_ms": cpu * 1e3,
}))
"""


def fresh_process_ms(runs: int, cached_bytecode: bool = False) -> dict[str, float]:
    """Medians over `runs` new interpreters of the probe's timings (ms). With `cached_bytecode`, the
    interpreters may write and reuse .pyc files (in a temporary folder), after one warm-up run."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if cached_bytecode:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = cache
        rows = []
        for run in range(runs + cached_bytecode):
            out = subprocess.run(
                [sys.executable, "-c", _FRESH_PROBE], capture_output=True, text=True, check=True, env=env
            )
            if run >= cached_bytecode:
                rows.append(json.loads(out.stdout))
    return {key: statistics.median(row[key] for row in rows) for key in rows[0]}


def process_ms(code: str, runs: int) -> float:
    """Median wall time in ms of a whole `python -c code` process (start-up included)."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def played_states(n: int, rng: random.Random) -> list[tuple[int, int]]:
    """Partial states reached by random legal (buildable) placements in a random piece order, 1-6 pieces."""
    from world_model.puzzle import cube_oracle

    states = []
    while len(states) < n:
        occ, rem = cube_oracle.random_played_state(rng)
        if rem != 127:
            states.append((occ, rem))
    return states


def revealed_one_at_a_time_value() -> tuple[float, int]:
    """Exact expectimax: the best success rate when each next piece is drawn uniformly from the remaining
    ones and must be placed by a buildable action; returns (value, states visited)."""
    from world_model.puzzle import cube_oracle

    by_piece = [
        np.flatnonzero(cube_oracle.legal_actions(0, 127, buildable=False) & (ACTION_PIECE == i))
        for i in range(7)
    ]
    memo: dict[int, float] = {}

    def value(occ: int, rem: int) -> float:
        if rem == 0:
            return 1.0
        key = occ | rem << 27
        if key not in memo:
            total = 0.0
            if cube_oracle.completable(occ, rem):
                legal = cube_oracle.legal_actions(occ, rem)
                pieces = [i for i in range(7) if rem >> i & 1]
                for piece in pieces:
                    best = 0.0
                    for action in by_piece[piece][legal[by_piece[piece]]]:
                        best = max(best, value(*cube_oracle.after(occ, rem, int(action))))
                        if best == 1.0:
                            break
                    total += best / len(pieces)
            memo[key] = total
        return memo[key]

    return value(0, 127), len(memo)


def per_item_ms(items, fn) -> tuple[list[float], list[float]]:
    """Wall and CPU time of fn(item) in ms for each item (on a shared machine a wall-time maximum is
    mostly a preemption; the CPU time says what the call itself cost)."""
    wall, cpu = [], []
    for item in items:
        start, start_cpu = time.perf_counter(), time.process_time()
        fn(item)
        wall.append((time.perf_counter() - start) * 1e3)
        cpu.append((time.process_time() - start_cpu) * 1e3)
    return wall, cpu


def main() -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per timing (median reported)")
    parser.add_argument(
        "--fresh", type=int, default=7, help="new Python processes for the fresh-process timings"
    )
    parser.add_argument(
        "--states", type=int, default=300, help="random partial states for the completion check"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--expectimax",
        action="store_true",
        help="also compute the best success rate when pieces are revealed one at a time (several seconds)",
    )
    args = parser.parse_args()
    rng = random.Random(args.seed)
    rows: list[tuple[str, float, str]] = []

    fresh = fresh_process_ms(args.fresh)
    cached = fresh_process_ms(args.fresh, cached_bytecode=True)
    solver_process = process_ms("import world_model.puzzle.solver", args.fresh)
    numpy_process = process_ms("import numpy", args.fresh)
    first_cold, _ = median_ms(lambda: solver.first_solution(CUBE_CELLS), args.repeats * 4, cold=True)
    first_warm, first = median_ms(lambda: solver.first_solution(CUBE_CELLS), args.repeats * 20, cold=False)
    assert first is not None and len(first) == 7
    fresh_first = fresh["first_ms"]
    rows.append(
        (
            f"first solution, fresh process ({args.fresh} processes)",
            fresh_first,
            f"target <= {TARGETS_MS['first']:.0f} ms; last line",
        )
    )
    rows.append(("first solution, fresh process, CPU time", fresh["first_cpu_ms"], ""))
    rows.append(("first solution, cold (solver.clear_caches())", first_cold, ""))
    rows.append(("first solution, warm", first_warm, ""))
    bytecode = "no .pyc" if os.environ.get("PYTHONDONTWRITEBYTECODE") else "as the environment has it"
    rows.append(("import numpy, fresh process", fresh["numpy_ms"], bytecode))
    rows.append(("import world_model.puzzle.solver after numpy, fresh process", fresh["ours_ms"], bytecode))
    rows.append(("import world_model.puzzle.solver after numpy, .pyc cached", cached["ours_ms"], ""))
    rows.append(
        ("process `python -c 'import world_model.puzzle.solver'`", solver_process, "start-up included")
    )
    rows.append(("process `python -c 'import numpy'`", numpy_process, "for comparison"))

    all_cold, _ = median_ms(lambda: solver.solution_ids(board.board_of(CUBE_CELLS)), args.repeats, cold=True)
    cube = board.board_of(CUBE_CELLS)
    all_warm, all_ids = median_ms(lambda: solver.solution_ids(cube), args.repeats, cold=False)
    n_solutions = len(set(all_ids))
    rows.append(
        (
            f"all {n_solutions} solutions, cold (symmetry: P fixed per orbit)",
            all_cold,
            f"target <= {TARGETS_MS['all']:.0f} ms; last line",
        )
    )
    rows.append((f"all {n_solutions} solutions, warm", all_warm, ""))
    rot_ms, rot = median_ms(lambda: solver.solution_ids(cube, "rotation"), args.repeats, cold=False)
    refl_ms, refl = median_ms(
        lambda: solver.solution_ids(cube, "rotation+reflection"), args.repeats, cold=False
    )
    rows.append((f"{len(rot)} solutions up to rotation", rot_ms, ""))
    rows.append((f"{len(refl)} solutions up to rotation and reflection", refl_ms, ""))
    plain_ms, plain = median_ms(lambda: solver.cover_ids(cube), 1, cold=False)
    rows.append((f"all {len(plain)} by the plain bitset search (no symmetry)", plain_ms, "reference"))

    states = played_states(args.states, rng)
    for buildable in (True, False):
        completer = Completer(cube, buildable=buildable)

        def check(state, completer=completer):
            completer.memo.clear()
            return completer.completable(*state)

        times, cpu = per_item_ms(states, check)
        share = sum(check(s) for s in states) / len(states)
        label = "buildable" if buildable else "cover only"
        rows.append(
            (
                f"completion check ({label}), {len(states)} random states, {share:.0%} completable",
                statistics.median(times),
                f"p90 {np.percentile(times, 90):.2f}, max {max(times):.1f} ms (CPU: p90 "
                f"{np.percentile(cpu, 90):.2f}, max {max(cpu):.1f})"
                + (f"; target <= {TARGETS_MS['completion']:.0f} ms" if buildable else ""),
            )
        )

    sample = rng.sample(all_ids, min(2000, len(all_ids)))
    order_times, order_cpu = per_item_ms(sample, lambda ids: assembly.order_ids(cube, ids))
    rows.append(
        (
            f"executable order of a solution, {len(sample)} solutions",
            statistics.median(order_times),
            f"max {max(order_times):.3f} ms (CPU max {max(order_cpu):.3f}); "
            f"target <= {TARGETS_MS['order']:.0f} ms",
        )
    )
    best_times, _ = per_item_ms(sample[:500], lambda ids: assembly.best_order_ids(cube, ids))
    rows.append(("best order by cost (exact over subsets), 500 solutions", statistics.median(best_times), ""))

    if args.expectimax:
        start = time.perf_counter()
        rate, visited = revealed_one_at_a_time_value()
        rows.append(
            (
                f"expectimax, pieces revealed one at a time: best success {rate:.2%} ({visited} states)",
                (time.perf_counter() - start) * 1e3,
                "",
            )
        )

    width = max(len(r[0]) for r in rows)
    print(f"{'measure':<{width}}  {'median ms':>10}  note")
    for label, ms, note in rows:
        print(f"{label:<{width}}  {ms:>10.3f}  {note}")
    print(f"cube: {n_solutions} solutions in {all_cold / 1e3:.3f} s; first in {fresh_first:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
