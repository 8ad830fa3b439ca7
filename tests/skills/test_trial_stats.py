"""Trial statistics: the Wilson interval and the summary line."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from trees.trial import random_fault_plan, success_line, summarize, wilson_interval
from trees.wiring import RunReport


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 100)
    assert math.isclose(lo, 0.0215, abs_tol=5e-4) and math.isclose(hi, 0.1118, abs_tol=5e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0


@given(st.integers(1, 400), st.data())
def test_wilson_interval_contains_the_rate(n, data):
    k = data.draw(st.integers(0, n))
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def report(success: bool, seed: int) -> RunReport:
    return RunReport("m", seed, success, "SUCCESS" if success else "FAILURE", "finished", 7 if success else 2, 7,
                     7 if success else 2, 60.0 + seed, 10.0, 0, 5.0, {"grasp": 1}, {"grasp/slip": 1}, [], [], 0, 0,
                     0, None)


def test_summary_and_last_line():
    stats = summarize("full", [report(True, 0), report(True, 2), report(False, 1)])
    assert stats.successes == 2 and stats.verified_successes == 2
    assert stats.robot_time_median == 61.0
    assert stats.failure_kinds == {"grasp/slip": 3}
    assert success_line(stats) == "success 2/3 (66.7%, Wilson 95% 20.8-93.9)"


def test_random_fault_plans_name_a_known_fault():
    from drivers.faults import FAULT_KINDS, FaultPlan

    for seed in range(30):
        plan = random_fault_plan(np.random.default_rng(seed))
        assert plan[0]["fault"] in FAULT_KINDS
        FaultPlan.from_config(plan)


def test_random_arm_and_camera_faults_wait_for_the_build():
    # Counted from the start, they all fired inside the opening calibration's joint moves and captures.
    for seed in range(60):
        when = random_fault_plan(np.random.default_rng(seed))[0]["when"]
        if isinstance(when, dict) and when["event"] in ("move_joint", "capture"):
            assert when["after"] == "grip"
            assert when["event"] == "capture" or 0.0 <= when["delay"] <= 0.8


def test_append_report_writes_one_json_line_per_trial(tmp_path):
    import json

    from trees.trial import append_report

    path = tmp_path / "trials.jsonl"
    append_report(path, "full", report(True, 3))
    append_report(path, "guard_off", report(False, 4))
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    assert [(r["configuration"], r["seed"], r["success"]) for r in rows] == [("full", 3, True), ("guard_off", 4, False)]
    assert rows[1]["failure_kinds"] == {"grasp/slip": 1}


def test_the_tables_count_trials_and_successes_per_injected_fault():
    from dataclasses import replace

    from trees.trial import format_tables

    reports = [replace(report(True, 0), faults=["grasp_slip"]), replace(report(False, 1), faults=["grasp_slip"]),
               replace(report(True, 2), faults=["pose_noise"]), report(True, 3)]
    stats = summarize("full", reports)
    assert stats.by_fault == {"(none fired)": (1, 1), "grasp_slip": (2, 1), "pose_noise": (1, 1)}
    text = format_tables([stats])
    assert "recovery per injected fault" in text
    assert any(line.split() == ["grasp_slip", "2", "1", "1"] for line in text.splitlines())
    assert summarize("nofault", [report(True, 0)]).by_fault == {}


def test_a_failed_run_names_its_lost_pieces():
    from trees.wiring import lost_pieces
    from world_model.state import PieceEstimate, PieceLocation, PlacedPiece, WorldModel

    world = WorldModel()
    world.assembly.placed.append(PlacedPiece("V", ((0, 0, 0),), 1.0))
    for letter, location in (("L", PieceLocation.UNKNOWN), ("T", PieceLocation.ON_TABLE), ("V", PieceLocation.PLACED)):
        world.pieces.estimates[letter] = PieceEstimate(letter, np.zeros((4, 3)), np.eye(6), 12.5, location)
    assert lost_pieces(world) == ["L: not seen since 12.5 s", "Z: never seen", "A: never seen", "B: never seen",
                                  "P: never seen"]
