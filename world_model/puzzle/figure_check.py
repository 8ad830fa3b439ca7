"""Everything `soma figure check` reports about a figure: solution counts, whether it can be built from
above, and one solution with its best executable order."""

from __future__ import annotations

import time
from dataclasses import dataclass

from world_model.puzzle.assembly import best_order_ids, order_ids
from world_model.puzzle.board import board_of
from world_model.puzzle.figure import Figure, render_layers
from world_model.puzzle.placements import Placement
from world_model.puzzle.solver import Solution, solution_ids, to_solution


@dataclass(frozen=True, slots=True)
class FigureCheck:
    """Solution counts (all, up to rotation, up to rotation and reflection), how many can be built from
    above, one solution (a buildable one when there is one) with its best order, and the search time."""

    figure: Figure
    solutions: int
    up_to_rotation: int
    up_to_reflection: int
    buildable: int
    example: Solution | None
    order: tuple[Placement, ...] | None
    seconds: float


def check_figure(figure: Figure) -> FigureCheck:
    """Solve the figure completely and look for executable orders."""
    start = time.perf_counter()
    board = board_of(figure.cells)
    ids = solution_ids(board)
    buildable = [s for s in ids if order_ids(board, s) is not None]
    example_ids = buildable[0] if buildable else (ids[0] if ids else None)
    example = None if example_ids is None else to_solution(board, example_ids)
    order = None
    if buildable:
        best = best_order_ids(board, buildable[0])
        order = None if best is None else tuple(board.placements[i] for i in best[0])
    return FigureCheck(
        figure=figure,
        solutions=len(ids),
        up_to_rotation=len(solution_ids(board, "rotation")) if ids else 0,
        up_to_reflection=len(solution_ids(board, "rotation+reflection")) if ids else 0,
        buildable=len(buildable),
        example=example,
        order=order,
        seconds=time.perf_counter() - start,
    )


def render_solution(solution: Solution) -> str:
    """ASCII layers of a solution, each cell shown by its piece letter."""
    return render_layers({c: p.piece for p in solution for c in p.cells})


def render_order(order: tuple[Placement, ...]) -> str:
    """ASCII layers of an order, each cell shown by the step (1-7) that fills it."""
    return render_layers({c: str(step) for step, p in enumerate(order, start=1) for c in p.cells})
