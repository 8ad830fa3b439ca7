"""The node registry: node types by name, each with its kind, parameter schema, ports and child count.

Packages that provide nodes (skills/) register them on import with `@register_node`; the mission
loader builds nodes by type name through the registry.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from trees.engine.node import ControlNode, Decorator, Node, NodeKind
from trees.engine.schema import NodeConfigError, Param, Port

N = TypeVar("N", bound=type[Node])


@dataclass(frozen=True, slots=True)
class NodeType:
    """One registered node type."""

    name: str
    cls: type[Node]

    @property
    def kind(self) -> NodeKind:
        """condition, action, control or decorator."""
        return self.cls.kind

    @property
    def params(self) -> tuple[Param, ...]:
        """The parameter schema."""
        return self.cls.PARAMS

    @property
    def ports(self) -> tuple[Port, ...]:
        """The blackboard ports."""
        return self.cls.PORTS

    @property
    def min_children(self) -> int:
        """Fewest children the type takes."""
        return self.cls.min_children

    @property
    def max_children(self) -> int | None:
        """Most children the type takes (None: no limit)."""
        return self.cls.max_children

    @property
    def doc(self) -> str:
        """First line of the class docstring."""
        return (self.cls.__doc__ or "").strip().splitlines()[0] if self.cls.__doc__ else ""

    def build(
        self,
        name: str | None = None,
        params: Mapping[str, Any] | None = None,
        remap: Mapping[str, str] | None = None,
        children: Sequence[Node] = (),
    ) -> Node:
        """A new node of this type; raises NodeConfigError (a ValueError) on bad params or children."""
        params = dict(params or {})
        if issubclass(self.cls, Decorator):
            if len(children) != 1:
                raise NodeConfigError(f"{self.name} takes exactly 1 child, found {len(children)}")
            node = self.cls(children[0], name, remap=remap, **params)
        elif issubclass(self.cls, ControlNode):
            node = self.cls(*children, name=name, remap=remap, **params)
        else:
            if children:
                raise NodeConfigError(f"{self.name} is a leaf and takes no children, found {len(children)}")
            node = self.cls(name, remap=remap, **params)
        return node


class NodeRegistry:
    """Node types by name."""

    def __init__(self) -> None:
        self._types: dict[str, NodeType] = {}

    def register(self, cls: type[Node], name: str | None = None, *, replace: bool = False) -> NodeType:
        """Register `cls` under `name` (default: its type_name); a taken name raises unless `replace`."""
        if not (isinstance(cls, type) and issubclass(cls, Node)):
            raise TypeError(f"register: {cls!r} is not a Node subclass")
        name = name or cls.type_name
        existing = self._types.get(name)
        if existing is not None and existing.cls is not cls and not replace:
            raise ValueError(f"node type '{name}' is already registered by {existing.cls.__qualname__}")
        # The first registration names the type; later ones are aliases.
        if not any(t.cls is cls for t in self._types.values()):
            cls.type_name = name
        node_type = NodeType(name, cls)
        self._types[name] = node_type
        return node_type

    def get(self, name: str) -> NodeType:
        """The type registered as `name`; KeyError (with suggestions) otherwise."""
        try:
            return self._types[name]
        except KeyError:
            hint = self.suggest(name)
            extra = f"; did you mean {', '.join(hint)}?" if hint else ""
            raise KeyError(f"unknown node type '{name}'{extra}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._types

    def __iter__(self) -> Iterator[NodeType]:
        return iter(self._types.values())

    def __len__(self) -> int:
        return len(self._types)

    def names(self) -> list[str]:
        """Every registered type name, sorted."""
        return sorted(self._types)

    def suggest(self, name: str, n: int = 3) -> list[str]:
        """Closest registered names (difflib), best first."""
        by_lower = {k.lower(): k for k in self._types}
        close = difflib.get_close_matches(name.lower(), list(by_lower), n=n, cutoff=0.5)
        return [by_lower[c] for c in close]

    def copy(self) -> NodeRegistry:
        """An independent registry with the same types (tests add types to a copy)."""
        other = NodeRegistry()
        other._types = dict(self._types)
        return other


REGISTRY = NodeRegistry()


def register_node(
    name_or_cls: str | type[Node] | None = None,
    *,
    registry: NodeRegistry | None = None,
    replace: bool = False,
) -> Any:
    """Class decorator: `@register_node` or `@register_node("Name")` adds the class to the registry."""
    target = registry if registry is not None else REGISTRY
    if isinstance(name_or_cls, type):
        target.register(name_or_cls, replace=replace)
        return name_or_cls

    def decorate(cls: N) -> N:
        target.register(cls, name_or_cls, replace=replace)
        return cls

    return decorate

