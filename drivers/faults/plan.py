"""Fault plans: a list of `{when, fault, params}` entries, from a mission's `faults:` section or built in code.

`when` is one of
- a number, or `{at: t}`: the first moment the sim/wall clock reads >= t seconds;
- an event name, or `{event: NAME, count: n, delay: d}`: the n-th occurrence (default 1) of a driver event,
  d seconds later (default 0). Events: grip, open, move_joint, move_line, capture, detect, and transport
  (an arm motion command while the gripper holds an object; count 1 is the lift right after the grasp).
  `after: EVENT` counts only the occurrences after the first EVENT (e.g. `{event: move_joint, count: 3, after:
  grip}`: the third joint move once the first grip was made, so the fault lands in the build and not in the
  opening calibration, which makes 12-16 joint moves and captures).
`params` are per fault (see FAULT_KINDS); every entry fires once.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

# Fault kind -> (driver it acts on, the parameters it accepts with their defaults).
FAULT_KINDS: dict[str, tuple[str, dict[str, Any]]] = {
    "grasp_slip": ("gripper", {"loosen": 0.004}),
    "failed_grasp": ("gripper", {"count": 1}),
    "camera_blackout": ("camera", {"duration": 1.0}),
    "missed_detection": ("perception", {"piece": None, "count": 1}),
    "swapped_detection": ("perception", {"pieces": None, "count": 1}),
    "pose_noise": ("perception", {"sigma_position": 0.01, "sigma_angle": 0.0873, "duration": 1.0}),
    "ik_error": ("arm", {"count": 1}),
    "driver_error": ("arm", {"count": 1, "message": "injected driver error"}),
    "arm_timeout": ("arm", {"duration": float("inf")}),
    "knocked_piece": ("world", {"piece": None, "offset": 0.03, "yaw": 0.5}),
    "operator_stop": ("arm", {"duration": 5.0}),
}

EVENTS: tuple[str, ...] = ("grip", "open", "move_joint", "move_line", "capture", "detect", "transport")


class FaultPlanError(ValueError):
    """A fault plan entry that cannot be understood; the message names the entry and what was expected."""


@dataclass(frozen=True, slots=True)
class Trigger:
    """When a fault fires: at a time, or at the `count`-th occurrence of an event plus `delay` seconds."""

    at: float | None = None
    event: str | None = None
    count: int = 1
    delay: float = 0.0
    after: str | None = None  # count `event` only after the first occurrence of this event

    def describe(self) -> str:
        """Human-readable form for logs."""
        if self.at is not None:
            return f"at t={self.at:g} s"
        return (f"{self.event} #{self.count}" + (f" after {self.after}" if self.after else "")
                + (f" +{self.delay:g} s" if self.delay else ""))


@dataclass(frozen=True, slots=True)
class FaultSpec:
    """One plan entry: when it fires, which fault, its parameters (defaults filled in)."""

    when: Trigger
    fault: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def target(self) -> str:
        """The driver (or perception/world) the fault acts on."""
        return FAULT_KINDS[self.fault][0]


def _parse_when(raw: Any, where: str) -> Trigger:
    if isinstance(raw, bool):
        raise FaultPlanError(f"{where}: 'when' must be a time, an event name or a mapping, got {raw!r}")
    if isinstance(raw, int | float):
        return Trigger(at=float(raw))
    if isinstance(raw, str):
        raw = {"event": raw}
    if not isinstance(raw, Mapping):
        raise FaultPlanError(f"{where}: 'when' must be a time, an event name or a mapping, got {raw!r}")
    unknown = set(raw) - {"at", "event", "count", "delay", "after"}
    if unknown:
        raise FaultPlanError(f"{where}: unknown 'when' keys {sorted(unknown)}; expected at, event, count, delay, after")
    if ("at" in raw) == ("event" in raw):
        raise FaultPlanError(f"{where}: 'when' needs exactly one of 'at' (seconds) or 'event' ({', '.join(EVENTS)})")
    if "at" in raw:
        if not isinstance(raw["at"], int | float) or isinstance(raw["at"], bool):
            raise FaultPlanError(f"{where}: 'at' must be a number of seconds, got {raw['at']!r}")
        return Trigger(at=float(raw["at"]))
    event = raw["event"]
    if event not in EVENTS:
        raise FaultPlanError(f"{where}: unknown event {event!r}; expected one of {', '.join(EVENTS)}")
    count = raw.get("count", 1)
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise FaultPlanError(f"{where}: 'count' must be an integer >= 1, got {count!r}")
    delay = raw.get("delay", 0.0)
    if not isinstance(delay, int | float) or isinstance(delay, bool) or delay < 0:
        raise FaultPlanError(f"{where}: 'delay' must be a number of seconds >= 0, got {delay!r}")
    after = raw.get("after")
    if after is not None and after not in EVENTS:
        raise FaultPlanError(f"{where}: unknown 'after' event {after!r}; expected one of {', '.join(EVENTS)}")
    return Trigger(event=event, count=count, delay=float(delay), after=after)


def parse_entry(raw: Any, where: str = "fault") -> FaultSpec:
    """One `{when, fault, params}` mapping -> FaultSpec, with the fault's default parameters filled in."""
    if not isinstance(raw, Mapping):
        raise FaultPlanError(f"{where}: expected a mapping with 'when', 'fault' and optional 'params', got {raw!r}")
    unknown = set(raw) - {"when", "fault", "params"}
    if unknown:
        raise FaultPlanError(f"{where}: unknown keys {sorted(unknown)}; expected when, fault, params")
    for key in ("when", "fault"):
        if key not in raw:
            raise FaultPlanError(f"{where}: missing '{key}'")
    fault = raw["fault"]
    if not isinstance(fault, str) or fault not in FAULT_KINDS:
        raise FaultPlanError(f"{where}: unknown fault {fault!r}; expected one of {', '.join(FAULT_KINDS)}")
    params = raw.get("params") or {}
    if not isinstance(params, Mapping):
        raise FaultPlanError(f"{where}: 'params' must be a mapping, got {params!r}")
    defaults = FAULT_KINDS[fault][1]
    unknown = set(params) - set(defaults)
    if unknown:
        allowed = ", ".join(defaults) or "none"
        raise FaultPlanError(f"{where}: fault {fault!r} has no parameters {sorted(unknown)}; allowed: {allowed}")
    for key, value in params.items():
        _check_param(fault, key, value, defaults[key], where)
    return FaultSpec(_parse_when(raw["when"], where), fault, {**defaults, **params})


def _check_param(fault: str, key: str, value: Any, default: Any, where: str) -> None:
    def bad(expected: str) -> FaultPlanError:
        return FaultPlanError(f"{where}: {fault} parameter '{key}' must be {expected}, got {value!r}")

    is_number = isinstance(value, int | float) and not isinstance(value, bool)
    if key == "piece":
        if value is not None and not isinstance(value, str):
            raise bad("a piece letter")
    elif key == "pieces":
        if value is not None and not (isinstance(value, list | tuple) and len(value) == 2
                                      and all(isinstance(v, str) for v in value)):
            raise bad("a list of two piece letters")
    elif key == "message":
        if not isinstance(value, str):
            raise bad("a string")
    elif key == "count":
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise bad("an integer >= 1")
    elif isinstance(default, int | float) and (not is_number or value < 0):
        raise bad("a number >= 0")


@dataclass(frozen=True, slots=True)
class FaultPlan:
    """An ordered list of fault specs."""

    entries: tuple[FaultSpec, ...] = ()

    @classmethod
    def from_config(cls, raw: Sequence[Any] | None, source: str = "faults") -> FaultPlan:
        """Parse a mission's `faults:` list (list of dicts); `source` names it in error messages."""
        if raw is None:
            return cls(())
        if isinstance(raw, str | bytes) or not isinstance(raw, Sequence):
            raise FaultPlanError(f"{source}: expected a list of fault entries, got {type(raw).__name__}")
        return cls(tuple(parse_entry(item, f"{source}[{i}]") for i, item in enumerate(raw)))

    @classmethod
    def of(cls, *entries: FaultSpec | Mapping[str, Any]) -> FaultPlan:
        """A plan built in code from specs or `{when, fault, params}` dicts."""
        return cls(tuple(e if isinstance(e, FaultSpec) else parse_entry(e, f"fault[{i}]")
                         for i, e in enumerate(entries)))
