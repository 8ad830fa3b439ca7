"""Events the engine emits to its observers (the console printer and the MCAP logger are both observers)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from trees.engine.status import Status


@dataclass(frozen=True, slots=True)
class StatusChange:
    """One node changed status: `node_id` is unique in the tree, `path` is its slash-joined name path."""

    node_id: int
    path: str
    old: Status
    new: Status
    time: float


@dataclass(frozen=True, slots=True)
class TickEvent:
    """The root was ticked once: tick number (from 1), clock time and the root's resulting status."""

    tick: int
    time: float
    status: Status


class Observer(Protocol):
    """Receives engine events; both methods are optional in practice (see `trees.engine.observers`)."""

    def on_status_change(self, event: StatusChange) -> None: ...

    def on_tick(self, event: TickEvent) -> None: ...
