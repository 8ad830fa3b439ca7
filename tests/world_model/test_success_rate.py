"""The one Wilson interval every report uses (policy eval, trials, log failure tables)."""

import pytest

from learned_policy.evaluation import wilson_interval as policy_wilson
from logs.inspection import wilson_interval as logs_wilson
from trees.trial import wilson_interval as trial_wilson
from world_model.success_rate import wilson_interval


def test_known_values_and_exact_edges():
    assert wilson_interval(3, 10) == pytest.approx((0.10779, 0.60322), abs=1e-5)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(10, 10)[1] == 1.0 and wilson_interval(0, 10)[0] == 0.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
    assert wilson_interval(50, 100, confidence=0.99)[0] < wilson_interval(50, 100)[0]


def test_every_report_uses_the_same_interval():
    assert policy_wilson is logs_wilson is trial_wilson is wilson_interval
