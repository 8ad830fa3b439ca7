"""Tick cost of our engine vs py_trees on the same trees, with our status-change observer attached.

Shapes: Selector[G x Sequence[10 x success]], Sequence[G x Sequence[10 x success]],
Parallel[G x Parallel[10 x running]] for G = 10 (100 leaves) and G = 100 (1,000 leaves).
Prints median microseconds per tick and per ticked leaf for both engines and ends with
`min speedup vs py_trees: <X>x` over those six shapes. In them no status changes after the first tick,
so an extra row (not in the minimum) makes every leaf change status on every tick to show what the
observer dispatch costs: Sequence[10 x Sequence[10 x ForceSuccess[toggle]]] against py_trees'
FailureIsSuccess[SuccessEveryN(2)]. Usage: python benchmarks/bt_tick.py [--samples N] [--target-ms MS]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import py_trees

from trees.engine import (
    AlwaysRunning,
    AlwaysSuccess,
    BehaviorTree,
    Fallback,
    ForceSuccess,
    Node,
    Parallel,
    Sequence,
    Status,
)


class Toggle(Node):
    """SUCCESS and FAILURE on alternate ticks (py_trees' SuccessEveryN with n = 2)."""

    def __init__(self) -> None:
        super().__init__()
        self._next_success = False

    def _tick(self) -> Status:
        self._next_success = not self._next_success
        return Status.SUCCESS if self._next_success else Status.FAILURE


class CountingObserver:
    """Our observer as the console printer / logger would attach it: counts changes and ticks."""

    def __init__(self) -> None:
        self.changes = 0
        self.ticks = 0

    def on_status_change(self, event: object) -> None:
        self.changes += 1

    def on_tick(self, event: object) -> None:
        self.ticks += 1


@dataclass(frozen=True)
class Shape:
    """One benchmark tree: outer and inner composite kinds, leaf kind, number of groups of 10 leaves."""

    name: str
    outer: str
    inner: str
    leaf: str
    groups: int

    @property
    def ticked_leaves(self) -> int:
        """Leaves ticked per tick: a selector stops at its first (successful) group."""
        return 10 if self.outer == "selector" else 10 * self.groups


def build_ours(shape: Shape) -> tuple[BehaviorTree, CountingObserver]:
    composite = {"selector": Fallback, "sequence": Sequence, "parallel": Parallel}
    leaves = {"success": AlwaysSuccess, "running": AlwaysRunning, "toggle": lambda: ForceSuccess(Toggle())}
    leaf = leaves[shape.leaf]
    inner = composite[shape.inner]
    root = composite[shape.outer](*(inner(*(leaf() for _ in range(10))) for _ in range(shape.groups)))
    tree = BehaviorTree(root)
    observer = CountingObserver()
    tree.add_observer(observer)
    return tree, observer


def build_py_trees(shape: Shape) -> py_trees.behaviour.Behaviour:
    def composite(kind: str, name: str, children: list) -> py_trees.behaviour.Behaviour:
        if kind == "selector":
            return py_trees.composites.Selector(name, memory=False, children=children)
        if kind == "sequence":
            return py_trees.composites.Sequence(name, memory=False, children=children)
        return py_trees.composites.Parallel(name, policy=py_trees.common.ParallelPolicy.SuccessOnAll(),
                                            children=children)

    def leaf(name: str) -> py_trees.behaviour.Behaviour:
        if shape.leaf == "success":
            return py_trees.behaviours.Success(name)
        if shape.leaf == "running":
            return py_trees.behaviours.Running(name)
        return py_trees.decorators.FailureIsSuccess(name=f"f{name}", child=py_trees.behaviours.SuccessEveryN(name, 2))

    groups = [composite(shape.inner, f"g{g}", [leaf(f"l{g}_{i}") for i in range(10)]) for g in range(shape.groups)]
    return composite(shape.outer, "root", groups)


def batch_size(fn: Callable[[], object], target_s: float) -> int:
    """Calls of `fn` that take about `target_s` seconds."""
    fn()
    start = time.perf_counter()
    fn()
    return max(1, int(target_s / max(time.perf_counter() - start, 1e-7)))


def interleaved_medians(
    ours: Callable[[], object], theirs: Callable[[], object], samples: int, target_s: float
) -> tuple[float, float]:
    """Median us per call of each, timing their batches alternately so both see the same machine load."""
    batches = (batch_size(ours, target_s), batch_size(theirs, target_s))
    timings: tuple[list[float], list[float]] = ([], [])
    for _ in range(samples):
        for fn, batch, out in zip((ours, theirs), batches, timings, strict=True):
            start = time.perf_counter()
            for _ in range(batch):
                fn()
            out.append((time.perf_counter() - start) / batch * 1e6)
    return statistics.median(timings[0]), statistics.median(timings[1])


def count_ticked_leaves(shape: Shape) -> int:
    """Check the analytic leaf count by ticking a tree whose leaves count their ticks."""
    ticks = [0]

    base = {"success": AlwaysSuccess, "running": AlwaysRunning, "toggle": Toggle}[shape.leaf]

    class Counting(base):
        def _tick(self) -> Status:
            ticks[0] += 1
            return super()._tick()

    composite = {"selector": Fallback, "sequence": Sequence, "parallel": Parallel}
    inner = composite[shape.inner]
    wrap = ForceSuccess if shape.leaf == "toggle" else (lambda node: node)
    tree = BehaviorTree(composite[shape.outer](*(inner(*(wrap(Counting()) for _ in range(10)))
                                                 for _ in range(shape.groups))))
    tree.tick()
    ticks[0] = 0
    tree.tick()
    return ticks[0]


SHAPES = [
    Shape("Selector[10 x Sequence[10 x success]]", "selector", "sequence", "success", 10),
    Shape("Sequence[10 x Sequence[10 x success]]", "sequence", "sequence", "success", 10),
    Shape("Parallel[10 x Parallel[10 x running]]", "parallel", "parallel", "running", 10),
    Shape("Selector[100 x Sequence[10 x success]]", "selector", "sequence", "success", 100),
    Shape("Sequence[100 x Sequence[10 x success]]", "sequence", "sequence", "success", 100),
    Shape("Parallel[100 x Parallel[10 x running]]", "parallel", "parallel", "running", 100),
]
TOGGLING = Shape("Sequence[10 x Sequence[10 x toggling]]", "sequence", "sequence", "toggle", 10)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=9, help="timed batches per measurement (median)")
    parser.add_argument("--target-ms", type=float, default=25.0, help="duration of one batch in ms")
    args = parser.parse_args()
    target_s = args.target_ms / 1000.0
    header = (f"{'shape':<40} {'leaves':>6} {'ours us/tick':>13} {'us/leaf':>8} "
              f"{'py_trees us/tick':>17} {'us/leaf':>8} {'speedup':>8} {'changes/tick':>12}")
    print(header)
    print("-" * len(header))
    speedups = []
    for shape in (*SHAPES, TOGGLING):
        leaves = shape.ticked_leaves
        assert count_ticked_leaves(shape) == leaves, shape
        ours, observer = build_ours(shape)
        ours.tick()
        first_changes, first_ticks = observer.changes, observer.ticks
        root = build_py_trees(shape)
        ours_us, theirs_us = interleaved_medians(ours.tick, root.tick_once, args.samples, target_s)
        changes_per_tick = (observer.changes - first_changes) / (observer.ticks - first_ticks)
        speedup = theirs_us / ours_us
        if shape is not TOGGLING:
            speedups.append(speedup)
        print(f"{shape.name:<40} {leaves:>6} {ours_us:>13.1f} {ours_us / leaves:>8.3f} "
              f"{theirs_us:>17.1f} {theirs_us / leaves:>8.2f} {speedup:>7.1f}x {changes_per_tick:>12.2f}")
    print(f"medians of {args.samples} interleaved batches of ~{args.target_ms:g} ms each; 'changes/tick' = status changes "
          "our observer received per tick after the first; the toggling row is not in the minimum")
    print(f"min speedup vs py_trees: {min(speedups):.1f}x")


if __name__ == "__main__":
    main()
