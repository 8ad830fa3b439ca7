"""`soma figure ...`: inspect target figures (the cube, shipped figures, or a figure YAML file)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `figure` command group and its sub-commands."""
    figure = subparsers.add_parser(
        "figure",
        help="inspect Soma target figures",
        description="Inspect Soma target figures: the cube, the shipped figures, or any figure YAML file.",
    )
    commands = figure.add_subparsers(dest="figure_command", metavar="SUBCOMMAND")
    figure.set_defaults(func=lambda args: _help(figure))

    check = commands.add_parser(
        "check",
        help="validate a figure, count its solutions and show one with its assembly order",
        description=(
            "Validate a figure (27 cells, no duplicates, connected, resting on the floor), count its "
            "solutions (all, up to rotation, up to rotation and reflection), say whether it can be built "
            "from above (each piece lowered straight down onto the floor or onto placed cubes), and print "
            "one solution and its order as ASCII layers, bottom layer first. Exit code 0 when the figure "
            "can be built, 1 when it has no solution or none can be built from above, 2 on bad input."
        ),
    )
    check.add_argument("figure", metavar="FIGURE", help="a figure YAML file, or the name of a shipped figure")
    check.set_defaults(func=_check)

    listing = commands.add_parser(
        "list", help="list the shipped figures", description="List the figures shipped with Soma BT."
    )
    listing.set_defaults(func=_list)


def _help(parser: argparse.ArgumentParser) -> int:
    parser.print_help()
    return 2


def _resolve(spec: str):
    from world_model.puzzle.figure import load_figure, named_figure

    if Path(spec).suffix in (".yaml", ".yml") or Path(spec).exists():
        return load_figure(spec)
    return named_figure(spec)


def _check(args: argparse.Namespace) -> int:
    from world_model.puzzle.figure import FigureError, render_layers
    from world_model.puzzle.figure_check import check_figure, render_order, render_solution

    try:
        figure = _resolve(args.figure)
    except FigureError as exc:
        print(f"soma figure check: {exc}", file=sys.stderr)
        return 2
    nx, ny, nz = figure.size
    print(f"figure {figure.name}: {len(figure.cells)} cells, {nx} x {ny} x {nz}")
    if figure.description:
        print(f"  {figure.description}")
    print(render_layers({c: "#" for c in figure.cells}))
    result = check_figure(figure)
    if result.solutions == 0:
        print(f"no solution: the search of every placement found none in {result.seconds:.3f} s")
        return 1
    print(
        f"solutions: {result.solutions} ({result.up_to_rotation} up to rotation, "
        f"{result.up_to_reflection} up to rotation and reflection), searched in {result.seconds:.3f} s"
    )
    if result.buildable == 0:
        print(
            "built from above: no; no solution has an order in which every piece is lowered straight down and rests on something"
        )
        print("one solution (pieces by letter):")
        print(render_solution(result.example))
        return 1
    print(
        f"built from above: yes, {result.buildable} of {result.solutions} solutions have an executable order"
    )
    print("one solution (pieces by letter):")
    print(render_solution(result.example))
    print(
        "its order (ground first, low first): "
        + ", ".join(f"{k}. {p.piece}" for k, p in enumerate(result.order, 1))
    )
    print(render_order(result.order))
    return 0


def _list(args: argparse.Namespace) -> int:
    from world_model.puzzle.figure import named_figure, named_figures

    for name in named_figures():
        figure = named_figure(name)
        nx, ny, nz = figure.size
        print(f"{name:10s} {nx} x {ny} x {nz}  {figure.description}")
    return 0
