"""Executable assembly orders: lowered straight down, resting on the floor or on placed cubes."""

import statistics

from hypothesis import given
from hypothesis import strategies as st

from world_model.puzzle import assembly, solver
from world_model.puzzle.action_space import CUBE_CELLS
from world_model.puzzle.board import board_of

CUBE = board_of(CUBE_CELLS)
ALL_IDS = solver.solution_ids(CUBE)


def executable_by_cells(order, placed=()):
    """Independent check of the build rules on plain cell sets."""
    filled = {c for p in placed for c in p.cells}
    for p in order:
        own = set(p.cells)
        if own & filled:
            return False
        for x, y, z in p.cells:
            if any(cx == x and cy == y and cz > z for cx, cy, cz in filled):
                return False
            below = (x, y, z - 1)
            if z > 0 and below not in own and below not in filled:
                return False
        filled |= own
    return True


def test_every_cube_solution_has_an_order_and_every_piece_order_builds_one():
    counts = []
    piece_orders = set()
    for ids in ALL_IDS:
        orders = list(assembly.all_order_ids(CUBE, ids))
        counts.append(len(orders))
        piece_orders.update(tuple(CUBE.piece_of[i] for i in order) for order in orders)
    assert min(counts) == 6 and max(counts) == 132
    assert round(statistics.mean(counts), 1) == 47.6
    assert len(piece_orders) == 5040


@given(st.integers(0, len(ALL_IDS) - 1))
def test_orders_returned_are_executable(index):
    solution = solver.to_solution(CUBE, ALL_IDS[index])
    found = assembly.find_order(solution, CUBE_CELLS)
    best = assembly.best_order(solution, CUBE_CELLS)
    orders = assembly.all_orders(solution, CUBE_CELLS)
    assert found in orders and best in orders
    assert all(executable_by_cells(o) and assembly.is_executable(o, CUBE_CELLS) for o in orders)
    assert all(set(o) == set(solution) and len(o) == 7 for o in orders)
    assert assembly.has_order(solution, CUBE_CELLS)


@given(st.integers(0, len(ALL_IDS) - 1))
def test_best_order_is_the_cheapest_executable_order(index):
    ids = ALL_IDS[index]
    order, cost = assembly.best_order_ids(CUBE, ids)

    def total(o):
        occ = 0
        result = 0.0
        for step, pid in enumerate(o):
            result += assembly.ground_first_cost(CUBE.placements[pid], step, frozenset(CUBE.cells_of(occ)))
            occ |= CUBE.masks[pid]
        return result

    costs = [total(o) for o in assembly.all_order_ids(CUBE, ids)]
    assert abs(cost - min(costs)) < 1e-9 and abs(total(order) - cost) < 1e-9
    # Ground first: the first piece of the best order touches the floor.
    assert min(z for _, _, z in CUBE.placements[order[0]].cells) == 0


def test_rule_violations_are_not_executable():
    solution = solver.to_solution(CUBE, ALL_IDS[0])
    top = max(solution, key=lambda p: min(z for _, _, z in p.cells))
    assert min(z for _, _, z in top.cells) > 0
    assert not assembly.is_executable([top], CUBE_CELLS)  # nothing under it yet
    order = assembly.find_order(solution, CUBE_CELLS)
    assert not assembly.is_executable(tuple(reversed(order)), CUBE_CELLS)


def test_feasibility_hook_vetoes_steps():
    solution = solver.to_solution(CUBE, ALL_IDS[7])
    assert assembly.find_order(solution, CUBE_CELLS, hook=lambda p, placed: False) is None
    no_p_first = assembly.find_order(
        solution, CUBE_CELLS, hook=lambda p, placed: p.piece != "P" or bool(placed)
    )
    if no_p_first is not None:
        assert no_p_first[0].piece != "P"
    seen = []
    assembly.find_order(solution, CUBE_CELLS, hook=lambda p, placed: seen.append(len(placed)) or True)
    assert seen[0] == 0 and max(seen) >= 20


def test_orders_after_a_partial_assembly():
    solution = solver.to_solution(CUBE, ALL_IDS[42])
    order = assembly.find_order(solution, CUBE_CELLS)
    assert assembly.is_executable(order[3:], CUBE_CELLS, placed=order[:3])
    assert not assembly.is_executable(order[:1], CUBE_CELLS, placed=order[:3])  # overlaps a placed piece
