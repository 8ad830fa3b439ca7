"""What `soma logs` prints: the summary, the status timeline, the tree at a time, the world at a time, and the
failure taxonomy over many runs. Pure functions of an open RunLog (or of paths) returning text or rows."""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from logs import topics as tp
from logs.reader import RunLog, StatusRecord, open_log
from logs.records import PieceTrack, TreeNodeInfo, WorldSnapshot
from logs.topics import RECOVERED_METADATA
from trees.engine.render import render_tree
from trees.engine.status import Status
from trees.engine.tree import NodeInfo
from world_model.failures import FAILURE_KINDS, FailureCategory
from world_model.success_rate import wilson_interval


def _utc(ns: int) -> str:
    return dt.datetime.fromtimestamp(ns / 1e9, tz=dt.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


def _size(n: int) -> str:
    for unit in ("B", "KB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000  # type: ignore[assignment]
    return f"{n} B"


def info_text(log: RunLog) -> str:
    """Mission, outcome, duration, channels with counts and rates, and the failures summary."""
    lines = [f"file      {log.path} ({_size(log.path.stat().st_size)})"]
    if log.is_soma_log:
        outcome, detail = log.outcome
        lines += [f"mission   {log.mission}",
                  f"outcome   {outcome}" + (f" ({detail})" if detail else ""),
                  f"duration  {log.duration:.1f} s (started {_utc(log.start_ns)})"]
        recovered = log.metadata.get(RECOVERED_METADATA)
        if recovered is not None:
            lines.append(f"recovered from {recovered.get('source', '?')}: {recovered.get('messages', '?')} messages "
                         "kept; the tail after the last flushed chunk is lost")
    else:
        lines.append(f"note      not a Soma BT run log (written by {log.header.library or 'an unknown tool'}); "
                     "only its channels are listed")
        span = (log.statistics.message_end_time - log.statistics.message_start_time) / 1e9
        lines.append(f"duration  {span:.1f} s (first message {_utc(log.statistics.message_start_time)})")
    lines.append(f"profile   {log.header.profile or '(none)'}; {log.statistics.message_count} messages")
    channels = log.channels
    width = max([len(c.topic) for c in channels] + [5])
    twidth = max([len(c.type) for c in channels] + [4])
    lines.append(f"channels  {len(channels)}")
    lines.append(f"  {'topic':<{width}}  {'type':<{twidth}}  {'messages':>8}  {'rate':>9}")
    span = max(log.duration, 1e-9)
    for c in channels:
        rate = f"{c.count / span:7.2f} Hz" if c.count > 1 and log.duration > 0 else ""
        lines.append(f"  {c.topic:<{width}}  {c.type:<{twidth}}  {c.count:>8}  {rate:>9}")
    if log.is_soma_log:
        failures = log.failures() if log.count(tp.FAILURE.name) else []
        if failures:
            counts: dict[str, int] = {}
            for f in failures:
                key = f"{f.category.value}/{f.kind}"
                counts[key] = counts.get(key, 0) + 1
            lines.append(f"failures  {len(failures)}: " + ", ".join(f"{k} {n}" for k, n in sorted(counts.items())))
        else:
            lines.append("failures  none")
        lines.append(f"faults    {log.count(tp.FAULT.name)} injected")
    return "\n".join(lines)


def matches_node(record_path: str, node: str) -> bool:
    """Whether a status record belongs to `node` (a name or a slash-joined path): the node itself or anything
    under it, wherever that name or path appears in the record's path."""
    return f"/{node.strip('/')}/" in f"/{record_path}/"


def timeline(log: RunLog, node: str | None = None, start: float | None = None,
             end: float | None = None) -> list[StatusRecord]:
    """Status changes in time order, optionally for one node (name or path, with its subtree) and a window."""
    rows = log.status_changes(start, end)
    return [r for r in rows if node is None or matches_node(r.path, node)]


def timeline_text(rows: Sequence[StatusRecord]) -> str:
    """One line per change: time, old -> new, node path."""
    if not rows:
        return "(no status changes)"
    return "\n".join(f"{r.time:10.3f} s  {r.old:>7} -> {r.new:<7}  {r.path}" for r in rows)


def engine_structure(nodes: Sequence[TreeNodeInfo]) -> list[NodeInfo]:
    """Logged nodes as the engine's NodeInfo, so the engine's renderer draws them."""
    depth: dict[int, int] = {}
    out = []
    for n in nodes:
        d = 0 if n.parent_id is None else depth.get(n.parent_id, 0) + 1
        depth[n.id] = d
        kind = n.kind if n.kind in ("condition", "action", "control", "decorator") else "action"
        out.append(NodeInfo(n.id, n.parent_id, n.name, n.path, n.type, kind, d, dict(n.params)))  # type: ignore[arg-type]
    return out


def tree_at_text(log: RunLog, time_s: float, unicode: bool = True, color: bool = False) -> str:
    """The tree with each node's status at `time_s`, drawn by the engine's renderer (the live console view)."""
    nodes = log.tree_structure()
    if not nodes:
        return "(this log has no tree structure)"
    statuses = {nid: Status(s) for nid, s in log.statuses_at(time_s).items()}
    return f"t = {time_s:.3f} s\n" + render_tree(engine_structure(nodes), statuses, unicode=unicode, color=color)


def assembly_layers(snapshot: WorldSnapshot) -> str:
    """The assembly as one ASCII grid per layer (z = 0 first, left to right): a piece letter per filled cell,
    '.' for an empty cell of the target figure, blank outside it. y grows upwards, x to the right."""
    filled = {cell: p.piece for p in snapshot.placed for cell in p.cells}
    cells = set(snapshot.target_cells) | set(filled)
    if not cells:
        return "(no target figure and nothing placed)"
    xs, ys, zs = ([c[i] for c in cells] for i in range(3))
    x0, x1, y0, y1, z0, z1 = min(xs), max(xs), min(ys), max(ys), min(zs), max(zs)
    target = set(snapshot.target_cells)
    width = (x1 - x0 + 1) * 2 - 1
    header = "   ".join(f"{f'z={z}':<{width}}" for z in range(z0, z1 + 1))
    rows = [header]
    for y in range(y1, y0 - 1, -1):
        parts = []
        for z in range(z0, z1 + 1):
            chars = [filled.get((x, y, z), "." if (x, y, z) in target else " ") for x in range(x0, x1 + 1)]
            parts.append(" ".join(chars))
        rows.append("   ".join(parts).rstrip())
    return "\n".join(rows)


def _yaw_deg(t: PieceTrack) -> float:
    x, y, z, w = t.pose.orientation
    return math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def tracks_text(tracks: Iterable[PieceTrack]) -> str:
    """The tracked piece poses as a table (mm, deg, s)."""
    lines = [f"{'piece':<5} {'state':<10} {'x mm':>8} {'y mm':>8} {'z mm':>8} {'yaw deg':>8} {'sigma mm':>8} "
             f"{'seen s':>7}"]
    for t in tracks:
        x, y, z = (v * 1000 for v in t.pose.position)
        seen = f"{t.last_seen:7.2f}" if t.last_seen >= 0 else "  never"
        lines.append(f"{t.piece:<5} {t.state:<10} {x:8.1f} {y:8.1f} {z:8.1f} {_yaw_deg(t):8.1f} "
                     f"{t.position_sigma * 1000:8.2f} {seen}")
    return "\n".join(lines)


def world_at_text(log: RunLog, time_s: float) -> str:
    """The world model at `time_s`: the snapshot's time, the assembly layers and the tracked piece poses."""
    found = log.world_at(time_s)
    if found is None:
        return f"(no world-model snapshot at or before t = {time_s:.3f} s)"
    when, snap = found
    placed = ", ".join(p.piece for p in snap.placed) or "none"
    out = [f"t = {time_s:.3f} s (snapshot from {when:.3f} s); target {snap.target_figure or '?'}; placed: {placed}",
           "", assembly_layers(snap)]
    if snap.pieces:
        out += ["", tracks_text(snap.pieces)]
    if snap.entries:
        out += ["", *(f"{k}: {v}" for k, v in snap.entries.items())]
    return "\n".join(out)


@dataclass(slots=True)
class FailureTable:
    """The taxonomy over runs: outcomes, the failure that ended each failed run, and every failure event."""

    runs: int = 0
    successes: int = 0
    unfinished: int = 0
    ending: dict[str, int] = field(default_factory=dict)  # "category/kind" (or "none logged") -> failed runs
    events: dict[tuple[str, str], int] = field(default_factory=dict)  # (category, kind) -> failures
    runs_with: dict[tuple[str, str], int] = field(default_factory=dict)  # (category, kind) -> runs with one
    skipped: list[str] = field(default_factory=list)  # files that could not be read, with the reason


def failure_table(paths: Iterable[str | Path]) -> FailureTable:
    """Read the failures and outcomes of many run logs (unreadable files are listed in `skipped`)."""
    from logs.reader import LogFileError

    table = FailureTable()
    for path in paths:
        try:
            with open_log(path) as log:
                log.require_soma()
                outcome, _ = log.outcome
                failures = log.failures()
        except LogFileError as exc:
            table.skipped.append(str(exc))
            continue
        table.runs += 1
        seen: set[tuple[str, str]] = set()
        for f in failures:
            key = (f.category.value, f.kind)
            table.events[key] = table.events.get(key, 0) + 1
            seen.add(key)
        for key in seen:
            table.runs_with[key] = table.runs_with.get(key, 0) + 1
        if outcome == "success":
            table.successes += 1
        elif outcome == "unfinished":
            table.unfinished += 1
        else:
            cause = f"{failures[-1].category.value}/{failures[-1].kind}" if failures else f"none logged ({outcome})"
            table.ending[cause] = table.ending.get(cause, 0) + 1
    return table


def failure_table_text(table: FailureTable) -> str:
    """The table like the paper's (per run: share ending in each failure, and the success rate), then every
    failure event by category and kind, including those the tree recovered from."""
    n = table.runs
    if n == 0:
        return "no readable run logs" + "".join(f"\n  skipped: {s}" for s in table.skipped)

    def pct(k: int) -> float:
        return 100.0 * k / n

    lines = [f"runs: {n}", "", f"{'run ended by':<34} {'runs':>6} {'% of runs':>10}"]
    for cause, count in sorted(table.ending.items(), key=lambda kv: (-kv[1], kv[0])):
        lines.append(f"{cause:<34} {count:>6} {pct(count):>9.1f}%")
    if table.unfinished:
        lines.append(f"{'unfinished (killed / recovered)':<34} {table.unfinished:>6} {pct(table.unfinished):>9.1f}%")
    lo, hi = wilson_interval(table.successes, n)
    lines.append(f"{'success':<34} {table.successes:>6} {pct(table.successes):>9.1f}%   "
                 f"(95% Wilson CI {100 * lo:.1f}-{100 * hi:.1f}%)")
    total = sum(table.events.values())
    lines += ["", f"failure events (including recovered): {total}",
              f"{'category':<12} {'kind':<20} {'count':>6} {'% of events':>12} {'runs':>6}"]
    for category in FailureCategory:
        for kind in FAILURE_KINDS[category]:
            count = table.events.get((category.value, kind), 0)
            if count:
                lines.append(f"{category.value:<12} {kind:<20} {count:>6} {100.0 * count / total:>11.1f}% "
                             f"{table.runs_with.get((category.value, kind), 0):>6}")
    if total == 0:
        lines.append("(none)")
    lines += [f"skipped: {s}" for s in table.skipped]
    return "\n".join(lines)
