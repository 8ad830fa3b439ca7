"""Curriculum start states and automatic promotion."""

import numpy as np

from learned_policy.curriculum import Curriculum, cube_solutions, start_state
from learned_policy.masks import legal_mask
from world_model.puzzle.action_space import ACTION_BITS, ACTION_PIECE


def completable_in_agent_mode(occ: int, rem: int) -> bool:
    if rem == 0:
        return occ == (1 << 27) - 1
    for a in np.flatnonzero(legal_mask(occ, rem, -1)):
        if completable_in_agent_mode(occ | int(ACTION_BITS[a]), rem & ~(1 << int(ACTION_PIECE[a]))):
            return True
    return False


def test_solutions_table():
    table = cube_solutions()
    assert table.shape == (11520, 7)
    assert (ACTION_PIECE[table] == np.arange(7)).all()
    assert all(np.bitwise_or.reduce(ACTION_BITS[row].astype(np.int64)) == (1 << 27) - 1 for row in table[:50])


def test_level_start_states_remove_the_right_number_and_can_be_completed():
    rng = np.random.default_rng(0)
    for level, left in ((1, 2), (2, 3)):
        for _ in range(15):
            occ, rem = start_state(level, rng)
            assert bin(rem).count("1") == left
            sizes = sum(3 if p == 0 else 4 for p in range(7) if not rem >> p & 1)
            assert bin(occ).count("1") == sizes
            assert completable_in_agent_mode(occ, rem)
    assert start_state(3, rng) == (0, 127)
    assert start_state(3, rng, order="random") == (0, 127)


def test_agent_level3_mixes_the_empty_cube_with_executable_partial_builds():
    rng = np.random.default_rng(1)
    starts = [start_state(3, rng, order="agent") for _ in range(400)]
    left = np.array([bin(rem).count("1") for _, rem in starts])
    assert set(left) == {4, 5, 6, 7}
    assert all(abs(np.mean(left == n) - 0.25) < 0.07 for n in (4, 5, 6, 7))
    assert all((occ == 0) == (rem == 127) for occ, rem in starts)
    assert len(set(starts)) > 250
    assert all(completable_in_agent_mode(occ, rem) for occ, rem in starts[:10] if bin(rem).count("1") == 4)


def test_promotion_after_window_at_threshold():
    c = Curriculum(level=1, threshold=0.8, window=10)
    promoted = [c.record(i % 10 != 0) for i in range(10)]  # 9 of 10
    assert promoted[-1] and c.level == 2 and c.rolling_success == 0.0
    for _ in range(10):
        c.record(False)
    assert c.level == 2
    for _ in range(20):
        c.record(True)
    assert c.level == 3
    for _ in range(20):
        c.record(True)
    assert c.level == 3
