"""Completion of partial assemblies, and the cube's bitset oracle for the policy."""

import functools
import random

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from world_model.puzzle import assembly, cube_oracle, solver
from world_model.puzzle.action_space import ACTION_BITS, ACTION_PIECE, CUBE_CELLS, N_ACTIONS
from world_model.puzzle.completion import Completer, can_complete, complete, pieces_mask
from world_model.puzzle.pieces import PIECE_LETTERS

CUBE = cube_oracle.CUBE_BOARD
ALL_IDS = solver.solution_ids(CUBE)
ALL = 127


def truth(occ, rem, buildable):
    """Ground truth from the full solution list: some solution explains occ and finishes from it."""
    for ids in ALL_IDS:
        placed = [p for p in ids if not rem >> CUBE.piece_of[p] & 1]
        mask = 0
        for p in placed:
            mask |= CUBE.masks[p]
        if mask != occ:
            continue
        rest = [p for p in ids if rem >> CUBE.piece_of[p] & 1]
        if not buildable or assembly.order_ids(CUBE, rest, occ) is not None:
            return True
    return False


def played_state(seed):
    """A state reached by placing random legal (buildable) actions of a random piece order."""
    return cube_oracle.random_played_state(random.Random(seed))


def subset_state(index, subset):
    """A state made of some pieces of one solution (always completable as a cover)."""
    ids = ALL_IDS[index]
    occ = 0
    for p in ids:
        if subset >> CUBE.piece_of[p] & 1:
            occ |= CUBE.masks[p]
    return occ, ALL & ~subset


states = st.one_of(
    st.integers(0, 10**9).map(played_state),
    st.tuples(st.integers(0, len(ALL_IDS) - 1), st.integers(0, ALL)).map(lambda t: subset_state(*t)),
)


def check_completion(occ, rem, actions, buildable):
    assert sorted(int(ACTION_PIECE[a]) for a in actions) == [i for i in range(7) if rem >> i & 1]
    for a in actions:
        assert not occ & int(ACTION_BITS[a])
        if buildable:
            assert cube_oracle.legal_actions(occ, rem)[a]
        occ, rem = cube_oracle.after(occ, rem, a)
    assert occ == CUBE.full and rem == 0


@given(states, st.booleans())
def test_completable_agrees_with_the_solution_list(state, buildable):
    occ, rem = state
    expected = truth(occ, rem, buildable)
    assert cube_oracle.completable(occ, rem, buildable=buildable) == expected
    found = cube_oracle.completion(occ, rem, buildable=buildable)
    assert (found is not None) == expected
    if found is not None:
        check_completion(occ, rem, found, buildable)


@given(states)
def test_legal_actions_match_the_board_rules(state):
    occ, rem = state
    legal = cube_oracle.legal_actions(occ, rem)
    cover_legal = cube_oracle.legal_actions(occ, rem, buildable=False)
    expected = np.zeros(N_ACTIONS, dtype=bool)
    expected_cover = np.zeros(N_ACTIONS, dtype=bool)
    for pid in range(len(CUBE.placements)):
        if rem >> CUBE.piece_of[pid] & 1:
            action = int(cube_oracle.PLACEMENT_ACTION[pid])
            expected[action] = assembly.buildable(CUBE, pid, occ)
            expected_cover[action] = not occ & CUBE.masks[pid]
    assert (legal == expected).all() and (cover_legal == expected_cover).all()


@given(states)
def test_completable_actions_lead_to_completable_states(state):
    occ, rem = state
    mask = cube_oracle.completable_actions(occ, rem)
    legal = cube_oracle.legal_actions(occ, rem)
    assert not (mask & ~legal).any()
    for action in np.flatnonzero(legal):
        assert mask[action] == cube_oracle.completable(*cube_oracle.after(occ, rem, int(action)))
    assert mask.any() == (cube_oracle.completable(occ, rem) and rem != 0)


def test_empty_cube_and_full_cube():
    assert cube_oracle.completable(0, ALL)
    check_completion(0, ALL, cube_oracle.completion(0, ALL), True)
    assert cube_oracle.completion(CUBE.full, 0) == ()
    assert not cube_oracle.completable(CUBE.full, 1)  # a piece left over and no room
    assert not cube_oracle.completable(0, ALL & ~1)  # 24 cells of pieces for 27 cells


def test_a_hole_under_a_placed_piece_makes_the_state_unbuildable_but_still_a_cover():
    # A flat L on the middle layer over empty floor cells: every completion must go under it.
    for ids in ALL_IDS:
        for pid in ids:
            p = CUBE.placements[pid]
            if {z for _, _, z in p.cells} == {1}:
                occ, rem = CUBE.masks[pid], ALL & ~(1 << CUBE.piece_of[pid])
                assert cube_oracle.completable(occ, rem, buildable=False)
                assert not cube_oracle.completable(occ, rem, buildable=True)
                return
    raise AssertionError("no solution has a flat piece on the middle layer")


def test_figure_level_completion_with_placements_and_letters():
    solution = solver.to_solution(CUBE, ALL_IDS[99])
    order = assembly.find_order(solution, CUBE_CELLS)
    placed, rest = order[:3], [p.piece for p in order[3:]]
    found = complete(CUBE_CELLS, placed, rest)
    assert found is not None and assembly.is_executable(found, CUBE_CELLS, placed=placed)
    assert sorted(p.piece for p in found) == sorted(rest)
    assert can_complete(CUBE_CELLS, placed, rest)
    assert not can_complete(CUBE_CELLS, placed, rest, hook=lambda p, cells: False)
    assert pieces_mask(PIECE_LETTERS) == ALL


def test_completer_memoises_per_state():
    completer = Completer(CUBE)
    occ, rem = subset_state(5, 0b1000001)
    first = completer.completion(occ, rem)
    assert len(completer.memo) == 1
    assert completer.completion(occ, rem) is first


@functools.cache
def figure_solutions(name):
    from world_model.puzzle.board import board_of
    from world_model.puzzle.figure import named_figure

    board = board_of(named_figure(name).cells)
    return board, solver.solution_ids(board)


@given(
    st.sampled_from(["bathtub", "chair", "steps"]),
    st.integers(0, 10**6),
    st.integers(2, 6),
    st.booleans(),
)
def test_parity_cut_search_agrees_with_the_plain_cover_search_on_other_figures(name, seed, k, buildable):
    """Pieces of a solution plus one random extra placement: the Completer (which cuts branches by
    checkerboard parity) against every exact cover from the solver's plain search."""
    board, solutions = figure_solutions(name)
    rng = random.Random(seed)
    placed = list(rng.sample(rng.choice(solutions), k))
    occ = 0
    for pid in placed:
        occ |= board.masks[pid]
    extra = rng.randrange(len(board.masks))
    if not occ & board.masks[extra] and board.piece_of[extra] not in {board.piece_of[p] for p in placed}:
        placed.append(extra)
        occ |= board.masks[extra]
    used = sum(1 << board.piece_of[p] for p in placed)
    covers = solver.cover_ids(board, occ, used)
    if buildable:
        expected = any(assembly.order_ids(board, c, occ) is not None for c in covers)
    else:
        expected = bool(covers)
    found = Completer(board, buildable=buildable).completion(occ, ALL & ~used)
    assert (found is not None) == expected
    if found is not None:
        assert sorted(found) in [sorted(c) for c in covers]
        if buildable:
            done = [board.placements[p] for p in placed]
            assert assembly.is_executable([board.placements[p] for p in found], board.cells, placed=done)
