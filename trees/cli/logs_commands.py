"""`soma logs ...`: inspect the MCAP log of a run (info, timeline, tree, world, failures, plot, report) and
salvage a truncated one (recover)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

EPILOG = ("Logs are MCAP files in the ROS 2 profile: they also open in Foxglove, `ros2 bag play` and the "
          "rosbags library. Times are seconds since the run started.")


def _error(command: str, message: str) -> int:
    print(f"soma logs {command}: error: {message}", file=sys.stderr)
    return 2


def _guard(command: str, body: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Turn the reader's LogFileError (and unwritable outputs) into one clear line and exit code 2."""

    def handler(args: argparse.Namespace) -> int:
        from logs.reader import LogFileError

        try:
            return body(args)
        except LogFileError as exc:
            return _error(command, str(exc))
        except BrokenPipeError:
            # The reader of our output (e.g. `| head`) has gone: stop quietly, as Unix tools do.
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - replaces the dead stream until exit
            return 0
        except OSError as exc:
            return _error(command, f"{exc.filename or ''}: {exc.strerror or exc}")

    return handler


def _time(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected seconds since the run started (a number), got {text!r}") from None
    if value != value:  # NaN
        raise argparse.ArgumentTypeError("expected a number of seconds, got NaN")
    return value


def _open_soma(path: str) -> Any:
    from logs.reader import open_log

    log = open_log(path)
    try:
        log.require_soma()
    except Exception:
        log.close()
        raise
    return log


def cmd_info(args: argparse.Namespace) -> int:
    """Handler of `soma logs info`."""
    from logs.inspection import info_text
    from logs.reader import open_log

    with open_log(args.log) as log:
        print(info_text(log))
    return 0


def cmd_timeline(args: argparse.Namespace) -> int:
    """Handler of `soma logs timeline`."""
    from logs.inspection import timeline, timeline_text

    if args.start is not None and args.end is not None and args.start > args.end:
        return _error("timeline", f"--from {args.start} is after --to {args.end}")
    with _open_soma(args.log) as log:
        if args.node is not None and not any(n.path == args.node or n.name == args.node
                                             or n.path.endswith("/" + args.node) for n in log.tree_structure()):
            names = sorted({n.name for n in log.tree_structure()})
            import difflib

            close = difflib.get_close_matches(args.node, names, n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            return _error("timeline", f"no node named {args.node!r} in {args.log}{hint}")
        print(timeline_text(timeline(log, args.node, args.start, args.end)))
    return 0


def cmd_tree(args: argparse.Namespace) -> int:
    """Handler of `soma logs tree`."""
    from logs.inspection import tree_at_text

    with _open_soma(args.log) as log:
        at = log.duration if args.at is None else args.at
        print(tree_at_text(log, at, unicode=not args.ascii, color=args.color))
    return 0


def cmd_world(args: argparse.Namespace) -> int:
    """Handler of `soma logs world`."""
    from logs.inspection import world_at_text

    with _open_soma(args.log) as log:
        at = log.duration if args.at is None else args.at
        print(world_at_text(log, at))
    return 0


def _expand(paths: list[str]) -> list[Path]:
    out: list[Path] = []
    for p in map(Path, paths):
        out.extend(sorted(p.glob("*.mcap")) if p.is_dir() else [p])
    return out


def cmd_failures(args: argparse.Namespace) -> int:
    """Handler of `soma logs failures`."""
    from tqdm import tqdm

    from logs.inspection import failure_table, failure_table_text

    paths = _expand(args.logs)
    if not paths:
        return _error("failures", f"no .mcap files in {', '.join(args.logs)}")
    if len(paths) == 1:
        # One file: its problems are the answer, not a 'skipped' line.
        _open_soma(str(paths[0])).close()
    table = failure_table(tqdm(paths, desc="reading logs", unit="log", disable=len(paths) < 10, file=sys.stderr))
    print(failure_table_text(table))
    return 0 if table.runs else 2


def cmd_plot(args: argparse.Namespace) -> int:
    """Handler of `soma logs plot`."""
    from tqdm import tqdm

    from logs.plots import PLOTS

    out = Path(args.output)
    if out.exists() and not out.is_dir():
        return _error("plot", f"{out}: exists and is not a directory; expected a directory for the PNGs")
    out.mkdir(parents=True, exist_ok=True)
    with _open_soma(args.log) as log:
        for name, plot in tqdm(PLOTS, desc="plotting", unit="plot", file=sys.stderr):
            print(plot(log, out / name))
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    """Handler of `soma logs report`."""
    from logs.report import write_report

    with _open_soma(args.log) as log:
        print(write_report(log, args.output))
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    """Handler of `soma logs recover`."""
    from logs.reader import open_log
    from logs.recover import recover

    result = recover(args.broken, args.output)
    with open_log(args.output) as log:
        last = log.seconds(result.last_log_time) if result.messages else 0.0
    print(f"recovered {result.messages} messages on {result.channels} channels up to t = {last:.3f} s "
          f"into {args.output}\nread stopped at: {result.stopped_by}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `soma logs` and its sub-commands."""
    logs = subparsers.add_parser("logs", help="inspect run logs (MCAP) and salvage truncated ones",
                                 description="Inspect the MCAP log of a run afterwards.", epilog=EPILOG)
    sub = logs.add_subparsers(dest="logs_command", metavar="SUBCOMMAND")

    def show_help(_args: argparse.Namespace) -> int:
        logs.print_help()
        return 2

    logs.set_defaults(func=show_help)

    def add(name: str, handler: Callable[[argparse.Namespace], int], help_text: str, description: str,
            log_arg: bool = True) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=description, epilog=EPILOG)
        if log_arg:
            p.add_argument("log", metavar="RUN.mcap", help="the run log")
        p.set_defaults(func=_guard(name, handler))
        return p

    add("info", cmd_info, "mission, outcome, duration, channels, failures",
        "Summary of a log from its index (no full read): mission, outcome, duration, each channel with its type, "
        "message count and rate, and the failures. A log from another tool still lists its channels.")
    p = add("timeline", cmd_timeline, "node status changes in time order",
            "Every node status change in time order, optionally for one node (and its subtree) and a window.")
    p.add_argument("--node", metavar="NAME", help="a node name or slash-joined path; its subtree is included")
    p.add_argument("--from", dest="start", type=_time, metavar="T", help="from T seconds (inclusive)")
    p.add_argument("--to", dest="end", type=_time, metavar="T", help="up to T seconds (inclusive)")
    p = add("tree", cmd_tree, "the tree with each node's status at a time",
            "The tree with each node's status at time T, drawn like the live console view.")
    p.add_argument("--at", type=_time, metavar="T", help="seconds since the start (default: the end)")
    p.add_argument("--ascii", action="store_true", help="ASCII marks and branches instead of Unicode")
    p.add_argument("--color", action="store_true", help="colour the statuses with ANSI codes")
    p = add("world", cmd_world, "the assembly and the tracked pieces at a time",
            "The world model at time T: the assembly as ASCII layers (z = 0 first) and the tracked piece poses.")
    p.add_argument("--at", type=_time, metavar="T", help="seconds since the start (default: the end)")
    p = add("failures", cmd_failures, "the failure taxonomy table over one or many runs",
            "The failure taxonomy over runs: how each failed run ended, the success rate with a Wilson interval, "
            "and every failure event by category and kind.", log_arg=False)
    p.add_argument("logs", nargs="+", metavar="RUN.mcap", help="run logs, or directories of them")
    p = add("plot", cmd_plot, "PNG plots: skill Gantt chart, joint positions, placement decisions",
            "Write skills_gantt.png, joint_positions.png and placements.png into a directory.")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="directory for the PNGs (created)")
    p = add("report", cmd_report, "one self-contained HTML report",
            "Write one HTML page with the summary, the tree drawing, failures, placements and the plots embedded.")
    p.add_argument("-o", "--output", required=True, metavar="report.html", help="the HTML file to write")
    p = add("recover", cmd_recover, "salvage a truncated log into a valid one",
            "Copy every complete record of a truncated MCAP file (a killed run) into a new, finished file; "
            "what was still in the open chunk at the break is lost (at most about a second).", log_arg=False)
    p.add_argument("broken", metavar="BROKEN.mcap", help="the truncated log")
    p.add_argument("-o", "--output", required=True, metavar="OK.mcap", help="the file to write")
