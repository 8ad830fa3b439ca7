"""`BehaviorTree`: owns a root node, the clock, the blackboard and the observers; ticks and halts it."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from trees.engine.blackboard import Blackboard, Scope
from trees.engine.decorators import SubTree
from trees.engine.events import TickEvent
from trees.engine.node import Node, NodeKind
from trees.engine.status import Status


class MonotonicClock:
    """Default clock of a tree nobody gave one: seconds since creation, from time.monotonic."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        """Seconds since construction."""
        return time.monotonic() - self._t0


@dataclass(frozen=True, slots=True)
class NodeInfo:
    """Static description of one node, as loggers and renderers need it (no live objects)."""

    id: int
    parent_id: int | None
    name: str
    path: str
    type_name: str
    kind: NodeKind
    depth: int
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class BlackboardProblem:
    """A read no node or outside provider satisfies, or a type mismatch between writer and reader."""

    node: Node
    port: str
    key: str
    message: str


def unique_child_names(names: Iterable[str]) -> list[str]:
    """Sibling names made unique: the second 'Sequence' becomes 'Sequence#2', and so on."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        count = seen.get(name, 0) + 1
        seen[name] = count
        out.append(name if count == 1 else f"{name}#{count}")
    return out


class BehaviorTree:
    """A tree of nodes with stable pre-order ids, slash-joined paths and resolved blackboard keys.

    `global_keys` are entries every subtree scope sees under their own name (world-model sections).
    """

    def __init__(
        self,
        root: Node,
        *,
        clock: Any = None,
        blackboard: Blackboard | None = None,
        global_keys: Iterable[str] = (),
        name: str = "",
    ) -> None:
        self.root = root
        self.name = name or root.name
        self.clock = clock if clock is not None else MonotonicClock()
        self.blackboard = blackboard if blackboard is not None else Blackboard()
        self.global_keys = frozenset(global_keys)
        self.tick_count = 0
        self._change_listeners: list = []
        self._tick_listeners: list = []
        self._observers: list = []
        self._nodes: list[Node] = []
        self._depths: list[int] = []
        self._attach(root, None, Scope(), 0)
        self._by_path = {node.path: node for node in self._nodes}
        self._by_name: dict[str, list[Node]] = {}
        for node in self._nodes:
            self._by_name.setdefault(node.name, []).append(node)

    def _attach(self, node: Node, parent: Node | None, scope: Scope, depth: int) -> None:
        if node._tree is not None:
            raise ValueError(f"node '{node.name}' already belongs to a tree")
        node._tree = self
        node.id = len(self._nodes)
        node.parent = parent
        self._nodes.append(node)
        self._depths.append(depth)
        node._listeners = self._change_listeners
        node._values = self.blackboard.values
        for port in node.declared_ports():
            key = scope.resolve(node.remap.get(port.name, port.default_key), self.global_keys)
            if port.reads:
                node._in_keys[port.name] = key
            if port.writes:
                node._out_keys[port.name] = key
                node._out_types[port.name] = port.type
        if isinstance(node, SubTree):
            scope = Scope(node.path, scope, dict(node.remap), bool(node.params["autoremap"]))
        for child, unique in zip(node.children, unique_child_names(c.name for c in node.children), strict=True):
            child.name = unique
            child.path = f"{node.path}/{unique}"
            self._attach(child, node, scope, depth + 1)

    # -- ticking -------------------------------------------------------------------------------------
    def tick(self) -> Status:
        """Tick the root once; tell tick observers; return the root's status."""
        self.tick_count += 1
        status = self.root.tick()
        if self._tick_listeners:
            event = TickEvent(self.tick_count, self.clock.now(), status)
            for listener in self._tick_listeners:
                listener(event)
        return status

    def halt(self) -> None:
        """Halt every RUNNING node (each exactly once); finished and IDLE nodes keep their status."""
        self.root.halt()

    def reset(self) -> None:
        """Halt, then set every node IDLE and clear all node memory (the blackboard is kept)."""
        self.root.reset()

    @property
    def status(self) -> Status:
        """The root's status."""
        return self.root.status

    # -- observers -----------------------------------------------------------------------------------
    def add_observer(self, observer: Any) -> None:
        """Attach an object with `on_status_change(StatusChange)` and/or `on_tick(TickEvent)`."""
        if observer in self._observers:
            return
        self._observers.append(observer)
        if callable(getattr(observer, "on_status_change", None)):
            self._change_listeners.append(observer.on_status_change)
        if callable(getattr(observer, "on_tick", None)):
            self._tick_listeners.append(observer.on_tick)

    def remove_observer(self, observer: Any) -> None:
        """Detach an observer added before; unknown observers are ignored."""
        if observer not in self._observers:
            return
        self._observers.remove(observer)
        for listeners, attr in ((self._change_listeners, "on_status_change"), (self._tick_listeners, "on_tick")):
            method = getattr(observer, attr, None)
            if method is not None and method in listeners:
                listeners.remove(method)

    @property
    def observers(self) -> tuple[Any, ...]:
        """The attached observers."""
        return tuple(self._observers)

    # -- structure -----------------------------------------------------------------------------------
    def __iter__(self) -> Iterator[Node]:
        return iter(self._nodes)

    def __len__(self) -> int:
        return len(self._nodes)

    def node(self, name_or_path: str) -> Node:
        """The node with this path, or with this name if exactly one node has it; KeyError otherwise."""
        node = self._by_path.get(name_or_path)
        if node is not None:
            return node
        matches = self._by_name.get(name_or_path, [])
        if len(matches) == 1:
            return matches[0]
        if matches:
            paths = ", ".join(n.path for n in matches)
            raise KeyError(f"name '{name_or_path}' is ambiguous: {paths}")
        raise KeyError(f"no node named '{name_or_path}' in tree '{self.name}'")

    def node_by_id(self, node_id: int) -> Node:
        """The node with this id."""
        return self._nodes[node_id]

    def status_of(self, name_or_path: str) -> Status:
        """Current status of one node (by path, or by a name that is unique)."""
        return self.node(name_or_path).status

    def statuses(self) -> dict[int, Status]:
        """Current status of every node by id."""
        return {node.id: node.status for node in self._nodes}

    def structure(self) -> tuple[NodeInfo, ...]:
        """Pre-order description of every node (ids, parents, names, paths, types, params)."""
        return tuple(
            NodeInfo(
                id=node.id,
                parent_id=node.parent.id if node.parent is not None else None,
                name=node.name,
                path=node.path,
                type_name=node.type_name,
                kind=node.kind,
                depth=depth,
                params=dict(node.params),
            )
            for node, depth in zip(self._nodes, self._depths, strict=True)
        )

    # -- blackboard checks ---------------------------------------------------------------------------
    def check_blackboard(self, provided: Mapping[str, Any] = ()) -> list[BlackboardProblem]:
        """Reads that nothing satisfies: no node writes the entry, it is not `provided` (name -> type)
        and not already on the blackboard; and reads whose declared type the writer's type contradicts."""
        provided = dict(provided)
        writers: dict[str, list[tuple[Node, Any]]] = {}
        for node in self._nodes:
            for port in node.declared_ports():
                if port.writes:
                    writers.setdefault(node._out_keys[port.name], []).append((node, port.type))
        problems: list[BlackboardProblem] = []
        for node in self._nodes:
            for port in node.declared_ports():
                if not port.reads or port.writes:
                    continue
                key = node._in_keys[port.name]
                sources: list[Any] = [t for _, t in writers.get(key, [])]
                if key in provided:
                    sources.append(provided[key])
                if key in self.blackboard:
                    value = self.blackboard.get(key)
                    sources.append(object if value is None else type(value))
                if not sources:
                    if not port.optional:
                        problems.append(BlackboardProblem(node, port.name, key, "nothing writes or provides it"))
                    continue
                for source in sources:
                    if not _types_compatible(source, port.type):
                        problems.append(
                            BlackboardProblem(
                                node, port.name, key,
                                f"it is written as {_name(source)} but read as {_name(port.type)}",
                            )
                        )
                        break
        return problems


def _name(kind: Any) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " | ".join(getattr(k, "__name__", str(k)) for k in kinds)


def _types_compatible(source: Any, target: Any) -> bool:
    """A writer's type fits a reader's when every source class is a subclass of some target class."""
    sources = source if isinstance(source, tuple) else (source,)
    targets = target if isinstance(target, tuple) else (target,)
    if object in targets or object in sources:
        return True
    for s in sources:
        if not isinstance(s, type):
            return True
        if not any(isinstance(t, type) and issubclass(s, t) for t in targets):
            if not (s is int and float in targets):
                return False
    return True
