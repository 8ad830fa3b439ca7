"""Declarations a node type makes: its parameters (`Param`) and its blackboard ports (`Port`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal


class _Required:
    """Marker type of `REQUIRED`: a parameter without a default."""

    _instance: _Required | None = None

    def __new__(cls) -> _Required:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


class NodeConfigError(ValueError):
    """A node was given parameters, ports or children it cannot work with."""


class ParamError(NodeConfigError):
    """One parameter is unknown, missing or of the wrong type; `param` names it."""

    def __init__(self, message: str, param: str, found: str = "", expected: str = "") -> None:
        super().__init__(message)
        self.param = param
        self.found = found
        self.expected = expected


def type_label(kind: type | tuple[type, ...]) -> str:
    """Human name of a parameter or port type (`float`, `int | str`, `any`)."""
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " | ".join("any" if k is object else getattr(k, "__name__", str(k)) for k in kinds)


def describe_value(value: Any) -> str:
    """Short description of a found value for error messages: its type and a truncated repr."""
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


@dataclass(frozen=True, slots=True)
class Param:
    """One parameter of a node type: name, accepted type(s), default (or REQUIRED), unit, doc, choices."""

    name: str
    type: type | tuple[type, ...] = object
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""
    choices: tuple[Any, ...] | None = None

    @property
    def required(self) -> bool:
        """True when the parameter has no default."""
        return self.default is REQUIRED

    def coerce(self, value: Any) -> Any:
        """The value checked against type and choices (ints are accepted for floats); raises ParamError."""
        kinds = self.type if isinstance(self.type, tuple) else (self.type,)
        ok = False
        for kind in kinds:
            if kind is object:
                ok = True
            elif kind is float and isinstance(value, int) and not isinstance(value, bool):
                value, ok = float(value), True
            elif kind is int and isinstance(value, bool):
                continue
            elif isinstance(value, kind):
                ok = True
            if ok:
                break
        if not ok and not (value is None and self.default is None):
            expected = type_label(self.type) + (f" ({self.unit})" if self.unit else "")
            raise ParamError(
                f"parameter '{self.name}' has the wrong type",
                self.name,
                found=describe_value(value),
                expected=expected,
            )
        if self.choices is not None and value not in self.choices:
            raise ParamError(
                f"parameter '{self.name}' has a value outside its choices",
                self.name,
                found=repr(value),
                expected=" | ".join(repr(c) for c in self.choices),
            )
        return value


PortDirection = Literal["in", "out", "inout"]


@dataclass(frozen=True, slots=True)
class Port:
    """One blackboard entry a node type reads ("in"), writes ("out") or both ("inout").

    `key` is the default blackboard entry (the port name when empty); missions may remap it.
    An optional input may be absent at load time (the node handles a missing entry itself).
    """

    name: str
    direction: PortDirection = "in"
    type: type | tuple[type, ...] = object
    doc: str = ""
    key: str = ""
    optional: bool = False

    @classmethod
    def input(cls, name: str, type: type | tuple[type, ...] = object, doc: str = "", **kw: Any) -> Port:
        """An input port."""
        return cls(name, "in", type, doc, **kw)

    @classmethod
    def output(cls, name: str, type: type | tuple[type, ...] = object, doc: str = "", **kw: Any) -> Port:
        """An output port."""
        return cls(name, "out", type, doc, **kw)

    @classmethod
    def inout(cls, name: str, type: type | tuple[type, ...] = object, doc: str = "", **kw: Any) -> Port:
        """A port the node both reads and writes."""
        return cls(name, "inout", type, doc, **kw)

    @property
    def reads(self) -> bool:
        """True for "in" and "inout" ports."""
        return self.direction != "out"

    @property
    def writes(self) -> bool:
        """True for "out" and "inout" ports."""
        return self.direction != "in"

    @property
    def default_key(self) -> str:
        """The blackboard entry used when the mission does not remap this port."""
        return self.key or self.name


def resolve_params(schema: tuple[Param, ...], given: Mapping[str, Any], owner: str) -> dict[str, Any]:
    """Given values checked against `schema`, with defaults filled in; raises ParamError on any problem."""
    known = {p.name: p for p in schema}
    for key in given:
        if key not in known:
            expected = ", ".join(known) if known else "no parameters"
            raise ParamError(f"{owner} has no parameter '{key}'", key, found=repr(key), expected=expected)
    resolved: dict[str, Any] = {}
    for param in schema:
        if param.name in given:
            resolved[param.name] = param.coerce(given[param.name])
        elif param.required:
            raise ParamError(
                f"{owner} needs parameter '{param.name}'",
                param.name,
                found="nothing",
                expected=type_label(param.type) + (f" ({param.unit})" if param.unit else ""),
            )
        else:
            resolved[param.name] = param.default
    return resolved
