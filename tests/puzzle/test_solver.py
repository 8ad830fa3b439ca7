"""Exact-cover solver: the cube's solution counts are facts (11,520 / 480 / 240)."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from world_model.puzzle import solver
from world_model.puzzle.action_space import CUBE_CELLS
from world_model.puzzle.board import board_of
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.puzzle.symmetry import figure_symmetries

CUBE = board_of(CUBE_CELLS)
ALL_IDS = solver.solution_ids(CUBE)
ALL_SET = frozenset(ALL_IDS)


@pytest.fixture(scope="module")
def all_ids():
    return ALL_IDS


def is_exact_cover(solution, figure):
    cells = [c for p in solution for c in p.cells]
    return sorted(cells) == sorted(figure) and [p.piece for p in solution] == list(PIECE_LETTERS)


def test_cube_has_11520_distinct_exact_covers(all_ids):
    assert len(all_ids) == 11520 and len(set(all_ids)) == 11520
    for ids in all_ids:
        assert is_exact_cover(solver.to_solution(CUBE, ids), CUBE_CELLS)
    assert solver.count_solutions(CUBE_CELLS) == 11520


def test_symmetry_expansion_equals_the_plain_search(all_ids):
    assert set(solver.cover_ids(CUBE)) == set(all_ids)


def test_cube_classes_up_to_rotation_and_reflection():
    assert len(solver.solutions(CUBE_CELLS, up_to="rotation")) == 480
    assert len(solver.solutions(CUBE_CELLS, up_to="rotation+reflection")) == 240
    assert len(figure_symmetries(CUBE_CELLS)) == 24
    assert len(figure_symmetries(CUBE_CELLS, reflections=True)) == 48


def test_rotation_classes_partition_all_solutions(all_ids):
    from world_model.puzzle.symmetry import placement_permutation

    perms = [placement_permutation(CUBE, g) for g in figure_symmetries(CUBE_CELLS)]
    canon = {min(tuple(sorted(p[i] for i in s)) for p in perms) for s in all_ids}
    assert canon == set(solver.solution_ids(CUBE, up_to="rotation"))


@given(st.integers(0, 11519), st.integers(0, 47))
def test_rotating_or_mirroring_a_solution_gives_a_solution(all_ids_index, sym_index):
    ids = ALL_IDS[all_ids_index]
    g = figure_symmetries(CUBE_CELLS, reflections=True)[sym_index]
    moved = sorted(
        (PIECE_LETTERS.index(g.letter(p.piece)), tuple(sorted(g.apply(c) for c in p.cells)))
        for p in solver.to_solution(CUBE, ids)
    )
    assert [PIECE_LETTERS[k] for k, _ in moved] == list(PIECE_LETTERS)
    image = tuple(sorted(CUBE.id_of_cells(PIECE_LETTERS[k], cells) for k, cells in moved))
    assert image in ALL_SET


def test_first_solution_and_iterator_give_exact_covers():
    first = solver.first_solution(CUBE_CELLS)
    assert first is not None and is_exact_cover(first, CUBE_CELLS)
    it = solver.iter_solutions(CUBE_CELLS)
    for _ in range(5):
        assert is_exact_cover(next(it), CUBE_CELLS)


def test_figure_without_solution():
    column = [(0, 0, z) for z in range(27)]
    assert solver.first_solution(column) is None
    result = solver.search(column)
    assert result.count == 0 and result.example is None and result.seconds >= 0


def test_partial_cover_from_an_occupied_state(all_ids):
    ids = all_ids[123]
    occ = CUBE.masks[ids[0]] | CUBE.masks[ids[3]]
    used = 1 << CUBE.piece_of[ids[0]] | 1 << CUBE.piece_of[ids[3]]
    covers = solver.cover_ids(CUBE, occ, used)
    assert tuple(sorted(set(ids) - {ids[0], ids[3]})) in {tuple(sorted(c)) for c in covers}
    for cover in covers:
        mask = occ
        for pid in cover:
            assert not mask & CUBE.masks[pid]
            mask |= CUBE.masks[pid]
        assert mask == CUBE.full


def test_unknown_up_to_is_rejected():
    with pytest.raises(ValueError, match="up_to"):
        solver.solution_ids(CUBE, up_to="mirror")


@pytest.mark.parametrize("name", ["bathtub", "canopy", "chair"])
def test_symmetry_expansion_equals_the_plain_search_on_other_figures(name):
    from world_model.puzzle.figure import named_figure

    figure = named_figure(name)
    board = board_of(figure.cells)
    found = solver.solution_ids(board)
    assert len(found) == len(set(found)) and set(found) == set(solver.cover_ids(board))
    for ids in found:
        assert is_exact_cover(solver.to_solution(board, ids), figure.cells)


def test_mirror_letters_are_right():
    from world_model.puzzle.pieces import piece_by_name
    from world_model.puzzle.rotations import normalize, orientations
    from world_model.puzzle.symmetry import MIRROR_LETTER

    for letter, image in MIRROR_LETTER.items():
        mirrored = normalize([(-x, y, z) for x, y, z in piece_by_name(letter).cells])
        assert mirrored in orientations(piece_by_name(image).cells)
