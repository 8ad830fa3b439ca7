"""A learned placement choice reaches the log with its Q value, mask size and best alternatives."""

from __future__ import annotations

import math

from trees.run_log import decision_record
from world_model.state import PlacementChoice


def test_learned_choice_carries_q_mask_and_candidates_into_the_record():
    cells = ((0, 0, 0), (1, 0, 0), (0, 1, 0))  # V flat in the corner
    choice = PlacementChoice("V", cells, "dqn", 12, q_value=1.25, mask_size=40, candidates=((12, 1.25), (30, 0.5)))
    record = decision_record(choice)
    assert (record.q_value, record.mask_size) == (1.25, 40)
    assert record.candidates == ((12, 1.25), (30, 0.5))


def test_exact_choice_has_no_q_value():
    record = decision_record(PlacementChoice("V", ((0, 0, 0), (1, 0, 0), (0, 1, 0)), "exact"))
    assert math.isnan(record.q_value) and record.mask_size == 0
