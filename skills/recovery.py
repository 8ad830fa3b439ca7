"""Failure classification and remedy choice for the Recover skill, as pure functions.

`classify` maps what a skill saw (a `Symptom`: which step failed and why) to the taxonomy of
world_model.failures; `choose_remedy` picks what to do next from the failure and how often that piece and the
run have already been retried. Order of preference follows the cost of each remedy: look again (cheap),
grasp again, take the piece back out, choose another placement, and only then ask the operator.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from world_model.failures import Failure, FailureCategory

# Symptom codes skills report -> (category, kind). One place, so the taxonomy stays consistent.
SYMPTOMS: dict[str, tuple[FailureCategory, str]] = {
    "piece_not_seen": (FailureCategory.PERCEPTION, "missed"),
    "wrong_piece": (FailureCategory.PERCEPTION, "wrong_class"),
    "pose_uncertain": (FailureCategory.PERCEPTION, "pose_error"),
    "camera_no_data": (FailureCategory.PERCEPTION, "missed"),
    "grasp_empty": (FailureCategory.GRASP, "miss"),
    "lost_in_transport": (FailureCategory.GRASP, "slip"),
    "dropped": (FailureCategory.GRASP, "drop"),
    "no_ik": (FailureCategory.PLANNING, "no_ik"),
    "collision": (FailureCategory.PLANNING, "collision"),
    "singular": (FailureCategory.PLANNING, "singularity"),
    "joint_limit": (FailureCategory.PLANNING, "limit"),
    "not_graspable": (FailureCategory.PLANNING, "no_ik"),
    "misplaced": (FailureCategory.PLACEMENT, "misaligned"),
    "blocked": (FailureCategory.PLACEMENT, "blocked"),
    "arm_timeout": (FailureCategory.EXECUTION, "timeout"),
    "driver_error": (FailureCategory.EXECUTION, "driver_error"),
    "operator_stop": (FailureCategory.EXECUTION, "stop"),
    "no_legal_placement": (FailureCategory.SEQUENCE, "no_legal_placement"),
}


class Remedy(enum.Enum):
    """What Recover does about a failure."""

    REPERCEIVE = "re_perceive"
    REGRASP = "re_grasp"
    TAKE_OUT = "take_out"
    CLEAR_STAND = "clear_stand"  # the piece on the regrasp stand goes back to the table (the stand dead end)
    CLEAR_FOOTPRINT = "clear_footprint"  # a piece lying in the assembly's footprint goes to the staging area
    RELOCATE = "relocate"  # a piece no motion can be planned for where it lies goes to another staging spot
    RIGHT = "right_piece"  # a piece resting tilted is gripped across its level axis and set down square
    OTHER_PLACEMENT = "other_placement"
    WAIT_AND_RETRY = "wait_and_retry"  # an operator stop: wait until motion is allowed again, then go on
    WAIT_FOR_OPERATOR = "wait_for_operator"
    GIVE_UP = "give_up"


@dataclass(frozen=True, slots=True)
class Symptom:
    """What a skill observed when it failed: a code from SYMPTOMS, the node path, a message, the piece."""

    code: str
    source: str
    message: str
    piece: str | None = None


@dataclass(frozen=True, slots=True)
class RecoveryBudget:
    """How many times a remedy may be repeated before escalating."""

    per_piece: int = 4  # attempts on one piece before asking the operator
    per_run: int = 40  # failures handled in a run before giving up
    operator_available: bool = True
    sequence: int = 3  # no-legal-placement failures among the last SEQUENCE_WINDOW before asking the operator
    take_outs: int = 2  # times one piece is taken out and placed again before asking the operator


SEQUENCE_WINDOW = 10  # failures: repeated sequence failures this close together mean looking again does not help


def _counts_for_piece(f: Failure, failure: Failure) -> bool:
    # A piece not seen by a look that went on with the others (Perceive's non-fatal report) was never a
    # remedy's attempt on that piece, so it spends none of its budget.
    non_fatal_miss = f.category is FailureCategory.PERCEPTION and f.kind == "missed"
    return failure.piece is not None and f.piece == failure.piece and not non_fatal_miss


def classify(symptom: Symptom, time: float) -> Failure:
    """The taxonomy entry for a symptom; unknown codes are execution driver errors (never silently dropped)."""
    category, kind = SYMPTOMS.get(symptom.code, (FailureCategory.EXECUTION, "driver_error"))
    message = symptom.message if symptom.code in SYMPTOMS else f"[{symptom.code}] {symptom.message}"
    return Failure(time, category, kind, symptom.source, message, symptom.piece)


def _first_choice(failure: Failure, piece_placed: bool) -> Remedy:
    category, kind = failure.category, failure.kind
    if category is FailureCategory.PERCEPTION:
        return Remedy.REPERCEIVE
    if category is FailureCategory.GRASP:
        # A miss leaves the piece where it was (look again first); a slip or drop moved it somewhere.
        return Remedy.REGRASP if kind == "miss" else Remedy.REPERCEIVE
    if category is FailureCategory.PLANNING:
        return Remedy.OTHER_PLACEMENT
    if category is FailureCategory.PLACEMENT:
        return Remedy.TAKE_OUT if piece_placed else Remedy.REPERCEIVE
    if category is FailureCategory.EXECUTION:
        return Remedy.WAIT_AND_RETRY if kind == "stop" else Remedy.REPERCEIVE
    # No legal placement at all: a fresh look may change the picture; repeated, only the operator can help.
    return Remedy.REPERCEIVE


def choose_remedy(
    failure: Failure,
    history: Sequence[Failure],
    budget: RecoveryBudget = RecoveryBudget(),
    piece_placed: bool = False,
    placements_left: bool = True,
    handled: int | None = None,
) -> Remedy:
    """The remedy for `failure`, given the run's earlier failures (`history` excludes `failure` itself) and
    how many of them a remedy handled (`handled`, default all: the run's budget counts those)."""
    if (len(history) if handled is None else handled) + 1 > budget.per_run:
        return Remedy.GIVE_UP
    same_piece = sum(1 for f in history if _counts_for_piece(f, failure))
    remedy = _first_choice(failure, piece_placed)
    if failure.category is FailureCategory.SEQUENCE:
        recent = sum(1 for f in history[-SEQUENCE_WINDOW:] if f.category is FailureCategory.SEQUENCE)
        if recent + 1 >= budget.sequence:
            remedy = Remedy.WAIT_FOR_OPERATOR
    if remedy is Remedy.TAKE_OUT:
        # Placed again and still found off its cells: the measurement, not the placement, may be what is off.
        if misalignments_before(failure, history) + 1 > budget.take_outs:
            remedy = Remedy.WAIT_FOR_OPERATOR
    if remedy is Remedy.OTHER_PLACEMENT and not placements_left:
        remedy = Remedy.WAIT_FOR_OPERATOR
    if remedy is not Remedy.WAIT_FOR_OPERATOR and same_piece + 1 > budget.per_piece:
        remedy = Remedy.WAIT_FOR_OPERATOR
    if remedy is Remedy.WAIT_FOR_OPERATOR and not budget.operator_available:
        return Remedy.GIVE_UP
    return remedy


def misalignments_before(failure: Failure, history: Sequence[Failure]) -> int:
    """How often the piece of `failure` was found off its cells earlier in the run (`history` excludes it)."""
    return sum(1 for f in history if f.piece == failure.piece and f.category is FailureCategory.PLACEMENT
               and f.kind == "misaligned")


def rejects_on_take_out(failure: Failure, history: Sequence[Failure]) -> bool:
    """Whether taking this misplaced piece out should also forbid the placement it is in: it was found off its
    cells before, taken out and placed the same way again (seeds 7009, 7035: Z came to rest on the same spot,
    25-30 mm off, every time), so repeating that placement repeats the error; the chooser's relaxations still
    allow it again when nothing else is left."""
    return (failure.category is FailureCategory.PLACEMENT and failure.kind == "misaligned"
            and misalignments_before(failure, history) >= 1)


# Failures whose motion may have moved a placed piece: a piece that left the gripper (it may have fallen onto
# the built part), an arm stopped or failed mid-motion, an insertion blocked, a placement found off.
_DISTURBING = {(FailureCategory.GRASP, "slip"), (FailureCategory.GRASP, "drop"), (FailureCategory.EXECUTION, "stop"),
               (FailureCategory.EXECUTION, "driver_error"), (FailureCategory.EXECUTION, "timeout"),
               (FailureCategory.PLACEMENT, "blocked")}


def disturbs_assembly(failure: Failure) -> bool:
    """Whether a failure may have moved pieces already placed (so the assembly is checked before building on)."""
    return (failure.category, failure.kind) in _DISTURBING
