"""Entry point of the `soma` console script: builds the parser from the command-group modules."""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

# Each module defines `register(subparsers)`; it adds its sub-commands with `set_defaults(func=handler)`,
# where `handler(args) -> int` returns the exit code. Heavy imports stay inside the handlers so
# `soma --help` answers at once.
COMMAND_MODULES: tuple[str, ...] = (
    "trees.cli.mission_commands",
    "trees.cli.figure_commands",
    "trees.cli.policy_commands",
    "trees.cli.logs_commands",
    "trees.cli.trial_commands",
)


def build_parser() -> argparse.ArgumentParser:
    """The full `soma` parser with every command group that is installed."""
    parser = argparse.ArgumentParser(
        prog="soma",
        description=(
            "Soma BT: behavior trees that assemble Soma puzzles with a Doosan M0609 "
            "(MuJoCo simulation by default, ROS 2 on the real cell)."
        ),
        epilog="Run 'soma COMMAND --help' for the options of one command.",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            # A command group that is not written yet is simply absent; any other import error is a bug.
            if exc.name != name:
                raise
            continue
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse the arguments, run the chosen command and return its exit code."""
    # placo's C++ stack imports its collision library under an old name; the warning is noise to users.
    warnings.filterwarnings("ignore", message=".*update your 'hppfcl' imports.*", category=DeprecationWarning)
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("soma: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
