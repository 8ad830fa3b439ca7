"""Built-in leaves: constant results, and the scripted leaf tests and fault plans inject failures with."""

from __future__ import annotations

from typing import Any, ClassVar

from trees.engine.node import FAILURE, RUNNING, SUCCESS, Node, NodeKind
from trees.engine.schema import NodeConfigError, Param, Port
from trees.engine.status import Status


class AlwaysSuccess(Node):
    """Returns SUCCESS on every tick (BT.CPP AlwaysSuccess)."""

    kind: ClassVar[NodeKind] = "action"

    def _tick(self) -> Status:
        return SUCCESS


class AlwaysFailure(Node):
    """Returns FAILURE on every tick (BT.CPP AlwaysFailure)."""

    def _tick(self) -> Status:
        return FAILURE


class AlwaysRunning(Node):
    """Returns RUNNING on every tick until halted (ours; a stand-in for an action that never finishes)."""

    def _tick(self) -> Status:
        return RUNNING


_STATUS_NAMES = {"RUNNING": RUNNING, "SUCCESS": SUCCESS, "FAILURE": FAILURE}


def parse_statuses(values: Any) -> tuple[Status, ...]:
    """Statuses from names like ['RUNNING', 'success']; raises NodeConfigError on anything else."""
    if isinstance(values, str) or not isinstance(values, (list, tuple)) or not values:
        raise NodeConfigError(f"statuses must be a non-empty list of RUNNING/SUCCESS/FAILURE, got {values!r}")
    out = []
    for value in values:
        if isinstance(value, Status) and value in _STATUS_NAMES.values():
            out.append(value)
            continue
        name = value.upper() if isinstance(value, str) else None
        if name not in _STATUS_NAMES:
            raise NodeConfigError(f"statuses: {value!r} is not one of RUNNING, SUCCESS, FAILURE")
        out.append(_STATUS_NAMES[name])
    return tuple(out)


class Scripted(Node):
    """A leaf whose status on its k-th tick is `statuses[k]`; after the list it holds the last or repeats.

    The script counts the leaf's own ticks since it was built (halts do not rewind it). It records the
    clock time of every tick and halt, and on each SUCCESS writes the values in `writes` to its ports.
    """

    # A stand-in keeps the remapping of the node it replaced, so any port name is accepted.
    free_remap: ClassVar[bool] = True

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("statuses", list, doc="status of each tick, e.g. [RUNNING, RUNNING, SUCCESS]"),
        Param("after", str, "hold", doc="when the list is used up: hold the last status or repeat the list",
              choices=("hold", "repeat")),
        Param("writes", dict, None, doc="port -> value written on each SUCCESS (for stand-ins)"),
    )

    def __init__(self, name: str | None = None, **kw: Any) -> None:
        super().__init__(name, **kw)
        self.script: tuple[Status, ...] = parse_statuses(self.params["statuses"])
        self.repeat: bool = self.params["after"] == "repeat"
        self.writes: dict[str, Any] = dict(self.params["writes"] or {})
        for port in self.writes:
            if not isinstance(port, str) or not port:
                raise NodeConfigError(f"Scripted writes: port names must be strings, got {port!r}")
        self.tick_times: list[float] = []
        self.halt_times: list[float] = []

    @property
    def tick_count(self) -> int:
        """How many times this leaf was ticked."""
        return len(self.tick_times)

    @property
    def halt_count(self) -> int:
        """How many times this leaf was halted while RUNNING."""
        return len(self.halt_times)

    def declared_ports(self) -> tuple[Port, ...]:
        """Stand-in ports plus one output port per entry in `writes` not already declared."""
        ports = self.PORTS + self.extra_ports
        names = {p.name for p in ports}
        return ports + tuple(Port.output(n) for n in self.writes if n not in names)

    def _tick(self) -> Status:
        index = len(self.tick_times)
        self.tick_times.append(self._now())
        script = self.script
        if index >= len(script):
            index = index % len(script) if self.repeat else len(script) - 1
        status = script[index]
        if status is SUCCESS and self.writes:
            for port, value in self.writes.items():
                self.write(port, value)
        return status

    def _halt(self) -> None:
        self.halt_times.append(self._now())

    def _now(self) -> float:
        tree = self._tree
        return tree.clock.now() if tree is not None else float("nan")
