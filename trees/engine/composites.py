"""Control nodes with BehaviorTree.CPP v4 semantics (see trees/engine/README.md for every choice)."""

from __future__ import annotations

from typing import Any, ClassVar

from trees.engine.node import FAILURE, RUNNING, SUCCESS, ControlNode, Node
from trees.engine.schema import NodeConfigError, Param, Port
from trees.engine.status import Status


class Sequence(ControlNode):
    """Ticks children in order until one fails; resumes at the RUNNING child; restarts after FAILURE."""

    def __init__(self, *children: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(*children, name=name, **kw)
        self._index = 0

    def _tick(self) -> Status:
        children = self.children
        i = self._index
        n = len(children)
        while i < n:
            status = children[i].tick()
            if status is SUCCESS:
                i += 1
            elif status is RUNNING:
                self._index = i
                return RUNNING
            else:
                self._index = 0
                return FAILURE
        self._index = 0
        return SUCCESS

    def _halt(self) -> None:
        self._index = 0
        super()._halt()

    def _reset_memory(self) -> None:
        self._index = 0


class SequenceWithMemory(Sequence):
    """Like Sequence, but after FAILURE or a halt it resumes at the same child; only SUCCESS rewinds it."""

    def _tick(self) -> Status:
        children = self.children
        i = self._index
        n = len(children)
        while i < n:
            status = children[i].tick()
            if status is SUCCESS:
                i += 1
            else:
                self._index = i
                return status
        self._index = 0
        return SUCCESS

    def _halt(self) -> None:
        ControlNode._halt(self)


class ReactiveSequence(ControlNode):
    """Ticks every child from the first on each tick; a RUNNING or FAILED child halts the ones after it."""

    def _tick(self) -> Status:
        children = self.children
        for i, child in enumerate(children):
            status = child.tick()
            if status is not SUCCESS:
                self.halt_children(i + 1)
                return status
        return SUCCESS


class Fallback(ControlNode):
    """Ticks children in order until one succeeds; resumes at the RUNNING child; restarts after SUCCESS."""

    def __init__(self, *children: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(*children, name=name, **kw)
        self._index = 0

    def _tick(self) -> Status:
        children = self.children
        i = self._index
        n = len(children)
        while i < n:
            status = children[i].tick()
            if status is FAILURE:
                i += 1
            elif status is RUNNING:
                self._index = i
                return RUNNING
            else:
                self._index = 0
                return SUCCESS
        self._index = 0
        return FAILURE

    def _halt(self) -> None:
        self._index = 0
        super()._halt()

    def _reset_memory(self) -> None:
        self._index = 0


class ReactiveFallback(ControlNode):
    """Ticks every child from the first on each tick; a RUNNING or successful child halts the ones after it."""

    def _tick(self) -> Status:
        children = self.children
        for i, child in enumerate(children):
            status = child.tick()
            if status is not FAILURE:
                self.halt_children(i + 1)
                return status
        return FAILURE


def resolve_threshold(value: int, count: int, what: str) -> int:
    """A Parallel threshold: negative counts from the end (-1 = all children, -2 = all but one)."""
    resolved = count + value + 1 if value < 0 else value
    if not 0 <= resolved <= count:
        raise NodeConfigError(f"Parallel {what} {value} does not fit {count} children")
    return resolved


class Parallel(ControlNode):
    """Ticks every unfinished child each tick; stops as soon as the outcome is decided.

    SUCCESS at `success_count` successes, FAILURE at `failure_count` failures or once success is out of
    reach; the children still running are halted at once.
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("success_count", int, -1, doc="successes needed (negative: all but n-1, so -1 = all)"),
        Param("failure_count", int, 1, doc="failures that fail the node (negative as for success_count)"),
    )

    def __init__(self, *children: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(*children, name=name, **kw)
        n = len(self.children)
        self.success_threshold = resolve_threshold(self.params["success_count"], n, "success_count")
        self.failure_threshold = resolve_threshold(self.params["failure_count"], n, "failure_count")
        self._pending: list[Node] = list(self.children)
        self._successes = 0
        self._failures = 0

    def _tick(self) -> Status:
        # Finished children keep their result and are skipped: iterate only over the pending ones.
        pending = self._pending
        finished: list[Node] | None = None
        for child in pending:
            status = child.tick()
            if status is RUNNING:
                continue
            if finished is None:
                finished = []
            finished.append(child)
            if status is SUCCESS:
                self._successes += 1
                if self._successes >= self.success_threshold:
                    return self._finish(SUCCESS)
            else:
                self._failures += 1
                if (self._failures >= self.failure_threshold
                        or self._failures > len(self.children) - self.success_threshold):
                    return self._finish(FAILURE)
        if finished is not None:
            self._pending = [child for child in pending if child not in finished]
        if self._successes >= self.success_threshold:
            return self._finish(SUCCESS)
        return RUNNING

    def _finish(self, status: Status) -> Status:
        self.halt_children()
        self._reset_memory()
        return status

    def _halt(self) -> None:
        super()._halt()
        self._reset_memory()

    def _reset_memory(self) -> None:
        self._pending = list(self.children)
        self._successes = 0
        self._failures = 0


class IfThenElse(ControlNode):
    """If child 0 succeeds run child 1, else child 2 (FAILURE without one); no re-check while running.

    The condition is ticked until it finishes; the chosen branch then runs to completion.
    """

    min_children: ClassVar[int] = 2
    max_children: ClassVar[int | None] = 3

    def __init__(self, *children: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(*children, name=name, **kw)
        self._branch = 0

    def _tick(self) -> Status:
        if self._branch == 0:
            condition = self.children[0].tick()
            if condition is RUNNING:
                return RUNNING
            if condition is SUCCESS:
                self._branch = 1
            elif len(self.children) == 3:
                self._branch = 2
            else:
                return FAILURE
        status = self.children[self._branch].tick()
        if status is not RUNNING:
            self._branch = 0
        return status

    def _halt(self) -> None:
        self._branch = 0
        super()._halt()

    def _reset_memory(self) -> None:
        self._branch = 0


class WhileDoElse(ControlNode):
    """Reactive IfThenElse: the condition (child 0) is re-ticked every tick.

    A change of its answer halts the branch that was running before the other one is ticked.
    """

    min_children: ClassVar[int] = 2
    max_children: ClassVar[int | None] = 3

    def _tick(self) -> Status:
        children = self.children
        condition = children[0].tick()
        if condition is RUNNING:
            return RUNNING
        if condition is SUCCESS:
            if len(children) == 3:
                children[2].halt()
            return children[1].tick()
        children[1].halt()
        if len(children) == 3:
            return children[2].tick()
        return FAILURE


class Switch(ControlNode):
    """Ticks the child whose case equals the `variable` entry; the last child is the default.

    Cases compare as values, then as strings. A change of case halts the child that was running.
    """

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("cases", list, doc="case values, one per child except the last (the default)"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (Port.input("variable", object, "the value switched on"),)
    min_children: ClassVar[int] = 2

    def __init__(self, *children: Node, name: str | None = None, **kw: Any) -> None:
        super().__init__(*children, name=name, **kw)
        self.cases: list[Any] = list(self.params["cases"])
        if len(self.cases) + 1 != len(self.children):
            raise NodeConfigError(
                f"Switch with {len(self.cases)} cases takes {len(self.cases) + 1} children "
                f"(one per case and a default), found {len(self.children)}"
            )
        self._active = -1

    def case_index(self, value: Any) -> int:
        """Index of the child for `value` (the default child when no case matches)."""
        for i, case in enumerate(self.cases):
            if value == case or str(value) == str(case):
                return i
        return len(self.cases)

    def _tick(self) -> Status:
        index = self.case_index(self.read("variable", None))
        if self._active >= 0 and self._active != index:
            self.children[self._active].halt()
        status = self.children[index].tick()
        self._active = index if status is RUNNING else -1
        return status

    def _halt(self) -> None:
        self._active = -1
        super()._halt()

    def _reset_memory(self) -> None:
        self._active = -1
