"""The blackboard: one flat store of entries, with subtree scopes resolved to flat keys when a tree is built.

Scoping follows BehaviorTree.CPP v4: a subtree has its own scope; an entry name inside it refers to that
scope unless the subtree remaps it to a parent entry, uses autoremap, or writes it as `@name` (the root
scope). Entries provided from outside (the world-model sections the runner keeps up to date) are global:
every scope sees them under their own name.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any


class BlackboardError(RuntimeError):
    """A node read an entry that is not there, or wrote one it did not declare or of the wrong type."""


ROOT_PREFIX = "@"


@dataclass(slots=True)
class Scope:
    """Name resolution of one subtree instance: `prefix` makes its local keys unique in the flat store."""

    prefix: str = ""
    parent: Scope | None = None
    remap: dict[str, str] = field(default_factory=dict)
    autoremap: bool = False

    def resolve(self, key: str, global_keys: frozenset[str] | set[str] = frozenset()) -> str:
        """The flat key that `key`, written inside this scope, refers to."""
        if key.startswith(ROOT_PREFIX):
            return key[len(ROOT_PREFIX) :]
        if self.parent is None:
            return key
        if key in self.remap:
            return self.parent.resolve(self.remap[key], global_keys)
        if self.autoremap or key in global_keys:
            return self.parent.resolve(key, global_keys)
        return f"{self.prefix}:{key}"


class Blackboard:
    """Flat key-value store shared by the nodes of one tree; `values` is the dict nodes read directly."""

    def __init__(self, initial: Mapping[str, Any] | None = None) -> None:
        self.values: dict[str, Any] = dict(initial or {})

    def get(self, key: str, default: Any = None) -> Any:
        """The value of `key`, or `default` when it was never written."""
        return self.values.get(key, default)

    def __getitem__(self, key: str) -> Any:
        try:
            return self.values[key]
        except KeyError:
            raise BlackboardError(f"blackboard entry '{key}' has not been written yet") from None

    def set(self, key: str, value: Any) -> None:
        """Write an entry from outside the tree (the runner updates world-model sections this way)."""
        self.values[key] = value

    __setitem__ = set

    def __contains__(self, key: object) -> bool:
        return key in self.values

    def __iter__(self) -> Iterator[str]:
        return iter(self.values)

    def __len__(self) -> int:
        return len(self.values)

    def snapshot(self) -> dict[str, Any]:
        """A shallow copy of every entry."""
        return dict(self.values)
