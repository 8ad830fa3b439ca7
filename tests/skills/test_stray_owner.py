"""Whose cells stray matter lies beside (`skills.nodes.geometry.stray_owner`): Verify blames the piece placed last
among those touching the stray cell, not always the piece just placed (seed 90271: L crept 8 mm after its Verify;
its cube in an empty cell was blamed on each newer piece in turn, nine take-outs, then the run gave up)."""

from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.geometry import stray_owner

cells = st.tuples(st.integers(0, 2), st.integers(0, 2), st.integers(0, 2))


def test_matter_beside_an_earlier_piece_only_is_its_own():
    placed = [("L", [(2, 0, 0), (2, 1, 0), (2, 2, 0), (2, 2, 1)]), ("B", [(0, 0, 0), (0, 1, 0), (0, 1, 1), (1, 0, 0)])]
    assert stray_owner(placed, (2, 1, 1)) == "L"  # above L's (2, 1, 0), beside its (2, 2, 1); B touches neither


def test_the_last_piece_touching_the_cell_is_blamed_and_nobody_when_none_touches_it():
    placed = [("V", [(0, 2, 0), (1, 1, 0), (1, 2, 0)]), ("T", [(1, 1, 1), (2, 1, 1)])]
    assert stray_owner(placed, (1, 2, 1)) == "T"  # beside both V's (1, 2, 0) and T's (1, 1, 1)
    assert stray_owner(placed, (2, 2, 2)) is None


@given(st.lists(st.tuples(st.sampled_from("VLTZABP"), st.lists(cells, min_size=1, max_size=4)), max_size=7), cells)
def test_the_owner_shares_a_face_with_the_cell_and_no_later_piece_does(placed, cell):
    owner = stray_owner(placed, cell)

    def touches(piece_cells):
        return any(sum(abs(a - b) for a, b in zip(c, cell, strict=True)) == 1 for c in piece_cells)

    touching = [i for i, (_, piece_cells) in enumerate(placed) if touches(piece_cells)]
    assert owner == (placed[touching[-1]][0] if touching else None)
