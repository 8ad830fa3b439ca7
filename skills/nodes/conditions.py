"""Small conditions the trees need: is the assembly complete, is a piece uncertain, is it held, is the cell
stopped by the operator."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

from skills.nodes.base import ASSEMBLY_IN, FAILURES_IO, OPERATOR_IO, PIECES_IN, PLAN_IO, ROBOT_IN
from skills.nodes.look import estimate_sigmas
from trees.engine import Condition, Param, Port, register_node
from world_model.failures import Failure, FailureCategory
from world_model.state import AssemblySection, PieceLocation


@register_node
class AssemblyComplete(Condition):
    """SUCCESS when every cell of the target figure is filled."""

    PORTS: ClassVar[tuple[Port, ...]] = (ASSEMBLY_IN,)

    def check(self) -> bool:
        """Whether the assembly is complete."""
        return self.read("assembly").complete


def pieces_found_off(assembly: AssemblySection, history: Sequence[Failure]) -> list[str]:
    """The placed pieces a Verify reported off their cells after the last placement (a piece placed since was
    verified with the whole assembly, which clears earlier reports; a piece taken out and placed again has a later
    placement time): the build is not done while one is left, whatever the cells booked say."""
    if not assembly.placed:
        return []
    last = max(p.time for p in assembly.placed)
    placed = set(assembly.placed_letters)
    return sorted({f.piece for f in history if f.category is FailureCategory.PLACEMENT and f.kind == "misaligned"
                   and f.piece in placed and f.time >= last})


@register_node
class NoPieceFoundOff(Condition):
    """SUCCESS when no placed piece was reported off its cells since it was placed: with AssemblyComplete the
    tree's final check, so a run whose recovery gave up on a misplaced piece with all cells booked ends in FAILURE
    (trial seed 9025 in session 4 ended SUCCESS with 1 of 7 pieces within 6 mm of its cells)."""

    PORTS: ClassVar[tuple[Port, ...]] = (ASSEMBLY_IN, FAILURES_IO)

    def check(self) -> bool:
        """Whether every placed piece stands unchallenged by a later Verify."""
        return not pieces_found_off(self.read("assembly"), self.read("failures").history)


@register_node
class PieceUncertain(Condition):
    """SUCCESS when some piece still to place is unseen, lost, or known worse than the thresholds (its track's
    covariance predicted to now): put it before a Perceive to re-perceive only when needed."""

    PARAMS: ClassVar[tuple[Param, ...]] = (
        Param("max_position_sigma", float, 0.003, unit="m", doc="largest acceptable position std"),
        Param("max_rotation_sigma", float, 0.05, unit="rad", doc="largest acceptable rotation std"),
        Param("expected", int, 7, doc="pieces there should be"),
    )
    PORTS: ClassVar[tuple[Port, ...]] = (PIECES_IN, ASSEMBLY_IN)

    def check(self) -> bool:
        """Whether the piece estimates need another look."""
        pieces, assembly = self.read("pieces"), self.read("assembly")
        placed = set(assembly.placed_letters)
        if len(pieces.estimates) < self.params["expected"] and len(placed) < self.params["expected"]:
            missing = self.params["expected"] - len(set(pieces.estimates) | placed)
            if missing > 0:
                return True
        for letter, est in pieces.estimates.items():
            if letter in placed:
                continue
            if est.location is PieceLocation.UNKNOWN:
                return True
            # The tracks' covariance grows with the time since the piece was last seen (world_model.tracking).
            position_sigma, rotation_sigma = estimate_sigmas(est, self.clock.now())
            if position_sigma > self.params["max_position_sigma"] or rotation_sigma > self.params["max_rotation_sigma"]:
                return True
        return False


@register_node
class PieceInGripper(Condition):
    """SUCCESS when the gripper senses an object (from the measured robot state)."""

    PORTS: ClassVar[tuple[Port, ...]] = (ROBOT_IN,)

    def check(self) -> bool:
        """Whether an object is held."""
        return bool(self.read("robot").object_detected)


@register_node
class HasPlacement(Condition):
    """SUCCESS when a placement has been chosen for the current cycle."""

    PORTS: ClassVar[tuple[Port, ...]] = (PLAN_IO,)

    def check(self) -> bool:
        """Whether world.plan holds a placement."""
        return self.read("plan").placement is not None


@register_node
class OperatorStopped(Condition):
    """SUCCESS while the operator has the cell stopped."""

    PORTS: ClassVar[tuple[Port, ...]] = (OPERATOR_IO,)

    def check(self) -> bool:
        """Whether the last operator command was stop."""
        return bool(self.read("operator").stopped)


@register_node
class PiecesPlaced(Condition):
    """SUCCESS when at least `at_least` pieces are in the assembly (partial builds, tests, demos)."""

    PARAMS: ClassVar[tuple[Param, ...]] = (Param("at_least", int, 7, doc="pieces that must be placed"),)
    PORTS: ClassVar[tuple[Port, ...]] = (ASSEMBLY_IN,)

    def check(self) -> bool:
        """Whether enough pieces are placed."""
        return len(self.read("assembly").placed) >= self.params["at_least"]
