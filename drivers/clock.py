"""Clocks every node and driver reads: a simulated clock the runner advances, and the wall clock."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Anything with `now()` in seconds; the engine and the drivers rely on this method only."""

    def now(self) -> float: ...


class SimClock:
    """Simulated time that moves only when `advance` is called (the runner or the simulator steps it)."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)

    def now(self) -> float:
        """Current simulated time in seconds."""
        return self._now

    def advance(self, dt: float) -> float:
        """Move time forward by `dt` >= 0 seconds and return the new time."""
        if dt < 0:
            raise ValueError(f"SimClock.advance: dt must be >= 0, got {dt}")
        self._now += dt
        return self._now


class WallClock:
    """Monotonic wall-clock time in seconds since this clock was created."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        """Seconds since construction."""
        return time.monotonic() - self._t0
