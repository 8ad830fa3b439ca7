"""Fault plans from mission YAML / code: parsing, defaults, and clear errors."""

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from drivers.faults import FAULT_KINDS, FaultPlan, FaultPlanError, Trigger

MISSION = """
faults:
  - when: {event: transport, delay: 0.5}
    fault: grasp_slip
  - when: 12.5
    fault: camera_blackout
    params: {duration: 2.0}
  - when: grip
    fault: failed_grasp
  - when: {at: 3}
    fault: knocked_piece
    params: {piece: T}
  - when: {event: move_line, count: 2}
    fault: ik_error
"""


def test_a_missions_faults_section_parses_with_defaults():
    plan = FaultPlan.from_config(yaml.safe_load(MISSION)["faults"], source="mission.yaml")
    slip, blackout, failed, knock, ik = plan.entries
    assert slip.when == Trigger(event="transport", delay=0.5) and slip.params == {"loosen": 0.004}
    assert blackout.when == Trigger(at=12.5) and blackout.params["duration"] == 2.0
    assert failed.when == Trigger(event="grip") and failed.target == "gripper"
    assert knock.params == {"piece": "T", "offset": 0.03, "yaw": 0.5} and knock.target == "world"
    assert ik.when.count == 2 and ik.params["count"] == 1


def test_every_fault_kind_of_the_issue_exists():
    required = {"grasp_slip", "failed_grasp", "camera_blackout", "missed_detection", "swapped_detection",
                "pose_noise", "ik_error", "driver_error", "arm_timeout", "knocked_piece", "operator_stop"}
    assert required <= set(FAULT_KINDS)


@pytest.mark.parametrize(("entry", "message"), [
    ({"when": 1.0, "fault": "lightning"}, "unknown fault 'lightning'"),
    ({"fault": "grasp_slip"}, "missing 'when'"),
    ({"when": {"event": "dance"}, "fault": "grasp_slip"}, "unknown event 'dance'"),
    ({"when": {"at": 1, "event": "grip"}, "fault": "grasp_slip"}, "exactly one of 'at'"),
    ({"when": {"event": "grip", "count": 0}, "fault": "grasp_slip"}, "'count' must be an integer >= 1"),
    ({"when": 1.0, "fault": "grasp_slip", "params": {"strength": 3}}, "no parameters ['strength']"),
    ({"when": 1.0, "fault": "grasp_slip", "colour": 3}, "unknown keys ['colour']"),
    ("grasp_slip", "expected a mapping"),
    ({"when": {"event": "move_joint", "after": "lunch"}, "fault": "ik_error"}, "unknown 'after' event 'lunch'"),
])
def test_bad_entries_say_which_entry_and_what_was_expected(entry, message):
    with pytest.raises(FaultPlanError) as err:
        FaultPlan.from_config([{"when": 0.0, "fault": "operator_stop"}, entry], source="m.yaml")
    assert str(err.value).startswith("m.yaml[1]: ")
    assert message in str(err.value)


def test_after_counts_the_event_only_once_the_other_event_has_happened():
    # Calibration makes 12-16 joint moves and captures before the first grip: a fault meant for the build
    # counts from the first grip on.
    from drivers.clock import SimClock
    from drivers.faults import FaultInjector

    plan = FaultPlan.from_config([{"when": {"event": "move_joint", "count": 2, "after": "grip"}, "fault": "ik_error"}])
    assert plan.entries[0].when == Trigger(event="move_joint", count=2, after="grip")
    assert plan.entries[0].when.describe() == "move_joint #2 after grip"
    injector = FaultInjector(plan, SimClock())
    for _ in range(14):
        injector.notify("move_joint")
    assert injector.fired == []
    injector.notify("grip")
    injector.notify("move_joint")
    assert injector.fired == []
    injector.notify("move_joint")
    assert [e.fault for e in injector.fired] == ["ik_error"]
    assert "move_joint #2 after grip" in injector.fired[0].detail


def test_faults_section_must_be_a_list():
    with pytest.raises(FaultPlanError, match="expected a list"):
        FaultPlan.from_config({"when": 1, "fault": "grasp_slip"}, source="m.yaml")
    assert FaultPlan.from_config(None).entries == ()


_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
                       lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
                       max_leaves=8)


@given(st.lists(st.dictionaries(st.sampled_from(["when", "fault", "params", "x"]), _values, max_size=4), max_size=3))
def test_any_junk_is_either_parsed_or_rejected_with_a_plan_error(raw):
    try:
        plan = FaultPlan.from_config(raw)
    except FaultPlanError:
        return
    assert len(plan.entries) == len(raw)
