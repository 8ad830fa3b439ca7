"""Ports every skill shares and the helper that records a failure in the world model's taxonomy."""

from __future__ import annotations

from skills.nodes.cell import Cell
from skills.recovery import Symptom, classify
from trees.engine import Node, Port
from world_model.failures import Failure
from world_model.state import (
    AssemblySection,
    FailuresSection,
    MapSection,
    OperatorSection,
    PiecesSection,
    PlanSection,
    RobotSection,
)

# The `cell` entry (drivers and services) is provided by trees.wiring; optional so `soma validate` passes
# without it, and a node that needs it fails with a clear message when it is missing.
CELL = Port.input("cell", Cell, "driver interfaces, observer, command channel, settings", optional=True)
ASSEMBLY_IN = Port.input("assembly", AssemblySection, "target figure and placed pieces")
ASSEMBLY_IO = Port.inout("assembly", AssemblySection, "target figure and placed pieces")
PIECES_IN = Port.input("pieces", PiecesSection, "piece estimates")
PIECES_IO = Port.inout("pieces", PiecesSection, "piece estimates")
ROBOT_IN = Port.input("robot", RobotSection, "measured robot state")
MAP_IN = Port.input("map", MapSection, "point map, camera extrinsics and the measured table height")
MAP_IO = Port.inout("map", MapSection, "point map and camera extrinsics")
PLAN_IO = Port.inout("plan", PlanSection, "current placement, grasp and trajectory")
OPERATOR_IO = Port.inout("operator", OperatorSection, "the operator's last command")
FAILURES_IO = Port.inout("failures", FailuresSection, "failure history")


class CellMissing(RuntimeError):
    """A skill was ticked without the `cell` entry (the mission was not built by trees.wiring)."""


def cell_of(node: Node) -> Cell:
    """The run's Cell, or CellMissing with a clear message."""
    cell = node.read("cell", None)
    if cell is None:
        raise CellMissing(f"{node.type_name} needs the 'cell' entry: run the mission with `soma run` "
                          f"(trees.wiring builds it), not a bare tree")
    return cell


def report(node: Node, code: str, message: str, piece: str | None = None) -> Failure:
    """Classify a symptom, append it to world.failures (as the pending failure) and return it."""
    failures: FailuresSection = node.read("failures")
    failure = classify(Symptom(code, node.path, message, piece), node.clock.now())
    failures.record(failure)
    return failure
