"""The failure taxonomy of DESIGN.md and the records of failures and injected faults a run produces."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any


class FailureCategory(enum.Enum):
    """Top-level category; each failure has exactly one."""

    PERCEPTION = "perception"
    GRASP = "grasp"
    PLANNING = "planning"
    PLACEMENT = "placement"
    EXECUTION = "execution"
    SEQUENCE = "sequence"


# The sub-kinds each category allows (DESIGN.md, "Failure taxonomy").
FAILURE_KINDS: dict[FailureCategory, tuple[str, ...]] = {
    FailureCategory.PERCEPTION: ("missed", "wrong_class", "pose_error"),
    FailureCategory.GRASP: ("miss", "slip", "drop"),
    FailureCategory.PLANNING: ("no_ik", "collision", "singularity", "limit"),
    FailureCategory.PLACEMENT: ("misaligned", "blocked"),
    FailureCategory.EXECUTION: ("timeout", "driver_error", "stop"),
    FailureCategory.SEQUENCE: ("no_legal_placement",),
}


@dataclass(frozen=True, slots=True)
class Failure:
    """One classified failure: when, which category and kind, where (node path or driver), and why."""

    time: float
    category: FailureCategory
    kind: str
    source: str
    message: str
    piece: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAILURE_KINDS[self.category]:
            allowed = ", ".join(FAILURE_KINDS[self.category])
            raise ValueError(f"failure kind {self.kind!r} is not a {self.category.value} kind ({allowed})")


@dataclass(frozen=True, slots=True)
class FaultEvent:
    """A fault the fault plan injected: when, which fault, on which driver, its parameters and a note."""

    time: float
    fault: str
    target: str
    params: dict[str, Any] = field(default_factory=dict)
    detail: str = ""
