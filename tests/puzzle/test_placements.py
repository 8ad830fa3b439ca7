"""Placements in a figure and the cube's fixed action index space."""

import itertools

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from world_model.puzzle import action_space as asp
from world_model.puzzle.pieces import PIECE_LETTERS, PIECES, piece_by_name
from world_model.puzzle.placements import placements
from world_model.puzzle.rotations import orientations

CUBE_COUNTS = {"V": 144, "L": 144, "T": 72, "Z": 72, "A": 96, "B": 96, "P": 64}


def test_cube_placement_counts_are_the_facts():
    counts = {letter: len(placements(letter, asp.CUBE_CELLS)) for letter in PIECE_LETTERS}
    assert counts == CUBE_COUNTS
    assert sum(counts.values()) == 688


def test_placement_index_is_position_and_cells_are_sorted_inside():
    cube = set(asp.CUBE_CELLS)
    for letter in PIECE_LETTERS:
        found = placements(letter, asp.CUBE_CELLS)
        assert [p.index for p in found] == list(range(len(found)))
        assert len({p.cells for p in found}) == len(found)
        for p in found:
            assert list(p.cells) == sorted(p.cells) and set(p.cells) <= cube
            shape = orientations(piece_by_name(letter).cells)[p.orientation]
            assert (
                tuple(sorted((x + p.anchor[0], y + p.anchor[1], z + p.anchor[2]) for x, y, z in shape))
                == p.cells
            )


figures = st.sets(st.tuples(*(st.integers(-1, 3),) * 3), min_size=1, max_size=30)


@given(figures, st.sampled_from(PIECE_LETTERS))
def test_placements_are_exactly_the_orientations_translated_inside(figure, letter):
    expected = set()
    for shape in orientations(piece_by_name(letter).cells):
        # Shapes span 0..2 and figure cells -1..3, so offsets -3..3 reach every fit.
        for offset in itertools.product(range(-3, 4), repeat=3):
            cells = tuple(sorted(tuple(c + o for c, o in zip(cell, offset, strict=True)) for cell in shape))
            if set(cells) <= figure:
                expected.add(cells)
    found = placements(letter, figure)
    assert {p.cells for p in found} == expected
    assert len(found) == len(expected)


def test_action_space_sizes_and_offsets():
    assert asp.N_ORIENTATIONS == 92 and asp.N_ACTIONS == 2484
    assert asp.ORIENTATION_OFFSETS == (0, 12, 36, 48, 60, 72, 84)
    assert int(asp.ACTION_INSIDE.sum()) == 688
    per_piece = [int(asp.ACTION_INSIDE[asp.ACTION_PIECE == i].sum()) for i in range(7)]
    assert per_piece == [CUBE_COUNTS[p.letter] for p in PIECES]
    assert (asp.ACTION_BITS[~asp.ACTION_INSIDE] == 0).all()
    assert asp.ACTION_BITS.dtype == np.uint32


@given(st.integers(0, asp.N_ACTIONS - 1))
def test_encode_decode_round_trip_and_bits_match_cells(index):
    letter, orientation, anchor = asp.decode(index)
    assert asp.encode(letter, orientation, anchor) == index
    assert asp.encode(letter, orientation, asp.cell_index(anchor)) == index
    assert index == (
        asp.ORIENTATION_OFFSETS[PIECE_LETTERS.index(letter)] + orientation
    ) * 27 + asp.cell_index(anchor)
    cells = asp.action_cells(index)
    inside = all(0 <= v <= 2 for c in cells for v in c)
    assert bool(asp.ACTION_INSIDE[index]) == inside
    if inside:
        assert int(asp.ACTION_BITS[index]) == asp.cells_mask(cells)
        assert asp.action_placement(index).cells == cells


def test_cube_placements_map_one_to_one_onto_inside_actions():
    actions = [
        asp.placement_action(p) for letter in PIECE_LETTERS for p in placements(letter, asp.CUBE_CELLS)
    ]
    assert sorted(actions) == asp.INSIDE_ACTIONS.tolist()


def test_cell_index_layout():
    assert asp.cell_index((1, 2, 0)) == 7 and asp.cell_index((0, 0, 2)) == 18
    assert tuple(asp.index_cell(i) for i in range(27)) == asp.CUBE_CELLS
    assert asp.mask_cells(asp.cells_mask([(2, 2, 2), (0, 0, 0)])) == ((0, 0, 0), (2, 2, 2))
