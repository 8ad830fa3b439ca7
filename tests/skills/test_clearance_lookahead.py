"""The clearance shift with the rest of the build: interlocked pieces in one layer keep room for each other when the
earlier ones are shifted with the later ones in view (cube seeds 40107, 40279, 40284 failed three times on a Z
between a B and an L, each centred as it came)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.clearance import clearance_shift, face_gaps
from skills.nodes.geometry import planned_centres
from skills.nodes.sequence import COMPLETIONS_LIMIT, solution_completions
from world_model.cell_layout import DEFAULT_LAYOUT as LAYOUT
from world_model.puzzle.board import board_of
from world_model.puzzle.figure import CUBE
from world_model.puzzle.solver import solution_ids, to_solution

PLACEMENTS = [to_solution(board_of(CUBE.cells), ids) for ids in solution_ids(board_of(CUBE.cells), up_to="rotation+reflection")]
SOLUTIONS = [[[tuple(int(v) for v in c) for c in p.cells] for p in solution] for solution in PLACEMENTS]

# The build of seeds 40107, 40279 and 40284 (the DQN's order), from their logs.
SEED_40107 = [
    [(0, 2, 0), (1, 1, 0), (1, 2, 0)],  # V
    [(0, 0, 0), (0, 1, 0), (0, 1, 1), (1, 0, 0)],  # B
    [(2, 0, 0), (2, 0, 1), (2, 1, 0), (2, 2, 0)],  # L
    [(0, 0, 1), (1, 0, 1), (1, 1, 1), (2, 1, 1)],  # Z, whose two notches hold B's and L's upper cubes
    [(1, 2, 1), (2, 1, 2), (2, 2, 1), (2, 2, 2)],  # A
    [(0, 1, 2), (0, 2, 1), (0, 2, 2), (1, 2, 2)],  # P
    [(0, 0, 2), (1, 0, 2), (1, 1, 2), (2, 0, 2)],  # T
]


def smallest_gap(target, centres, owner) -> float:
    """The smallest horizontal face gap (m) from a piece's planned cubes to the placed ones (owner: cell -> centre)."""
    return min(face_gaps(LAYOUT, target, centres, owner), default=float("inf"))


def build(pieces, lookahead: bool) -> list[float]:
    """Each placement's smallest gap when `pieces` are placed in order, with or without the rest in view."""
    placed, owner, out = [], {}, []
    for i, cells in enumerate(pieces):
        shift = clearance_shift(LAYOUT, cells, placed, futures=[pieces[i + 1:]] if lookahead else ())
        centres = planned_centres(LAYOUT, cells, None, shift)
        out.append(smallest_gap(cells, centres, owner))
        placed.append((cells, shift))
        owner.update(zip(cells, centres, strict=True))
    return out


def test_the_interlocked_z_has_room_only_with_the_rest_in_view():
    greedy, ahead = build(SEED_40107, False), build(SEED_40107, True)
    assert greedy[3] < 0.0  # Z overlaps L (-0.4 mm planned): no room at all
    assert ahead[3] > 0.0014  # 1.5 mm: V, placed first and centred, leaves the chain L < Z < B < V no more
    assert min(ahead[1:]) > 0.001


def build_with_completions(index: int, order: list[int], limit: int) -> list[float]:
    """Each placement's smallest gap when solution `index` is built in `order`, each shifted with room for up to
    `limit` of the cube's completions that keep the pieces placed so far (the build's own among them or not)."""
    pieces, letters = SOLUTIONS[index], [p.piece for p in PLACEMENTS[index]]
    placed, owner, out = [], {}, []
    for step, i in enumerate(order):
        done = [(letters[j], pieces[j]) for j in order[:step]]
        futures = solution_completions(CUBE.cells, done, (letters[i], pieces[i]), limit=limit)
        shift = clearance_shift(LAYOUT, pieces[i], placed, futures=futures)
        centres = planned_centres(LAYOUT, pieces[i], None, shift)
        out.append(smallest_gap(pieces[i], centres, owner))
        placed.append((pieces[i], shift))
        owner.update(zip(pieces[i], centres, strict=True))
    return out


# Builds in which room for the first completion the solver lists planned no gap at all to a placed neighbour
# (benchmarks/placement_gaps.py --orders 1; solution index, build order). In trials the same: the first piece was
# shifted 3 mm for one completion, and the build went on by another (seeds 101063, 101143: -0.41 and -0.22 mm).
SQUEEZED_BY_ONE_COMPLETION = [(35, [0, 4, 2, 3, 6, 5, 1]), (59, [0, 5, 3, 4, 6, 1, 2]), (85, [5, 4, 0, 1, 3, 6, 2])]


def test_room_for_every_completion_keeps_a_millimetre_where_room_for_one_kept_none():
    for index, order in SQUEEZED_BY_ONE_COMPLETION:
        assert min(build_with_completions(index, order, limit=1)[1:]) < 1e-6
        assert min(build_with_completions(index, order, limit=COMPLETIONS_LIMIT)[1:]) > 0.0009


def test_a_completion_the_placed_pieces_leave_no_room_for_is_dropped():
    # Along x, a future cube at (1, 2, 0) between two placed cubes shifted 2.8 mm towards it has 0.2 mm a side:
    # that completion is not one the placed pieces allow. Balancing against it would leave the target centred.
    placed = [([(2, 0, 0)], (-0.002, 0.0)), ([(0, 2, 0)], (0.0028, 0.0)), ([(2, 2, 0)], (-0.0028, 0.0))]
    target = [(0, 0, 0), (0, 1, 0)]
    roomy, squeezed = [[(1, 0, 0)]], [[(1, 0, 0)], [(1, 2, 0)]]
    alone = clearance_shift(LAYOUT, target, placed, futures=[roomy])
    assert alone[0] < -0.001  # the target makes room for the cube at (1, 0, 0)
    assert (clearance_shift(LAYOUT, target, placed, futures=[roomy, squeezed]) == alone).all()


def test_the_only_completion_is_kept_even_short_of_room():
    # Fresh seed 102007: V and B placed (shifts as Verify measured them), L next; its only completion holds the Z
    # between L's and B's upper cubes, which cannot keep 0.5 mm. Dropped, L stayed centred in y and left Z 0.07 mm.
    placed = [(SEED_40107[0], (0.00134, 0.00152)), (SEED_40107[1], (-0.00057, 0.00065))]
    rest = SEED_40107[3:]
    shift = clearance_shift(LAYOUT, SEED_40107[2], placed, futures=[rest])
    assert abs(shift[1] + 0.00075) < 1e-6  # L as far from Z as its 4.5 mm cell-error bound allows
    placed.append((SEED_40107[2], tuple(shift)))
    owner = {c: x for cells, sh in placed for c, x in zip(cells, planned_centres(LAYOUT, cells, None, sh), strict=True)}
    z_shift = clearance_shift(LAYOUT, SEED_40107[3], placed, futures=[rest[1:]])
    z_gap = smallest_gap(SEED_40107[3], planned_centres(LAYOUT, SEED_40107[3], None, z_shift), owner)
    assert z_gap > 0.0003


def test_without_a_future_the_shift_is_the_single_piece_rule():
    cells = SEED_40107[3]
    placed = [(p, (0.0, 0.0)) for p in SEED_40107[:3]]
    assert (clearance_shift(LAYOUT, cells, placed) == clearance_shift(LAYOUT, cells, placed, futures=[[]])).all()


@given(st.integers(0, len(SOLUTIONS) - 1), st.randoms(use_true_random=False))
def test_with_the_whole_build_in_view_every_gap_is_over_a_millimetre(index, rnd):
    pieces = SOLUTIONS[index]
    order = sorted(pieces, key=lambda p: (min(c[2] for c in p), rnd.random()))
    assert min(build(order, True)[1:]) > 0.001


def test_a_completion_fills_the_figure_after_the_step():
    import numpy as np

    from skills.nodes.geometry import RestingGrid
    from skills.nodes.sequence import completions_after
    from world_model.puzzle.rotations import normalize

    placed = [("V", tuple(SEED_40107[0]))]
    step = ("B", tuple(SEED_40107[1]))
    letters = "VBLZAPT"
    grids = {k: RestingGrid(0.0, np.zeros(3), normalize(cells), LAYOUT.cube_size)
             for k, cells in zip(letters, SEED_40107, strict=True) if k != "V"}
    rest = completions_after(CUBE.cells, placed, step, grids, LAYOUT, limit=1)[0]
    assert sorted(k for k, _ in rest) == sorted("LZAPT")
    filled = {c for _, cells in [*placed, step, *rest] for c in cells}
    assert filled == set(CUBE.cells)
