"""`soma run`, `soma validate`, `soma draw` and `soma nodes`: missions from the command line."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
from pathlib import Path
from typing import Any

# Modules that register node types on import; a module that does not exist yet is skipped.
NODE_MODULES: tuple[str, ...] = ("skills.nodes",)
DRAW_FORMATS = ("svg", "png", "pdf")


def _error(command: str, message: str) -> int:
    print(f"soma {command}: error: {message}", file=sys.stderr)
    return 2


def import_node_modules() -> None:
    """Import every module in NODE_MODULES that exists, so their node types are registered."""
    for name in NODE_MODULES:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not name.startswith(exc.name):
                raise


def _load(args: argparse.Namespace, path: str) -> Any:
    """The mission at `path` with the --substitute rules applied (MissionError on bad input)."""
    from trees.mission import load_mission, load_substitutions
    from trees.runner import WORLD_SECTIONS

    import_node_modules()
    rules = []
    for rules_path in getattr(args, "substitute", None) or ():
        rules.extend(load_substitutions(rules_path))
    return load_mission(path, provided=WORLD_SECTIONS, substitutions=rules)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _wiring() -> Any:
    """trees.wiring (which builds the simulated cell for missions with a `driver:` section), or None."""
    try:
        return importlib.import_module("trees.wiring")
    except ModuleNotFoundError as exc:
        if exc.name != "trees.wiring":
            raise
        return None


def _has_driver_section(path: str) -> bool:
    """Whether the file parses as a mapping with a `driver:` key (bad files are reported later)."""
    from trees.mission import MissionError, parse_yaml

    try:
        data = parse_yaml(Path(path).read_text(encoding="utf-8"), path)
    except (OSError, UnicodeDecodeError, MissionError):
        return False
    return isinstance(data, dict) and "driver" in data


def _run_wired(wiring: Any, args: argparse.Namespace) -> int:
    """`soma run` of a mission with a `driver:` section: trees.wiring builds the cell and runs it."""
    from trees.mission import MissionError

    if args.substitute or args.clock or args.rate is not None:
        return _error("run", "--substitute, --clock and --rate apply to bare trees; a mission with a "
                             "'driver:' section sets them in its sections")
    progress = None if args.print == "quiet" else sys.stdout
    try:
        report = wiring.run_mission_file(args.mission, seed=args.seed, progress=progress,
                                         max_ticks=args.max_ticks, timeout_s=args.timeout)
    except MissionError as exc:
        return _error("run", str(exc))
    print(report.summary())
    if report.stopped_by == "interrupted":
        print("soma run: interrupted; the tree was halted cleanly", file=sys.stderr)
        return 130
    return 0 if report.success else 1


def _check_run_options(args: argparse.Namespace) -> str | None:
    """The first problem with the numeric options of `soma run`, or None."""
    if args.rate is not None and not 0 < args.rate <= 10_000:
        return f"--rate must be in (0, 10000] Hz, got {args.rate}"
    if args.max_ticks is not None and args.max_ticks < 1:
        return f"--max-ticks must be >= 1, got {args.max_ticks}"
    if args.timeout is not None and not args.timeout > 0:
        return f"--timeout must be > 0 seconds, got {args.timeout}"
    if not args.interval >= 0:
        return f"--interval must be >= 0 seconds, got {args.interval}"
    return None


def cmd_run(args: argparse.Namespace) -> int:
    """Handler of `soma run`."""
    problem = _check_run_options(args)
    if problem is not None:
        return _error("run", problem)
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        return _run_mission(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_mission(args: argparse.Namespace) -> int:
    """`soma run` after its options are checked, with SIGTERM turned into a clean interrupt."""
    from trees.console import ConsolePrinter, format_summary
    from trees.engine import NodeTickError
    from trees.mission import MissionError
    from trees.runner import make_clock, run

    wiring = _wiring() if _has_driver_section(args.mission) else None
    if wiring is not None and wiring.is_wired_mission(args.mission):
        return _run_wired(wiring, args)
    if args.seed is not None:
        return _error("run", "--seed applies to missions with a 'driver:' section")
    try:
        mission = _load(args, args.mission)
    except MissionError as exc:
        return _error("run", str(exc))
    printer = ConsolePrinter(
        mission.tree, mode=args.print, interval_s=args.interval, unicode=False if args.ascii else None
    )
    clock = make_clock(args.clock or mission.clock)
    try:
        result = run(
            mission,
            clock,
            args.rate,
            observers=[printer],
            max_ticks=args.max_ticks,
            timeout_s=args.timeout,
        )
    except NodeTickError as exc:
        location = mission.location_of(mission.tree.node(exc.path))
        print(f"soma run: {location}: {exc}", file=sys.stderr)
        return 1
    if args.print != "quiet":
        print(printer.render())
    print(format_summary(result, mission.tree, printer.change_count))
    if result.stopped_by == "interrupted":
        print(f"soma run: interrupted; the tree was halted cleanly after {result.ticks} ticks", file=sys.stderr)
    return result.exit_code


def cmd_validate(args: argparse.Namespace) -> int:
    """Handler of `soma validate`."""
    from trees.mission import MissionError

    status = 0
    for path in args.missions:
        try:
            mission = _load(args, path)
        except MissionError as exc:
            _error("validate", str(exc))
            status = 2
            continue
        subs = f", {len(mission.substituted)} substituted" if mission.substituted else ""
        print(
            f"ok: {path}: mission '{mission.name}', {len(mission.tree)} nodes{subs}, "
            f"{mission.rate_hz:g} Hz, {mission.clock} clock"
        )
    return status


def cmd_draw(args: argparse.Namespace) -> int:
    """Handler of `soma draw`."""
    import shutil
    import subprocess

    from trees.engine import render_tree, to_dot
    from trees.mission import MissionError

    try:
        mission = _load(args, args.mission)
    except MissionError as exc:
        return _error("draw", str(exc))
    structure = mission.tree.structure()
    if args.output is None:
        print(render_tree(structure, unicode=not args.ascii, show_params=args.params))
        return 0
    out = Path(args.output)
    suffix = out.suffix.lower().lstrip(".")
    if suffix not in (*DRAW_FORMATS, "dot"):
        return _error("draw", f"{out}: unknown output format '.{suffix}' (expected .dot, .svg, .png or .pdf)")
    dot_text = to_dot(structure, title=mission.name)
    try:
        if suffix == "dot":
            out.write_text(dot_text, encoding="utf-8")
            print(f"wrote {out}")
            return 0
        dot = shutil.which("dot")
        if dot is None:
            dot_path = out.with_suffix(".dot")
            dot_path.write_text(dot_text, encoding="utf-8")
            print(f"graphviz 'dot' is not on PATH; wrote {dot_path} instead "
                  f"(render it with: dot -T{suffix} {dot_path} -o {out})")
            return 0
    except OSError as exc:
        return _error("draw", f"cannot write {out}: {exc.strerror or exc}")
    done = subprocess.run([dot, f"-T{suffix}", "-o", str(out)], input=dot_text, text=True,
                          capture_output=True, check=False)
    if done.returncode != 0:
        return _error("draw", f"dot failed: {done.stderr.strip().splitlines()[-1] if done.stderr else done.returncode}")
    print(f"wrote {out}")
    return 0


def cmd_nodes(args: argparse.Namespace) -> int:
    """Handler of `soma nodes`."""
    from trees.engine import REGISTRY
    from trees.engine.node import child_count_text
    from trees.engine.schema import type_label

    import_node_modules()
    if args.type is None:
        width = max(len(n) for n in REGISTRY.names())
        for name in REGISTRY.names():
            node_type = REGISTRY.get(name)
            print(f"{name:<{width}}  {node_type.kind:<9}  {node_type.doc}")
        return 0
    if args.type not in REGISTRY:
        hint = REGISTRY.suggest(args.type)
        return _error("nodes", f"unknown node type '{args.type}'" + (f"; did you mean {', '.join(hint)}?" if hint else ""))
    node_type = REGISTRY.get(args.type)
    print(f"{node_type.name} ({node_type.kind}): {node_type.doc}")
    if node_type.kind in ("control", "decorator"):
        print(f"  children: {child_count_text(node_type.min_children, node_type.max_children)}")
    for param in node_type.params:
        default = "required" if param.required else f"default {param.default!r}"
        unit = f" [{param.unit}]" if param.unit else ""
        print(f"  param {param.name}: {type_label(param.type)}{unit}, {default}. {param.doc}")
    for port in node_type.ports:
        print(f"  port  {port.name} ({port.direction}, {type_label(port.type)}, entry '{port.default_key}'). {port.doc}")
    return 0


def _add_substitute(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--substitute", metavar="RULES.yaml", action="append",
        help="replace nodes by name/path/type glob with scripted leaves or other types (repeatable)",
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add run, validate, draw and nodes to the `soma` parser."""
    run = subparsers.add_parser(
        "run", help="run a mission until its tree finishes",
        description="Tick the mission's tree at its rate on a simulated (default) or wall clock until it "
                    "finishes, times out or is stopped. A mission with a 'driver:' section is run on the "
                    "simulated cell that trees.wiring builds. Ctrl-C halts the tree cleanly. Exit code: 0 "
                    "on SUCCESS, 1 on FAILURE or an exhausted budget, 2 on a bad mission, 130 if interrupted.",
    )
    run.add_argument("mission", help="mission YAML file, e.g. trees/missions/demo.yaml")
    _add_substitute(run)
    run.add_argument("--seed", type=int, help="episode seed (missions with a 'driver:' section)")
    run.add_argument("--clock", choices=("sim", "wall"), help="override the mission's clock kind")
    run.add_argument("--rate", type=float, metavar="HZ", help="override the mission's tick rate")
    run.add_argument("--max-ticks", type=int, metavar="N", help="stop (and halt) after N ticks")
    run.add_argument("--timeout", type=float, metavar="S", help="stop after S seconds of clock time")
    run.add_argument("--print", choices=("tree", "changes", "quiet"), default="tree",
                     help="live output: the tree with statuses (default), each status change, or nothing")
    run.add_argument("--interval", type=float, default=0.5, metavar="S",
                     help="at most one live tree per S seconds of wall time (default 0.5)")
    run.add_argument("--ascii", action="store_true", help="ASCII instead of Unicode tree drawing")
    run.set_defaults(func=cmd_run)

    validate = subparsers.add_parser(
        "validate", help="check missions without running them",
        description="Load each mission and check node types, parameters, children, ports, subtrees and "
                    "blackboard entries without ticking anything. Exit code 2 if any file has an error.",
    )
    validate.add_argument("missions", nargs="+", metavar="MISSION", help="mission YAML file(s)")
    _add_substitute(validate)
    validate.set_defaults(func=cmd_validate)

    draw = subparsers.add_parser(
        "draw", help="draw a mission's tree (text, DOT, or SVG/PNG/PDF with graphviz)",
        description="Print the tree as text, or write it with -o: .dot always works; .svg/.png/.pdf "
                    "use graphviz 'dot' when it is on PATH and otherwise write the .dot file next to it.",
    )
    draw.add_argument("mission", help="mission YAML file")
    draw.add_argument("-o", "--output", metavar="FILE", help="output file (.dot, .svg, .png, .pdf)")
    draw.add_argument("--ascii", action="store_true", help="ASCII instead of Unicode (text output)")
    draw.add_argument("--params", action="store_true", help="show parameters in the text output")
    _add_substitute(draw)
    draw.set_defaults(func=cmd_draw)

    nodes = subparsers.add_parser(
        "nodes", help="list registered node types, or describe one",
        description="Without TYPE: every registered node type with its kind. With TYPE: its children, "
                    "parameters (type, unit, default) and blackboard ports.",
    )
    nodes.add_argument("type", nargs="?", help="a node type name, e.g. Retry")
    nodes.set_defaults(func=cmd_nodes)
