"""Failure classification and remedy choice."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from skills.recovery import (
    SYMPTOMS,
    RecoveryBudget,
    Remedy,
    Symptom,
    choose_remedy,
    classify,
    misalignments_before,
    rejects_on_take_out,
)
from world_model.failures import FAILURE_KINDS, Failure, FailureCategory


@given(st.sampled_from(sorted(SYMPTOMS)))
def test_every_symptom_maps_into_the_taxonomy(code):
    failure = classify(Symptom(code, "tree/node", "why", "L"), 1.5)
    assert failure.kind in FAILURE_KINDS[failure.category]
    assert failure.time == 1.5 and failure.piece == "L"


def test_unknown_symptom_is_a_driver_error_and_keeps_its_code():
    failure = classify(Symptom("gremlins", "x", "odd"), 0.0)
    assert (failure.category, failure.kind) == (FailureCategory.EXECUTION, "driver_error")
    assert "gremlins" in failure.message


def f(code, piece="L"):
    return classify(Symptom(code, "n", "m", piece), 0.0)


def test_first_remedies_follow_the_category():
    assert choose_remedy(f("pose_uncertain"), []) is Remedy.REPERCEIVE
    assert choose_remedy(f("grasp_empty"), []) is Remedy.REGRASP
    assert choose_remedy(f("lost_in_transport"), []) is Remedy.REPERCEIVE
    assert choose_remedy(f("no_ik"), []) is Remedy.OTHER_PLACEMENT
    assert choose_remedy(f("misplaced"), [], piece_placed=True) is Remedy.TAKE_OUT
    assert choose_remedy(f("operator_stop"), []) is Remedy.WAIT_AND_RETRY


def test_repeated_failures_escalate_to_the_operator_then_give_up():
    history = [f("grasp_empty")] * 4
    assert choose_remedy(f("grasp_empty"), history) is Remedy.WAIT_FOR_OPERATOR
    alone = RecoveryBudget(operator_available=False)
    assert choose_remedy(f("grasp_empty"), history, alone) is Remedy.GIVE_UP
    assert choose_remedy(f("grasp_empty", "T"), history, alone) is Remedy.REGRASP
    assert choose_remedy(f("no_ik"), [f("no_ik", "V")] * 40) is Remedy.GIVE_UP


def test_no_legal_placement_looks_again_twice_then_escalates():
    first = f("no_legal_placement", None)
    alone = RecoveryBudget(operator_available=False)
    assert choose_remedy(first, []) is Remedy.REPERCEIVE
    assert choose_remedy(first, [first], alone) is Remedy.REPERCEIVE
    assert choose_remedy(first, [first, f("grasp_empty")], alone) is Remedy.REPERCEIVE
    assert choose_remedy(first, [first, f("grasp_empty"), first], alone) is Remedy.GIVE_UP
    assert choose_remedy(first, [first, first], RecoveryBudget()) is Remedy.WAIT_FOR_OPERATOR
    # Far apart (ten other failures between), a sequence failure is a fresh situation: look again.
    assert choose_remedy(first, [first, first, *[f("grasp_empty", "T")] * 10], alone) is Remedy.REPERCEIVE


def test_a_look_that_went_on_without_a_piece_spends_none_of_its_budget():
    missed = f("piece_not_seen", "V")
    assert choose_remedy(f("grasp_empty", "V"), [missed] * 6) is Remedy.REGRASP
    assert choose_remedy(f("grasp_empty", "V"), [f("grasp_empty", "V")] * 4) is Remedy.WAIT_FOR_OPERATOR


def test_the_run_budget_counts_handled_failures():
    history = [f("piece_not_seen", "V")] * 45
    assert choose_remedy(f("grasp_empty", "T"), history, handled=3) is Remedy.REGRASP
    assert choose_remedy(f("grasp_empty", "T"), history) is Remedy.GIVE_UP


def test_a_misplaced_piece_is_taken_out_twice_then_the_operator_decides():
    misplaced = f("misplaced", "L")
    assert choose_remedy(misplaced, [], piece_placed=True) is Remedy.TAKE_OUT
    assert choose_remedy(misplaced, [misplaced], piece_placed=True) is Remedy.TAKE_OUT
    assert choose_remedy(misplaced, [misplaced] * 2, piece_placed=True) is Remedy.WAIT_FOR_OPERATOR
    assert choose_remedy(misplaced, [f("misplaced", "T")] * 2, piece_placed=True) is Remedy.TAKE_OUT
    # Not in the assembly (it fell off on the way in): find it again.
    assert choose_remedy(misplaced, [], piece_placed=False) is Remedy.REPERCEIVE


def test_only_failures_that_can_move_placed_pieces_ask_for_a_recheck_of_the_assembly():
    from skills.recovery import disturbs_assembly

    def failure(category, kind):
        return Failure(1.0, category, kind, "root/x", "m", "V")

    assert disturbs_assembly(failure(FailureCategory.GRASP, "slip"))
    assert disturbs_assembly(failure(FailureCategory.EXECUTION, "driver_error"))
    assert disturbs_assembly(failure(FailureCategory.EXECUTION, "stop"))
    assert not disturbs_assembly(failure(FailureCategory.GRASP, "miss"))  # the piece stayed where it lay
    assert not disturbs_assembly(failure(FailureCategory.PERCEPTION, "missed"))
    assert not disturbs_assembly(failure(FailureCategory.PLACEMENT, "misaligned"))  # already a Verify's finding
    assert not disturbs_assembly(failure(FailureCategory.SEQUENCE, "no_legal_placement"))


def test_verify_reports_of_a_piece_gone_from_its_cells_are_told_from_a_piece_slightly_off():
    from skills.nodes.take_out import absent_from_cells

    assert absent_from_cells("piece L is not seen in the assembly")
    assert absent_from_cells("piece Z (placed earlier) is out of its cells: the views see through 60 % of its "
                             "visible planned surface; nothing of it is left within 12 mm of its cells")
    assert not absent_from_cells("piece Z is 9.7 mm off its cells")
    # The phrases are Verify's own wording: a rewording in skills/nodes/perceive.py must fail here.
    import inspect

    import skills.nodes.perceive as perceive
    from skills.nodes.take_out import ABSENT_PHRASES

    source = inspect.getsource(perceive)
    assert all(phrase in source for phrase in ABSENT_PHRASES)


def test_a_piece_found_off_its_cells_a_second_time_also_has_that_placement_forbidden():
    misplaced = f("misplaced", "L")
    assert not rejects_on_take_out(misplaced, [])
    assert not rejects_on_take_out(misplaced, [f("misplaced", "T"), f("grasp_empty", "L")])
    assert rejects_on_take_out(misplaced, [misplaced])
    assert misalignments_before(misplaced, [misplaced, f("misplaced", "T"), misplaced]) == 2
    assert not rejects_on_take_out(f("grasp_empty", "L"), [misplaced])
