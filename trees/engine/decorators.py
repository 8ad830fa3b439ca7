"""Decorators with BehaviorTree.CPP v4 semantics; loops take one attempt per tick (see README.md)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

from trees.engine.node import FAILURE, RUNNING, SUCCESS, Decorator, Node
from trees.engine.schema import NodeConfigError, Param, Port
from trees.engine.status import Status

# Sim clocks accumulate dt in floats; a wait of 0.5 s at 0.1 s per tick must end on the 5th tick.
_TIME_EPS = 1e-9


class Inverter(Decorator):
    """SUCCESS <-> FAILURE; RUNNING passes through."""

    def _tick(self) -> Status:
        status = self.child.tick()
        if status is SUCCESS:
            return FAILURE
        if status is FAILURE:
            return SUCCESS
        return status


class ForceSuccess(Decorator):
    """SUCCESS once the child finishes, whatever its result; RUNNING passes through."""

    def _tick(self) -> Status:
        return RUNNING if self.child.tick() is RUNNING else SUCCESS


class ForceFailure(Decorator):
    """FAILURE once the child finishes, whatever its result; RUNNING passes through."""

    def _tick(self) -> Status:
        return RUNNING if self.child.tick() is RUNNING else FAILURE


class Retry(Decorator):
    """Re-runs a failing child up to `num_attempts` times (-1: forever), one attempt per tick.

    Returns RUNNING between attempts; SUCCESS as soon as an attempt succeeds.
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("num_attempts", int, doc="attempts in all, including the first (-1: unlimited)"),
    )

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name, **kw)
        self.num_attempts: int = self.params["num_attempts"]
        if self.num_attempts == 0 or self.num_attempts < -1:
            raise NodeConfigError(f"Retry num_attempts must be >= 1 or -1, got {self.num_attempts}")
        self.attempts = 0

    def _tick(self) -> Status:
        status = self.child.tick()
        if status is FAILURE:
            self.attempts += 1
            if self.num_attempts < 0 or self.attempts < self.num_attempts:
                return RUNNING
            self.attempts = 0
            return FAILURE
        if status is SUCCESS:
            self.attempts = 0
        return status

    def _halt(self) -> None:
        self.attempts = 0
        super()._halt()

    def _reset_memory(self) -> None:
        self.attempts = 0


class Repeat(Decorator):
    """Runs a succeeding child `num_cycles` times (-1: forever), one cycle per tick.

    Returns RUNNING between cycles; FAILURE as soon as a cycle fails.
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("num_cycles", int, doc="successful cycles needed (-1: repeat until the child fails)"),
    )

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name, **kw)
        self.num_cycles: int = self.params["num_cycles"]
        if self.num_cycles == 0 or self.num_cycles < -1:
            raise NodeConfigError(f"Repeat num_cycles must be >= 1 or -1, got {self.num_cycles}")
        self.cycles = 0

    def _tick(self) -> Status:
        status = self.child.tick()
        if status is SUCCESS:
            self.cycles += 1
            if self.num_cycles < 0 or self.cycles < self.num_cycles:
                return RUNNING
            self.cycles = 0
            return SUCCESS
        if status is FAILURE:
            self.cycles = 0
        return status

    def _halt(self) -> None:
        self.cycles = 0
        super()._halt()

    def _reset_memory(self) -> None:
        self.cycles = 0


class Timeout(Decorator):
    """Halts the child and fails once `seconds` of clock time have passed since its first tick.

    The check is made at each tick, before the child is ticked.
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (Param("seconds", float, unit="s", doc="time allowed"),)

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name, **kw)
        self.seconds: float = self.params["seconds"]
        if not math.isfinite(self.seconds) or self.seconds < 0:
            raise NodeConfigError(f"Timeout seconds must be a finite number >= 0, got {self.seconds}")
        self._start: float | None = None

    def _tick(self) -> Status:
        now = self.clock.now()
        if self._start is None:
            self._start = now
        elif now - self._start >= self.seconds - _TIME_EPS:
            self._start = None
            self.child.halt()
            return FAILURE
        status = self.child.tick()
        if status is not RUNNING:
            self._start = None
        return status

    def _halt(self) -> None:
        self._start = None
        super()._halt()

    def _reset_memory(self) -> None:
        self._start = None


class Delay(Decorator):
    """Returns RUNNING for `seconds` of clock time, then ticks the child.

    The wait starts again after the child finishes or the node is halted.
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (Param("seconds", float, unit="s", doc="wait before the child"),)

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name, **kw)
        self.seconds: float = self.params["seconds"]
        if not math.isfinite(self.seconds) or self.seconds < 0:
            raise NodeConfigError(f"Delay seconds must be a finite number >= 0, got {self.seconds}")
        self._start: float | None = None
        self._waited = False

    def _tick(self) -> Status:
        if not self._waited:
            now = self.clock.now()
            if self._start is None:
                self._start = now
            if now - self._start < self.seconds - _TIME_EPS:
                return RUNNING
            self._waited = True
        status = self.child.tick()
        if status is not RUNNING:
            self._reset_memory()
        return status

    def _halt(self) -> None:
        self._reset_memory()
        super()._halt()

    def _reset_memory(self) -> None:
        self._start = None
        self._waited = False


class RunOnce(Decorator):
    """Runs the child until it finishes once; afterwards returns that result without ticking it."""

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name, **kw)
        self.result: Status | None = None

    def _tick(self) -> Status:
        if self.result is not None:
            return self.result
        status = self.child.tick()
        if status is not RUNNING:
            self.result = status
        return status

    def _reset_memory(self) -> None:
        self.result = None


class KeepRunningUntilFailure(Decorator):
    """RUNNING while the child succeeds or runs; FAILURE when it fails."""

    def _tick(self) -> Status:
        return FAILURE if self.child.tick() is FAILURE else RUNNING


_ABSENT = object()
_ELSE_STATUSES = {"FAILURE": FAILURE, "SUCCESS": SUCCESS, "RUNNING": RUNNING}


class Precondition(Decorator):
    """Ticks the child only if the `value` entry equals `equals`, else returns `else_status`.

    The check is made when the child starts, not again while it is RUNNING (BT.CPP v4).
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("equals", object, doc="the value the entry must have"),
        Param("else_status", str, "FAILURE", doc="status when the check fails",
              choices=("FAILURE", "SUCCESS", "RUNNING")),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (Port.input("value", object, "the entry that is checked"),)

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name, **kw)
        self.equals: Any = self.params["equals"]
        self.else_status: Status = _ELSE_STATUSES[self.params["else_status"]]

    def _tick(self) -> Status:
        if self.child.status is not RUNNING:
            value = self.read("value", _ABSENT)
            if value is _ABSENT or not (value == self.equals or str(value) == str(self.equals)):
                return self.else_status
        return self.child.tick()


class SubTree(Decorator):
    """A subtree instance: its child runs in its own blackboard scope.

    `remap` maps local entry -> parent entry; `autoremap` shares every name with the parent scope.
    """

    free_remap: ClassVar[bool] = True
    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("autoremap", bool, False, doc="share every entry name with the parent scope"),
    )

    def _tick(self) -> Status:
        return self.child.tick()
