"""Node status values shared by every node, observer and log."""

from __future__ import annotations

import enum


class Status(enum.Enum):
    """Result of ticking a node; IDLE means not ticked since its last reset or halt."""

    IDLE = "IDLE"
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"

    @property
    def is_done(self) -> bool:
        """True for SUCCESS and FAILURE."""
        return self in (Status.SUCCESS, Status.FAILURE)
