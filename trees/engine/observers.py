"""Ready-made observers: a base with no-op hooks and a recorder that keeps every event (tests use it)."""

from __future__ import annotations

from trees.engine.events import StatusChange, TickEvent


class BaseObserver:
    """An observer that ignores everything; subclass it and override the hooks you need."""

    def on_status_change(self, event: StatusChange) -> None:
        """Called once per actual status change."""

    def on_tick(self, event: TickEvent) -> None:
        """Called after each tick of the root."""


class StatusRecorder(BaseObserver):
    """Keeps every status change and tick event in order."""

    def __init__(self) -> None:
        self.changes: list[StatusChange] = []
        self.ticks: list[TickEvent] = []

    def on_status_change(self, event: StatusChange) -> None:
        """Record the change."""
        self.changes.append(event)

    def on_tick(self, event: TickEvent) -> None:
        """Record the tick."""
        self.ticks.append(event)

    def transitions(self, path: str) -> list[tuple[str, str]]:
        """(old, new) status names of one node's changes, in order."""
        return [(e.old.value, e.new.value) for e in self.changes if e.path == path]
