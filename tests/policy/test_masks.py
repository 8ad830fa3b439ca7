"""Mask predicates against a direct cell-by-cell reading of the puzzle model (hypothesis)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from learned_policy.masks import GridFingerClearance, MaskConfig, legal_mask, legal_masks
from world_model.puzzle.action_space import ACTION_INSIDE, ACTION_PIECE, N_ACTIONS, action_cells, cell_index


def reference_legal(occ: int, remaining: int, current: int, action: int, config: MaskConfig) -> bool:
    """One action, one state, straight from the definitions on cell tuples."""
    if not ACTION_INSIDE[action]:
        return False
    piece = int(ACTION_PIECE[action])
    if current >= 0 and piece != current:
        return False
    if not remaining >> piece & 1:
        return False
    cells = action_cells(action)
    filled = {(i % 3, (i // 3) % 3, i // 9) for i in range(27) if occ >> i & 1}
    if any(c in filled for c in cells):
        return False
    if config.vertical_access:
        for x, y, z in cells:
            if any((x, y, zz) in filled for zz in range(z + 1, 3)):
                return False
    if config.supported:
        bottoms = [(x, y, z) for x, y, z in cells if (x, y, z - 1) not in cells]
        if not all(z == 0 or (x, y, z - 1) in filled for x, y, z in bottoms):
            return False
    return True


@st.composite
def reachable_states(draw):
    """A state reached by legal random play in agent mode, plus a current piece choice."""
    seed = draw(st.integers(0, 2**31 - 1))
    steps = draw(st.integers(0, 6))
    rng = np.random.default_rng(seed)
    occ, rem = 0, 127
    for _ in range(steps):
        legal = np.flatnonzero(legal_mask(occ, rem, -1))
        if len(legal) == 0:
            break
        a = int(legal[rng.integers(len(legal))])
        occ |= sum(1 << cell_index(c) for c in action_cells(a))
        rem &= ~(1 << int(ACTION_PIECE[a]))
    left = [p for p in range(7) if rem >> p & 1] or [-1]
    current = draw(st.sampled_from(left + [-1]))
    return occ, rem, current


@given(reachable_states(), st.booleans(), st.booleans())
def test_mask_matches_reference(state, vertical, supported):
    occ, rem, cur = state
    config = MaskConfig(vertical_access=vertical, supported=supported)
    mask = legal_mask(occ, rem, cur, config)
    rng = np.random.default_rng(occ)
    sample = np.concatenate([np.flatnonzero(mask), rng.integers(0, N_ACTIONS, 60)])
    for a in sample:
        assert mask[a] == reference_legal(occ, rem, cur, int(a), config), (occ, rem, cur, int(a))


@given(st.lists(st.integers(0, 2**27 - 1), min_size=1, max_size=5), st.lists(st.integers(0, 127), min_size=5,
                                                                               max_size=5))
def test_batched_mask_equals_single(occs, rems):
    occ = np.array(occs)
    rem = np.array(rems[: len(occs)])
    cur = np.full(len(occs), -1)
    batch = legal_masks(occ, rem, cur)
    for i in range(len(occs)):
        assert np.array_equal(batch[i], legal_mask(int(occ[i]), int(rem[i]), -1))


def test_mask_agrees_with_the_puzzle_oracle():
    from world_model.puzzle.cube_oracle import legal_actions

    rng = np.random.default_rng(1)
    for _ in range(40):
        occ, rem = 0, 127
        for _step in range(int(rng.integers(0, 6))):
            legal = np.flatnonzero(legal_mask(occ, rem, -1))
            if len(legal) == 0:
                break
            a = int(legal[rng.integers(len(legal))])
            occ |= sum(1 << cell_index(c) for c in action_cells(a))
            rem &= ~(1 << int(ACTION_PIECE[a]))
        assert np.array_equal(legal_mask(occ, rem, -1), legal_actions(occ, rem))


def test_empty_cube_mask_sizes():
    # On the empty cube only placements with every column down on the floor are supported: 162 of 688.
    assert legal_mask(0, 127, -1, MaskConfig(vertical_access=False, supported=False)).sum() == 688
    assert legal_mask(0, 127, -1).sum() == 162
    per_piece = [legal_mask(0, 127, p).sum() for p in range(7)]
    assert sum(per_piece) == 162
    assert all(legal_mask(0, 127, p)[ACTION_PIECE != p].sum() == 0 for p in range(7))


def test_removed_pieces_are_not_legal():
    assert legal_mask(0, 127 & ~1, -1)[ACTION_PIECE == 0].sum() == 0


def test_grid_finger_rule():
    rule = GridFingerClearance()
    # Everything is graspable on an empty cube (the fingers are free everywhere).
    assert rule(np.array([0]))[0][ACTION_INSIDE].all()
    # A piece whose top-layer runs all end inside a full neighbourhood is not graspable.
    full_but = (1 << 27) - 1
    from world_model.puzzle.action_space import encode
    # The L piece, orientation 0, in the top layer: cells (0,0,2),(1,0,2),(2,0,2),(0,1,2).
    a = encode("L", 0, (0, 0, 2))
    cells = {cell_index(c) for c in action_cells(a)}
    occ = full_but & ~sum(1 << c for c in cells)
    # Its 3-long run along x spans the cube: both fingers are outside, so it stays graspable.
    assert rule(np.array([occ]))[0][a]
    v = encode("V", 0, (1, 1, 2))
    v_cells = {cell_index(c) for c in action_cells(v)}
    assert rule(np.array([full_but & ~sum(1 << c for c in v_cells)]))[0][v] == False  # noqa: E712
    assert legal_mask(occ, 1 << 1, -1, MaskConfig(graspable=True))[a]


def test_oracle_predicate_makes_every_random_agent_episode_succeed():
    from learned_policy.env import SomaAssemblyEnv

    env = SomaAssemblyEnv(order="agent", mask=MaskConfig(completable=True))
    rng = np.random.default_rng(0)
    for seed in range(5):
        _obs, info = env.reset(seed=seed)
        done = False
        while not done:
            legal = np.flatnonzero(info["action_mask"])
            _obs, _r, done, _t, info = env.step(int(legal[rng.integers(len(legal))]))
        assert info["success"]
