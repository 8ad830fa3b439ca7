"""The tick loop: tick a tree at a fixed rate on a clock until it finishes, is stopped or runs out of time.

On a simulated clock (anything with `advance(dt)`) time moves one period per tick and the runner never
sleeps, so runs are faster than real time and deterministic. `before_tick` hooks get that period first;
the simulator's hook steps physics and advances the clock itself, and the runner advances the clock only
when no hook did. On the wall clock the runner sleeps until each next period.
Ctrl-C halts the tree cleanly and the result says `interrupted`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from drivers.clock import SimClock, WallClock
from trees.engine import BehaviorTree, Status
from trees.mission import Mission

StopReason = Literal["finished", "max_ticks", "timeout", "interrupted"]
BeforeTick = Callable[[float], Any]

# World-model sections the runner keeps up to date from perception and the drivers (DESIGN.md); trees may
# read them without a node writing them.
WORLD_SECTIONS: dict[str, type] = {
    "assembly": object, "pieces": object, "robot": object, "map": object, "plan": object, "operator": object,
    "failures": object,
}


@dataclass(frozen=True, slots=True)
class RunResult:
    """How a run ended: the root's status at its last tick (before any halt), why it stopped, ticks,
    clock time and wall time (s), and on the wall clock how many periods overran."""

    status: Status
    stopped_by: StopReason
    ticks: int
    sim_time: float
    wall_time: float
    overruns: int = 0

    @property
    def succeeded(self) -> bool:
        """True when the tree finished with SUCCESS."""
        return self.stopped_by == "finished" and self.status is Status.SUCCESS

    @property
    def exit_code(self) -> int:
        """0 on success, 1 on failure or an exhausted budget, 130 when interrupted."""
        if self.stopped_by == "interrupted":
            return 130
        return 0 if self.succeeded else 1


def make_clock(kind: str) -> SimClock | WallClock:
    """A fresh clock of the mission's kind: 'sim' or 'wall'."""
    if kind == "sim":
        return SimClock()
    if kind == "wall":
        return WallClock()
    raise ValueError(f"unknown clock kind {kind!r} (expected sim or wall)")


def run(
    target: Mission | BehaviorTree,
    clock: Any = None,
    rate_hz: float | None = None,
    *,
    observers: Iterable[Any] = (),
    before_tick: Sequence[BeforeTick] = (),
    max_ticks: int | None = None,
    timeout_s: float | None = None,
    sleep: Callable[[float], Any] = time.sleep,
) -> RunResult:
    """Tick `target` until it finishes (or max_ticks / timeout_s of clock time); returns a RunResult.

    A Mission supplies the default clock kind, rate and timeout. Each `before_tick` hook is called with
    the period before every tick but the first. Observers are attached for the run, detached afterwards.
    """
    if isinstance(target, Mission):
        tree = target.tree
        clock = clock if clock is not None else make_clock(target.clock)
        rate_hz = rate_hz if rate_hz is not None else target.rate_hz
        timeout_s = timeout_s if timeout_s is not None else target.timeout_s
    else:
        tree = target
        clock = clock if clock is not None else SimClock()
        rate_hz = rate_hz if rate_hz is not None else 10.0
    if not rate_hz > 0:
        raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
    if max_ticks is not None and max_ticks < 1:
        raise ValueError(f"max_ticks must be >= 1, got {max_ticks}")
    period = 1.0 / rate_hz
    tree.clock = clock
    advance = getattr(clock, "advance", None)
    observers = list(observers)
    for observer in observers:
        tree.add_observer(observer)
    start_time = clock.now()
    wall_start = time.monotonic()
    next_deadline = wall_start
    overruns = 0
    ticks = 0
    stopped_by: StopReason = "finished"
    status = tree.status
    try:
        while True:
            if timeout_s is not None and clock.now() - start_time >= timeout_s - 1e-9:
                stopped_by = "timeout"
                break
            status = tree.tick()
            ticks += 1
            if status.is_done:
                break
            if max_ticks is not None and ticks >= max_ticks:
                stopped_by = "max_ticks"
                break
            before = clock.now()
            for hook in before_tick:
                hook(period)
            if advance is not None:
                # The simulator's hook steps physics and the clock together; advance only if none did.
                if clock.now() == before:
                    advance(period)
            else:
                next_deadline += period
                delay = next_deadline - time.monotonic()
                if delay > 0:
                    sleep(delay)
                else:
                    overruns += 1
                    next_deadline = time.monotonic()
        if stopped_by != "finished":
            tree.halt()
    except KeyboardInterrupt:
        tree.halt()
        stopped_by = "interrupted"
    except BaseException:
        try:
            tree.halt()
        finally:
            for observer in observers:
                tree.remove_observer(observer)
        raise
    for observer in observers:
        tree.remove_observer(observer)
    return RunResult(
        status=status,
        stopped_by=stopped_by,
        ticks=ticks,
        sim_time=clock.now() - start_time,
        wall_time=time.monotonic() - wall_start,
        overruns=overruns,
    )
