"""Undoing a sequence dead end: how many of the last placements come out (`sequence.undo_depth`) and which pieces
Recover takes out for it (`recover.backtrack_letters`), on the states two trial seeds gave up in."""

from __future__ import annotations

import numpy as np

from skills.nodes.flips import transfer_chains
from skills.nodes.geometry import RestingGrid, resting_grid
from skills.nodes.recover import backtrack_letters
from skills.nodes.sequence import plan_sequence, undo_depth
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.figure import CUBE
from world_model.puzzle.rotations import normalize
from world_model.state import AssemblySection, PlacedPiece

CUBE_SIZE = DEFAULT_LAYOUT.cube_size

# Trial seed 21178 (--faults random) after six placements: A came to rest like this after the first placement, the
# chooser built everything else with A's rest doubted, and A's only slot is an orientation no two flips reach.
PLACED_21178 = [
    ("B", ((1, 1, 0), (1, 2, 0), (1, 2, 1), (2, 1, 0))),
    ("V", ((0, 0, 0), (0, 1, 0), (0, 1, 1))),
    ("Z", ((0, 0, 1), (1, 0, 0), (1, 0, 1), (2, 0, 0))),
    ("L", ((0, 2, 0), (0, 2, 1), (0, 2, 2), (1, 2, 2))),
    ("T", ((2, 1, 1), (2, 2, 0), (2, 2, 1), (2, 2, 2))),
    ("P", ((1, 0, 2), (2, 0, 1), (2, 0, 2), (2, 1, 2))),
]
A_REST_21178 = ((1, 0, 0), (0, 0, 0), (0, 0, 1), (0, 1, 1))

# Trial seed 20173: T balanced on an edge at 45 deg (its measured cube centres, m; the simulator agreed within 1 mm).
T_CENTRES_20173 = np.array([[0.3487, 0.146, 0.0126], [0.3423, 0.1624, 0.0303], [0.3359, 0.1789, 0.048],
                            [0.3353, 0.1787, 0.0127]])
PLACED_20173 = [
    ("V", ((0, 2, 0), (1, 1, 0), (1, 2, 0))),
    ("L", ((2, 0, 0), (2, 1, 0), (2, 2, 0), (2, 2, 1))),
    ("B", ((0, 0, 0), (0, 1, 0), (0, 1, 1), (1, 0, 0))),
    ("Z", ((0, 2, 1), (1, 1, 1), (1, 2, 1), (2, 1, 1))),
    ("A", ((0, 0, 1), (0, 0, 2), (0, 1, 2), (1, 0, 1))),
    ("P", ((1, 0, 2), (2, 0, 1), (2, 0, 2), (2, 1, 2))),
]


def grid(cells) -> RestingGrid:
    return RestingGrid(0.0, np.zeros(3), tuple(cells), CUBE_SIZE)


def assembly(placed) -> AssemblySection:
    return AssemblySection("cube", tuple(CUBE.cells), [PlacedPiece(k, c, float(i)) for i, (k, c) in enumerate(placed)])


def test_the_last_piece_of_21178_has_no_placement_and_undoing_one_does_not_help() -> None:
    free = sorted(set(CUBE.cells) - {c for _, cells in PLACED_21178 for c in cells})
    occupied = frozenset(c for _, cells in PLACED_21178 for c in cells)
    assert transfer_chains(A_REST_21178, free, occupied, DEFAULT_LAYOUT) == ()
    # Taking only P out (the old backtrack) leaves P's placement forced: P goes back where it was, A still cannot.
    back_p = {"A": grid(A_REST_21178), "P": grid(normalize(PLACED_21178[-1][1]))}
    assert plan_sequence(CUBE.cells, PLACED_21178[:-1], back_p, DEFAULT_LAYOUT) is None


def test_undo_depth_goes_back_to_the_first_placement_in_21178() -> None:
    depth = undo_depth(CUBE.cells, PLACED_21178, {"A": grid(A_REST_21178)}, DEFAULT_LAYOUT)
    assert depth == 6
    # And that depth is a real way out: with everything set down as it was placed, a full build exists.
    grids = {"A": grid(A_REST_21178), **{k: grid(normalize(c)) for k, c in PLACED_21178}}
    order = plan_sequence(CUBE.cells, [], grids, DEFAULT_LAYOUT)
    assert order is not None and len(order) == 7


def test_recover_takes_the_pieces_out_last_placed_first() -> None:
    letters = backtrack_letters(DEFAULT_LAYOUT, assembly(PLACED_21178), {"A": grid(A_REST_21178)})
    assert letters == ("P", "T", "L", "Z", "V", "B")


def test_a_piece_planned_as_unknown_still_needs_room_for_the_fingers() -> None:
    # Before the fix an unknown (doubted) A could take any placement: P then A into a slot no grasp reaches.
    grids = {"P": grid(normalize(PLACED_21178[-1][1]))}
    assert plan_sequence(CUBE.cells, PLACED_21178[:-1], grids, DEFAULT_LAYOUT, unknown=frozenset("A")) is None
    # With only B placed there is a build with A unknown, and A's placement in it has finger room.
    rests = {k: grid(normalize(c)) for k, c in PLACED_21178[1:]}
    order = plan_sequence(CUBE.cells, PLACED_21178[:1], rests, DEFAULT_LAYOUT, unknown=frozenset("A"))
    assert order is not None
    occupied = set(PLACED_21178[0][1])
    for letter, cells in order:
        if letter == "A":
            assert transfer_chains(normalize(cells), cells, frozenset(occupied), DEFAULT_LAYOUT, 0)
        occupied |= set(cells)


def test_a_rest_without_any_plan_is_not_undone() -> None:
    tilted = resting_grid(T_CENTRES_20173, CUBE_SIZE, DEFAULT_LAYOUT.table_height)
    assert undo_depth(CUBE.cells, PLACED_20173, {"T": tilted}, DEFAULT_LAYOUT) is None
    assert backtrack_letters(DEFAULT_LAYOUT, assembly(PLACED_20173), {"T": tilted}) == ()


def test_pieces_not_seen_stay_unknown_when_undoing() -> None:
    # Nothing seen of A: it may rest any way, but its slot has no finger room whatever its rest, so the build
    # comes back to where an insertable slot is left for it (only B stays).
    assert undo_depth(CUBE.cells, PLACED_21178, {}, DEFAULT_LAYOUT, unknown=frozenset("A")) == 5
    assert backtrack_letters(DEFAULT_LAYOUT, assembly(PLACED_21178), {}) == ("P", "T", "L", "Z", "V")
