"""The gravity symmetries map states, actions, masks and rewards onto equally valid ones."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from learned_policy.action_tables import action_tables
from learned_policy.augmentation import augment_batch, gravity_symmetries
from learned_policy.curriculum import start_state
from learned_policy.masks import legal_masks
from learned_policy.reward import PlacementHistory, reward_terms


def test_eight_symmetries_identity_first_mirrors_swap_the_screw_pieces():
    g = gravity_symmetries()
    assert g.count == 8
    assert (g.cell_image[0] == np.arange(27)).all() and (g.action_image[0] == np.arange(len(g.action_image[0]))).all()
    swaps = [(g.piece_image[k] == [0, 1, 2, 3, 5, 4, 6]).all() for k in range(8)]
    assert sum(swaps) == 4 and all((g.piece_image[k] == np.arange(7)).all() for k in range(8) if not swaps[k])
    # Layers stay layers: a symmetry moves cells within their z.
    assert (g.cell_image // 9 == np.arange(27) // 9).all()
    for k in range(8):
        assert sorted(g.cell_image[k]) == list(range(27))


@given(st.integers(1, 3), st.integers(0, 2**31 - 1), st.integers(0, 7))
def test_mask_and_reward_are_invariant(level, seed, k):
    g, t = gravity_symmetries(), action_tables()
    occ, rem = start_state(level, np.random.default_rng(seed), order="agent")
    kk = np.array([k])
    occ2, rem2 = int(g.occupancy(kk, [occ])[0]), int(g.pieces(kk, [rem])[0])
    assert occ2.bit_count() == occ.bit_count() and rem2.bit_count() == rem.bit_count()
    mask = legal_masks(np.array([occ]), np.array([rem]), np.array([-1]))[0]
    mask2 = legal_masks(np.array([occ2]), np.array([rem2]), np.array([-1]))[0]
    legal = np.flatnonzero(mask)
    moved = g.action(np.full(len(legal), k), legal)
    assert mask2.sum() == mask.sum() and mask2[moved].all()
    for a, b in zip(legal, moved, strict=True):
        assert int(t.bits[b]) == int(g.occupancy(kk, [int(t.bits[a])])[0])
        assert reward_terms(occ, int(a), PlacementHistory()) == reward_terms(occ2, int(b), PlacementHistory())


def test_augment_batch_keeps_transitions_consistent():
    t = action_tables()
    rng = np.random.default_rng(4)
    rows = []
    for _ in range(64):
        occ, rem = start_state(2, rng, order="agent")
        legal = np.flatnonzero(legal_masks(np.array([occ]), np.array([rem]), np.array([-1]))[0])
        a = int(legal[rng.integers(len(legal))])
        rows.append((occ, rem, a, occ | int(t.bits[a]), rem & ~(1 << int(t.piece[a]))))
    occ, rem, act, nocc, nrem = (np.array(c) for c in zip(*rows, strict=True))
    batch = {"occ": occ, "rem": rem, "cur": np.full(64, -1), "action": act, "next_occ": nocc, "next_rem": nrem,
             "next_cur": np.full(64, -1), "reward": np.arange(64.0), "done": np.zeros(64, bool)}
    out = augment_batch(batch, np.random.default_rng(0))
    assert (out["next_occ"] == out["occ"] | t.bits[out["action"]]).all()
    assert (out["next_rem"] == out["rem"] & ~(1 << t.piece[out["action"]])).all()
    assert (out["reward"] == batch["reward"]).all() and (out["cur"] == -1).all()
    assert (out["occ"] != batch["occ"]).any()
