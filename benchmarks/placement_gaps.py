"""Benchmark: the planned face gaps an insertion leaves to its placed neighbours (and to the fixture), with every
piece centred on its cells vs moved by `skills.nodes.clearance.clearance_shift` (with the placed neighbours only,
and with the rest of the build as well).

Over the Soma cube's 240 solutions (up to rotation and reflection), each built in `--orders` random bottom-up
orders, every placement that has a face neighbour gives its smallest planned gap (nominal 25 mm cubes on the
assembly's cells). A carried piece is 0.5-1.5 mm off at the pick, so a gap under ~1 mm is where the carried piece
catches a neighbour's edge. Also prints the largest planned cube-centre error against the cells (Verify's
tolerance is 6 mm).

Usage: .venv/bin/python benchmarks/placement_gaps.py [--orders 3] [--seed 0]
Lookahead knows the whole build order. The shipped PlanGrasp cannot: "first completion" leaves room for one
completion of the cube that keeps the pieces placed so far (what PlanGrasp did up to session 15; later choices may
leave it), "completions" for up to COMPLETIONS_LIMIT of them at once (the shipped rule; which completions the
stacking order allows is not checked here). Last line: `gaps <= 1 mm: centred <a>% vs first completion <b>% vs
completions <c>% vs lookahead <d>% of <n> placements`.
"""

from __future__ import annotations

import argparse

import numpy as np


def smallest_gaps(layout, target, centres, owner) -> float | None:
    """The smallest horizontal face gap (m) of a piece's planned cubes to the placed cubes and the fixture."""
    from skills.nodes.clearance import face_gaps

    gaps = face_gaps(layout, target, centres, owner, fixture=True)
    return min(gaps) if gaps else None


def build(layout, pieces, order, mode: str, letters=None) -> tuple[list[float], float]:
    """Place `pieces` (cell lists of the cube, of `letters`) in `order` ("centred", "clearance shift" with the placed
    neighbours only, "first completion" / "completions" leaving room for one / several of the cube's completions, or
    "lookahead": for the pieces still to come); the smallest gap of each placement with a neighbour, and the
    largest planned cube error against the cells (m)."""
    from skills.nodes.clearance import clearance_shift
    from skills.nodes.geometry import assembly_point, planned_centres
    from skills.nodes.sequence import COMPLETIONS_LIMIT, solution_completions
    from world_model.puzzle.figure import CUBE

    owner: dict = {}
    placed = []
    out, worst = [], 0.0
    for step, index in enumerate(order):
        cells = pieces[index]
        futures = [[pieces[i] for i in order[step + 1:]]] if mode == "lookahead" else []
        if mode in ("first completion", "completions"):
            done = [(letters[i], pieces[i]) for i in order[:step]]
            futures = solution_completions(CUBE.cells, done, (letters[index], cells),
                                           limit=1 if mode == "first completion" else COMPLETIONS_LIMIT)
        shift = np.zeros(2) if mode == "centred" else clearance_shift(layout, cells, placed, futures=futures)
        centres = planned_centres(layout, cells, None, shift)
        gap = smallest_gaps(layout, cells, centres, owner)
        if gap is not None:
            out.append(gap)
        error = np.linalg.norm(centres - np.array([assembly_point(layout, c) for c in cells]), axis=1)
        worst = max(worst, float(error.max()))
        placed.append((cells, shift))
        owner.update({c: centre for c, centre in zip(cells, centres, strict=True)})
    return out, worst


def main(argv: list[str] | None = None) -> int:
    """Print the table and the last line."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--orders", type=int, default=3, help="random bottom-up build orders per solution")
    parser.add_argument("--seed", type=int, default=0, help="seed of the build orders")
    args = parser.parse_args(argv)

    from world_model.cell_layout import DEFAULT_LAYOUT
    from world_model.puzzle.board import board_of
    from world_model.puzzle.figure import CUBE
    from world_model.puzzle.solver import solution_ids, to_solution

    board = board_of(CUBE.cells)
    solutions = [to_solution(board, ids) for ids in solution_ids(board, up_to="rotation+reflection")]
    rows = {}
    for name in ("centred", "clearance shift", "first completion", "completions", "lookahead"):
        gaps, worst = [], 0.0
        order_rng = np.random.default_rng(args.seed)  # the same orders for every mode
        for solution in solutions:
            pieces = [[tuple(int(v) for v in c) for c in p.cells] for p in solution]
            letters = [p.piece for p in solution]
            for _ in range(args.orders):
                keys = order_rng.random(len(pieces))
                order = sorted(range(len(pieces)), key=lambda i: (min(c[2] for c in pieces[i]), keys[i]))
                got, w = build(DEFAULT_LAYOUT, pieces, order, name, letters)
                gaps += got
                worst = max(worst, w)
        rows[name] = (np.array(gaps) * 1000, worst * 1000)
    print(f"{len(solutions)} solutions x {args.orders} orders; smallest planned face gap per placement (mm)")
    print(f"{'placement':16s} {'n':>6s} {'<=0':>7s} {'<=0.5':>7s} {'<=1.0':>7s} {'<=1.5':>7s} {'median':>7s} "
          f"{'max cube err':>13s}")
    for name, (g, worst) in rows.items():
        print(f"{name:16s} {len(g):6d} {np.mean(g <= 1e-6):7.1%} {np.mean(g <= 0.5):7.1%} {np.mean(g <= 1.0):7.1%} "
              f"{np.mean(g <= 1.5):7.1%} {np.median(g):7.2f} {worst:13.2f}")
    (c, _), (f, _), (m, _), (a, _) = (rows[k] for k in ("centred", "first completion", "completions", "lookahead"))
    print(f"gaps <= 1 mm: centred {100 * np.mean(c <= 1.0):.1f}% vs first completion {100 * np.mean(f <= 1.0):.1f}% "
          f"vs completions {100 * np.mean(m <= 1.0):.1f}% vs lookahead {100 * np.mean(a <= 1.0):.1f}% of {len(m)} "
          f"placements")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
