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


def test_append_report_writes_one_json_line_per_trial(tmp_path):
    import json

    from trees.trial import append_report

    path = tmp_path / "trials.jsonl"
    append_report(path, "full", report(True, 3))
    append_report(path, "guard_off", report(False, 4))
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    assert [(r["configuration"], r["seed"], r["success"]) for r in rows] == [("full", 3, True), ("guard_off", 4, False)]
    assert rows[1]["failure_kinds"] == {"grasp/slip": 1}
