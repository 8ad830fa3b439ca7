"""The fault injector: watches driver events and the clock, fires each plan entry once, keeps the active
faults the wrappers consult, and reports every injected fault to its observers as a FaultEvent."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from drivers.clock import Clock
from drivers.faults.plan import FaultPlan, FaultSpec
from world_model.failures import FaultEvent
from world_model.puzzle.pieces import PIECE_LETTERS


class FaultObserver(Protocol):
    """Anything told about injected faults (the run logger, a test)."""

    def on_fault(self, event: FaultEvent) -> None: ...


class Disturbable(Protocol):
    """A world that can knock a piece (the simulation backend)."""

    def disturb_piece(self, letter: str, offset: tuple[float, float, float], yaw: float = 0.0) -> None: ...


@dataclass
class ActiveFault:
    """A fired fault still in effect: until a time, and/or for a number of uses."""

    spec: FaultSpec
    until: float
    remaining: int | None


class FaultInjector:
    """Fires the plan's faults at their triggers; the wrappers ask it which faults are active."""

    def __init__(self, plan: FaultPlan, clock: Clock, world: Disturbable | None = None, seed: int = 0) -> None:
        self.plan = plan
        self.clock = clock
        self.world = world
        self.rng = np.random.default_rng(seed)
        self.fired: list[FaultEvent] = []
        self._observers: list[FaultObserver] = []
        self._waiting: list[FaultSpec] = list(plan.entries)
        self._pending: list[tuple[float, FaultSpec]] = []  # event seen, delay running
        self._active: list[ActiveFault] = []
        self._counts: dict[str, int] = {}
        self._counts_after: dict[int, int] = {}  # id(spec) -> occurrences of its event since its `after` event
        self._actions: dict[str, Any] = {}  # fault kind -> callable(spec) -> detail, set by the wrappers
        for spec in plan.entries:
            if spec.fault == "knocked_piece" and world is None:
                raise ValueError("fault plan: 'knocked_piece' needs a world that can move pieces (the sim backend)")

    def add_observer(self, observer: FaultObserver) -> None:
        """Report every injected fault to `observer.on_fault(event)`."""
        self._observers.append(observer)

    def set_action(self, fault: str, action) -> None:
        """Register what firing `fault` does right away (`action(spec) -> detail`); used by the wrappers."""
        self._actions[fault] = action

    def notify(self, event: str) -> None:
        """A driver event happened: count it, and fire or schedule the entries it triggers."""
        seen_before = dict(self._counts)
        self._counts[event] = self._counts.get(event, 0) + 1
        now = self.clock.now()
        for spec in list(self._waiting):
            trigger = spec.when
            if trigger.event != event:
                continue
            if trigger.after is None:
                count = self._counts[event]
            elif seen_before.get(trigger.after, 0) >= 1:
                count = self._counts_after[id(spec)] = self._counts_after.get(id(spec), 0) + 1
            else:
                continue
            if count == trigger.count:
                self._waiting.remove(spec)
                self._pending.append((now + trigger.delay, spec))
        self.poll()

    def poll(self) -> None:
        """Fire everything whose time has come; drop faults that ran out."""
        now = self.clock.now()
        for spec in list(self._waiting):
            if spec.when.at is not None and now >= spec.when.at:
                self._waiting.remove(spec)
                self._fire(spec, now)
        for due, spec in list(self._pending):
            if now >= due:
                self._pending.remove((due, spec))
                self._fire(spec, now)
        self._active = [a for a in self._active if now < a.until and (a.remaining is None or a.remaining > 0)]

    def active(self, fault: str) -> ActiveFault | None:
        """The active fault of this kind, if any (does not use it up)."""
        self.poll()
        return next((a for a in self._active if a.spec.fault == fault), None)

    def consume(self, fault: str) -> ActiveFault | None:
        """The active fault of this kind, using up one of its counted uses."""
        found = self.active(fault)
        if found is not None and found.remaining is not None:
            found.remaining -= 1
        return found

    def end(self, fault: str) -> None:
        """End an active fault early (e.g. the operator releases the stop)."""
        self._active = [a for a in self._active if a.spec.fault != fault]

    def _fire(self, spec: FaultSpec, now: float) -> None:
        params = spec.params
        duration = float(params.get("duration", float("inf") if "count" in params else 0.0))
        remaining = int(params["count"]) if "count" in params else None
        self._active.append(ActiveFault(spec, now + duration if duration else float("inf"), remaining))
        detail = f"triggered {spec.when.describe()}"
        if spec.fault == "knocked_piece":
            detail += "; " + self._knock(spec)
        action = self._actions.get(spec.fault)
        if action is not None:
            detail += "; " + action(spec)
        if spec.fault in ("knocked_piece", "grasp_slip"):
            self.end(spec.fault)  # instantaneous
        event = FaultEvent(time=now, fault=spec.fault, target=spec.target, params=dict(params), detail=detail)
        self.fired.append(event)
        for observer in self._observers:
            observer.on_fault(event)

    def _knock(self, spec: FaultSpec) -> str:
        letter = spec.params.get("piece") or str(self.rng.choice(PIECE_LETTERS))
        angle = self.rng.uniform(-np.pi, np.pi)
        dist = float(spec.params["offset"])
        offset = (dist * np.cos(angle), dist * np.sin(angle), 0.0)
        self.world.disturb_piece(letter, offset, float(spec.params["yaw"]))
        return f"piece {letter} moved by ({offset[0]:+.3f}, {offset[1]:+.3f}) m, turned {spec.params['yaw']:+.2f} rad"
