"""The vectorised tables (orientations, placements, board masks, symmetries) against plain Python references
written straight from the definitions, on random figures: dense, very spread out, and wider than 63 cells."""

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from world_model.puzzle import board, placements, rotations, solver, symmetry
from world_model.puzzle.action_space import CUBE_CELLS
from world_model.puzzle.board import PlacementList, board_of
from world_model.puzzle.pieces import PIECE_LETTERS, PIECES
from world_model.puzzle.placements import zyx_key
from world_model.puzzle.rotations import ROTATIONS, normalize, orientation_array, orientations, rotate


def reference_orientations(cells):
    """Distinct normalised rotations in first-rotation order, by hand."""
    seen = {}
    for m in ROTATIONS:
        seen.setdefault(normalize(rotate(cells, m)), None)
    return tuple(seen)


def reference_placements(letter, figure):
    """Every orientation at every anchor whose cells all lie in the figure, in (orientation, z, y, x) order."""
    figure = set(figure)
    found = []
    for k, shape in enumerate(reference_orientations(PIECES[PIECE_LETTERS.index(letter)].cells)):
        anchors = {(fx - shape[0][0], fy - shape[0][1], fz - shape[0][2]) for fx, fy, fz in figure}
        for ax, ay, az in sorted(anchors, key=zyx_key):
            cells = tuple(sorted((x + ax, y + ay, z + az) for x, y, z in shape))
            if set(cells) <= figure:
                found.append((letter, k, (ax, ay, az), cells, len(found)))
    return found


def reference_board(figure):
    """Masks, 'above', 'support' and 'can rest' of every placement, from the build rules cell by cell."""
    cells = sorted(set(figure), key=zyx_key)
    bit = {c: 1 << i for i, c in enumerate(cells)}
    rows = []
    for letter in PIECE_LETTERS:
        for *_, own, _ in reference_placements(letter, cells):
            mask = sum(bit[c] for c in own)
            above = sum(
                bit[c] for c in cells if c not in own and any(c[:2] == o[:2] and c[2] > o[2] for o in own)
            )
            support, rests = 0, True
            for x, y, z in own:
                below = (x, y, z - 1)
                if z > 0 and below not in own:
                    if below in bit:
                        support |= bit[below]
                    else:
                        rests = False
            rows.append((PIECE_LETTERS.index(letter), mask, above, support, rests))
    return rows


def as_rows(b):
    return list(zip(b.piece_of, b.masks, b.above, b.support, b.can_rest, strict=True))


dense_figures = st.sets(st.tuples(*(st.integers(-1, 3),) * 3), min_size=1, max_size=30)
# Far-apart clusters: the grown bounding box is too large for the dense lookup.
spread_figures = st.builds(
    lambda a, b, far: a | {(x + far, y, z - far) for x, y, z in b},
    st.sets(st.tuples(*(st.integers(0, 2),) * 3), min_size=1, max_size=14),
    st.sets(st.tuples(*(st.integers(0, 2),) * 3), min_size=1, max_size=14),
    st.integers(10**3, 10**12),
)
polycubes = st.sets(st.tuples(*(st.integers(-2, 2),) * 3), min_size=1, max_size=6).map(
    lambda s: tuple(sorted(s))
)


@given(polycubes)
def test_orientation_array_is_orientations_as_an_array(cells):
    arr = orientation_array(cells)
    assert tuple(tuple(map(tuple, o)) for o in arr.tolist()) == orientations(cells)
    assert orientations(cells) == reference_orientations(cells)
    assert not arr.flags.writeable


def test_orientation_table_lists_the_92_orientations_in_pieces_order():
    table = placements.orientation_table()
    assert table.shapes.shape == (92, 4, 3)
    k = 0
    for piece_index, p in enumerate(PIECES):
        for index, shape in enumerate(orientations(p.cells)):
            assert table.piece[k] == piece_index and table.orientation[k] == index
            padded = shape + (shape[0],) * (4 - p.size)
            assert tuple(map(tuple, table.shapes[k].tolist())) == padded
            k += 1
    assert k == 92


@given(st.one_of(dense_figures, spread_figures), st.sampled_from(PIECE_LETTERS))
def test_placements_match_the_reference(figure, letter):
    found = [
        (p.piece, p.orientation, p.anchor, p.cells, p.index) for p in placements.placements(letter, figure)
    ]
    assert found == reference_placements(letter, figure)
    assert all(type(v) is int for p in found for v in (p[1], p[4], *p[2], *p[3][0]))


@given(st.one_of(dense_figures, spread_figures))
def test_board_masks_match_the_build_rules(figure):
    b = board_of(figure)
    assert b.cells == tuple(sorted(set(figure), key=zyx_key))
    assert as_rows(b) == reference_board(figure)
    assert b.lowest == tuple((m & -m).bit_length() - 1 for m in b.masks)
    flat = [p for letter in PIECE_LETTERS for p in placements.placements(letter, figure)]
    assert list(b.placements) == flat
    for pid, p in enumerate(flat):
        assert b.placement_id(p) == pid
        assert b.id_of_cells(p.piece, reversed(p.cells)) == pid


def test_board_wider_than_63_cells_uses_python_ints():
    figure = [(x, y, z) for x in range(5) for y in range(5) for z in range(3)]  # 75 cells
    b = board_of(figure)
    assert max(b.masks).bit_length() == 75
    assert as_rows(b) == reference_board(figure)
    g = symmetry.figure_symmetries(figure)[1]
    assert sorted(symmetry.placement_permutation(b, g)) == list(range(len(b.masks)))


def test_empty_figure_has_an_empty_board():
    b = board_of([])
    assert b.masks == () and len(b.placements) == 0 and b.full == 0


def reference_symmetries(figure, reflections):
    figure = set(figure)
    lo = [min(c[k] for c in figure) for k in range(3)]
    found = []
    for m in [*ROTATIONS, *(-r for r in ROTATIONS)][: 48 if reflections else 24]:
        image = [tuple(int(v) for v in m @ c) for c in figure]
        offset = tuple(lo[k] - min(c[k] for c in image) for k in range(3))
        if {tuple(c[k] + offset[k] for k in range(3)) for c in image} == figure:
            found.append((tuple(map(tuple, m.tolist())), offset))
    return found


@given(st.one_of(dense_figures, st.just(CUBE_CELLS)), st.booleans())
def test_figure_symmetries_and_permutations_match_the_reference(figure, reflections):
    group = symmetry.figure_symmetries(figure, reflections)
    assert [(g.matrix, g.offset) for g in group] == reference_symmetries(figure, reflections)
    b = board_of(figure)
    for g in group:
        permutation = symmetry.placement_permutation(b, g)
        for pid, image in enumerate(permutation):
            p, q = b.placements[pid], b.placements[image]
            assert q.piece == g.letter(p.piece)
            assert q.cells == tuple(sorted(g.apply(c) for c in p.cells))


def test_placement_list_acts_like_a_tuple_and_makes_each_placement_once():
    b = board_of(CUBE_CELLS)
    assert isinstance(b.placements, PlacementList) and len(b.placements) == 688
    assert b.placements[-1] is b.placements[687]
    assert b.placements[3:6] == tuple(b.placements[i] for i in range(3, 6))
    assert b.placements[0] in b.placements and b.placements.index(b.placements[10]) == 10
    with pytest.raises(IndexError):
        b.placements[688]
    starts = [0, 144, 288, 360, 432, 528, 624]
    assert [b.placements[i].piece for i in starts] == list(PIECE_LETTERS)
    assert [p.index for p in itertools.islice(b.placements, 140, 148)] == [140, 141, 142, 143, 0, 1, 2, 3]


def test_id_lookups_reject_what_is_not_a_placement():
    b = board_of(CUBE_CELLS)
    p = b.placements[0]
    assert b.id_of_cells("three", p.cells) is None  # ids are by letter
    assert b.id_of_cells("V", [(5, 5, 5), *p.cells[1:]]) is None
    assert b.id_of_cells("V", [p.cells[0], *p.cells]) is None  # a repeated cell
    assert b.id_of_cells("L", p.cells) is None
    assert b.id_by_cells[(p.piece, p.cells)] == 0
    with pytest.raises(KeyError):
        b.placement_id(placements.Placement("L", 0, (0, 0, 0), p.cells, 0))


def test_clear_caches_forgets_every_table():
    b = board_of(CUBE_CELLS)
    solver.first_solution(CUBE_CELLS)
    solver.clear_caches()
    for cached in (rotations.orientation_array, placements.orientation_table, board.board_for):
        assert cached.cache_info().currsize == 0
    assert board_of(CUBE_CELLS) is not b
    assert solver.first_solution(CUBE_CELLS) is not None
