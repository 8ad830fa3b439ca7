"""The shaped reward's terms with the paper's coefficients, on hand-checked placements."""

from learned_policy.reward import PlacementHistory, RewardConfig, advance_history, reward_terms
from world_model.puzzle.action_space import action_cells, cell_index, encode


def occ_of(*actions):
    return sum(1 << cell_index(c) for a in actions for c in action_cells(a))


def test_first_ground_piece():
    a = encode("L", 0, (0, 0, 0))  # flat on the ground
    terms = reward_terms(0, a, PlacementHistory())
    assert terms == {"base": 10.0, "ground": 30.0, "access": 8.0, "height": -0.0, "logic": 15.0,
                     "structure": 0.0, "complete": 0.0}


def test_second_piece_on_top_counts_contacts_height_and_logic():
    first = encode("L", 0, (0, 0, 0))
    history = advance_history(PlacementHistory(), first)
    second = encode("L", 0, (0, 0, 1))  # the same shape one layer up: 4 cells resting on 4 cells
    terms = reward_terms(occ_of(first), second, history)
    assert terms["ground"] == 0.0
    assert terms["height"] == -8.0
    assert terms["logic"] == -15.0  # higher than the previous piece
    assert terms["structure"] == 2.0 * 4
    assert terms["access"] == 8.0


def test_ground_later_after_streak_breaks():
    history = PlacementHistory(ground_streak=False, ground_count=3, previous_mean_z=1.0)
    a = encode("L", 0, (0, 1, 0))
    assert reward_terms(0, a, history)["ground"] == 25.0
    assert reward_terms(0, a, PlacementHistory(ground_streak=False, ground_count=7))["ground"] == 0.0


def test_blocked_access_and_custom_coefficients():
    top = encode("L", 0, (0, 0, 1))
    below = encode("L", 0, (0, 0, 0))
    config = RewardConfig(access_blocked=-99.0, base=1.0)
    terms = reward_terms(occ_of(top), below, PlacementHistory(), config)
    assert terms["access"] == -99.0
    assert terms["base"] == 1.0


def test_completion_bonus():
    from learned_policy.curriculum import cube_solutions

    solution = [int(a) for a in cube_solutions()[0]]
    last = solution[-1]
    rest = occ_of(*solution[:-1])
    assert reward_terms(rest, last, PlacementHistory())["complete"] == 100.0
