"""Node base classes: leaves (conditions, synchronous and stateful actions), control nodes and decorators.

`Node.tick()` is the one entry point: it runs the subclass's `_tick()`, records the status and tells the
tree's status-change listeners only when the status actually changed. Statuses are sticky: a node shows
its last result until it is ticked again, halted (RUNNING -> IDLE) or reset.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar, Literal

from trees.engine.blackboard import BlackboardError
from trees.engine.events import StatusChange
from trees.engine.schema import NodeConfigError, Param, Port, resolve_params
from trees.engine.status import Status

if TYPE_CHECKING:
    from trees.engine.tree import BehaviorTree

IDLE = Status.IDLE
RUNNING = Status.RUNNING
SUCCESS = Status.SUCCESS
FAILURE = Status.FAILURE

NodeKind = Literal["condition", "action", "control", "decorator"]

_MISSING: Any = object()
_NO_LISTENERS: tuple = ()


def _fast_status_change_factory() -> Any:
    """StatusChange(...) without the frozen-dataclass __init__ (about half its cost): the slots are set
    through their descriptors. Falls back to the constructor if the event's fields ever change."""
    names = [f.name for f in dataclasses.fields(StatusChange)]
    if names != ["node_id", "path", "old", "new", "time"] or "__slots__" not in StatusChange.__dict__:
        return StatusChange
    new = object.__new__
    set_id, set_path, set_old, set_new, set_time = (getattr(StatusChange, n).__set__ for n in names)

    def make(node_id: int, path: str, old: Status, status: Status, time: float) -> StatusChange:
        event = new(StatusChange)
        set_id(event, node_id)
        set_path(event, path)
        set_old(event, old)
        set_new(event, status)
        set_time(event, time)
        return event

    return make


_make_change = _fast_status_change_factory()


class NodeTickError(RuntimeError):
    """A node raised while it was ticked or halted; `path` names it and `__cause__` is the original error."""

    def __init__(self, path: str, cause: BaseException) -> None:
        super().__init__(f"node '{path}' raised {type(cause).__name__}: {cause}")
        self.path = path
        self.cause = cause


class Node:
    """Base of every node: name, parameters, port remapping, status and the link to its tree."""

    PARAMS: ClassVar[tuple[Param, ...]] = ()
    PORTS: ClassVar[tuple[Port, ...]] = ()
    kind: ClassVar[NodeKind] = "action"
    type_name: ClassVar[str] = "Node"
    min_children: ClassVar[int] = 0
    max_children: ClassVar[int | None] = 0
    # SubTree remaps entry names of its scope, not ports, so its remap keys are free.
    free_remap: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "type_name" not in cls.__dict__:
            cls.type_name = cls.__name__

    def __init__(self, name: str | None = None, *, remap: Mapping[str, str] | None = None, **params: Any):
        self.name: str = name if name else self.type_name
        if not isinstance(self.name, str) or "/" in self.name:
            raise NodeConfigError(f"{self.type_name}: a node name is a string without '/', got {self.name!r}")
        self.params: dict[str, Any] = resolve_params(self.PARAMS, params, self.type_name)
        self.remap: dict[str, str] = dict(remap or {})
        for port, key in self.remap.items():
            if not isinstance(port, str) or not isinstance(key, str) or not key:
                raise NodeConfigError(f"{self.type_name}: remap needs port -> entry names, got {port!r}: {key!r}")
        if not self.free_remap:
            known = {p.name for p in self.PORTS}
            for port in self.remap:
                if port not in known:
                    raise NodeConfigError(f"{self.type_name} has no port '{port}'")
        # Ports a substitute stands in for (declared writes of the node it replaced).
        self.extra_ports: tuple[Port, ...] = ()
        self.status: Status = IDLE
        self.children: list[Node] = []
        self.id: int = -1
        self.parent: Node | None = None
        self.path: str = self.name
        self._tree: BehaviorTree | None = None
        self._listeners: list | tuple = _NO_LISTENERS
        self._values: dict[str, Any] = {}
        self._in_keys: dict[str, str] = {}
        self._out_keys: dict[str, str] = {}
        self._out_types: dict[str, type | tuple[type, ...]] = {}

    # -- the tick path -------------------------------------------------------------------------------
    def tick(self) -> Status:
        """Tick this node once and return its new status."""
        try:
            status = self._tick()
        except NodeTickError:
            raise
        except Exception as exc:
            raise NodeTickError(self.path, exc) from exc
        if status is not self.status:
            self._set_status(status)
        return status

    def _tick(self) -> Status:
        raise NotImplementedError

    def _set_status(self, new: Status) -> None:
        old = self.status
        self.status = new
        listeners = self._listeners
        if listeners:
            event = _make_change(self.id, self.path, old, new, self._tree.clock.now())
            for listener in listeners:
                listener(event)

    def halt(self) -> None:
        """Stop a RUNNING node (and its RUNNING descendants) and set it IDLE; a no-op otherwise."""
        if self.status is RUNNING:
            try:
                self._halt()
            except NodeTickError:
                raise
            except Exception as exc:
                raise NodeTickError(self.path, exc) from exc
            self._set_status(IDLE)

    def _halt(self) -> None:
        """Subclass hook: stop work in progress (children are halted by the control-node base)."""

    def reset(self) -> None:
        """Halt if running, forget all memory (indices, counters) and go IDLE, recursively."""
        self.halt()
        for child in self.children:
            child.reset()
        self._reset_memory()
        if self.status is not IDLE:
            self._set_status(IDLE)

    def _reset_memory(self) -> None:
        """Subclass hook: clear internal state kept between ticks."""

    @property
    def parent_id(self) -> int | None:
        """Id of the parent node (None for the root)."""
        return self.parent.id if self.parent is not None else None

    # -- context: clock and blackboard ---------------------------------------------------------------
    @property
    def tree(self) -> BehaviorTree:
        """The tree this node belongs to."""
        if self._tree is None:
            raise RuntimeError(f"node '{self.name}' is not part of a BehaviorTree")
        return self._tree

    @property
    def clock(self) -> Any:
        """The tree's clock (anything with `now()` in seconds)."""
        return self.tree.clock

    def declared_ports(self) -> tuple[Port, ...]:
        """The type's ports plus any it stands in for after a substitution."""
        return self.PORTS + self.extra_ports

    def read(self, port: str, default: Any = _MISSING) -> Any:
        """Value of the entry behind input port `port`; `default` when not written yet (else raises)."""
        try:
            key = self._in_keys[port]
        except KeyError:
            raise BlackboardError(f"node '{self.path}' reads undeclared port '{port}'") from None
        try:
            return self._values[key]
        except KeyError:
            if default is not _MISSING:
                return default
            raise BlackboardError(
                f"node '{self.path}' reads '{key}' (port '{port}') before anything wrote it"
            ) from None

    def write(self, port: str, value: Any) -> None:
        """Write `value` to the entry behind output port `port`; undeclared ports or wrong types raise."""
        try:
            key = self._out_keys[port]
        except KeyError:
            raise BlackboardError(f"node '{self.path}' writes undeclared port '{port}'") from None
        kind = self._out_types[port]
        if kind is not object and not isinstance(value, kind):
            raise BlackboardError(
                f"node '{self.path}' writes {type(value).__name__} to '{key}' (port '{port}'), "
                f"which is declared as {getattr(kind, '__name__', kind)}"
            )
        self._values[key] = value

    def __repr__(self) -> str:
        return f"<{self.type_name} '{self.path}' {self.status.value}>"


class Condition(Node):
    """A leaf that answers a question: implement `check() -> bool`; never RUNNING."""

    kind: ClassVar[NodeKind] = "condition"

    def check(self) -> bool:
        """True for SUCCESS, False for FAILURE."""
        raise NotImplementedError

    def _tick(self) -> Status:
        return SUCCESS if self.check() else FAILURE


class SyncAction(Node):
    """A leaf that finishes within its tick: implement `execute() -> Status` (SUCCESS or FAILURE)."""

    def execute(self) -> Status:
        """Do the work and return SUCCESS or FAILURE."""
        raise NotImplementedError

    def _tick(self) -> Status:
        status = self.execute()
        if status is RUNNING or status is IDLE:
            raise ValueError(f"SyncAction.execute must return SUCCESS or FAILURE, got {status}")
        return status


class StatefulAction(Node):
    """A long action: `on_start()` on the first tick, `on_running()` while RUNNING, `on_halted()` if halted."""

    def on_start(self) -> Status:
        """Start the work; return RUNNING, or SUCCESS/FAILURE if it finished at once."""
        raise NotImplementedError

    def on_running(self) -> Status:
        """Check on the work started earlier."""
        raise NotImplementedError

    def on_halted(self) -> None:
        """Stop the work in progress (the arm stops, the gripper holds)."""

    def _tick(self) -> Status:
        status = self.on_running() if self.status is RUNNING else self.on_start()
        if status is IDLE:
            raise ValueError(f"{self.type_name} returned IDLE from a tick")
        return status

    def _halt(self) -> None:
        self.on_halted()


class ControlNode(Node):
    """A node with children; `_halt` halts every RUNNING child."""

    kind: ClassVar[NodeKind] = "control"
    min_children: ClassVar[int] = 1
    max_children: ClassVar[int | None] = None

    def __init__(self, *children: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(name, **kw)
        count = len(children)
        if count < self.min_children or (self.max_children is not None and count > self.max_children):
            raise NodeConfigError(
                f"{self.type_name} takes {child_count_text(self.min_children, self.max_children)}, "
                f"found {count}"
            )
        for child in children:
            if not isinstance(child, Node):
                raise NodeConfigError(f"{self.type_name}: child {child!r} is not a Node")
        self.children = list(children)

    def _halt(self) -> None:
        for child in self.children:
            child.halt()

    def halt_children(self, start: int = 0) -> None:
        """Halt the RUNNING children from index `start` on."""
        children = self.children
        for i in range(start, len(children)):
            children[i].halt()


class Decorator(ControlNode):
    """A control node with exactly one child, `self.child`."""

    kind: ClassVar[NodeKind] = "decorator"
    min_children: ClassVar[int] = 1
    max_children: ClassVar[int | None] = 1

    def __init__(self, child: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(child, name=name, **kw)
        self.child = child


def child_count_text(low: int, high: int | None) -> str:
    """'exactly 1 child', 'at least 1 child', '2 to 3 children' ..."""
    if high == low:
        return f"exactly {low} child" + ("" if low == 1 else "ren")
    if high is None:
        return f"at least {low} child" + ("" if low == 1 else "ren")
    return f"{low} to {high} children"
