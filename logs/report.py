"""One self-contained HTML page for a run: summary, outcome, tree at the end, failures and faults, placements,
and the plots embedded as base64 PNGs (no external files or scripts)."""

from __future__ import annotations

import base64
import html
import math
import tempfile
from pathlib import Path

from logs.inspection import info_text, timeline, tree_at_text, world_at_text
from logs.plots import write_plots
from logs.reader import RunLog

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1150px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.15em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; line-height: 1.25; }
table { border-collapse: collapse; font-size: 0.9em; } td, th { padding: 0.2em 0.8em; border-bottom: 1px solid #eee;
text-align: left; } img { max-width: 100%; } .success { color: #2e7d32; } .failure, .error { color: #c62828; }
"""


def _table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _mm(position: tuple[float, float, float]) -> str:
    return "(" + ", ".join(f"{1000 * v:.0f}" for v in position) + ")"


def _glance(log: RunLog) -> str:
    """One table: pieces placed, placements chosen (by chooser), grasp plans and regrasps, failures, faults."""
    last = log.world_at(log.duration)
    snapshot = last[1] if last is not None else None
    placed = [p.piece for p in snapshot.placed] if snapshot is not None else []
    target = len(snapshot.target_cells) if snapshot is not None else 0
    filled = sum(len(p.cells) for p in snapshot.placed) if snapshot is not None else 0
    choosers: dict[str, int] = {}
    for _, d in log.placements():
        choosers[d.source] = choosers.get(d.source, 0) + 1
    plans = log.grasp_plans()
    regrasps = sum(1 for _, g in plans if g.kind == "regrasp")
    failures = log.failures()
    categories: dict[str, int] = {}
    for f in failures:
        categories[f.category.value] = categories.get(f.category.value, 0) + 1
    rows = [["pieces placed", f"{len(placed)} ({', '.join(placed) or 'none'}); {filled} of {target} cells filled"],
            ["placements chosen", f"{sum(choosers.values())}" + (" (" + ", ".join(
                f"{k} {n}" for k, n in sorted(choosers.items())) + ")" if choosers else "")],
            ["grasp plans", f"{len(plans)}, of which {regrasps} regrasps"],
            ["failures", f"{len(failures)}" + (" (" + ", ".join(
                f"{k} {n}" for k, n in sorted(categories.items())) + ")" if categories else "")],
            ["injected faults", str(log.count("/soma/fault"))],
            ["duration", f"{log.duration:.1f} s of run time"]]
    return _table(["", ""], rows)


def report_html(log: RunLog, timeline_limit: int = 200) -> str:
    """The HTML text of the report for an open run log."""
    outcome, detail = log.outcome
    end = log.duration
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(log.mission)} run report"
             f"</title><style>{_STYLE}</style></head><body>",
             f"<h1>Run report: {html.escape(log.mission or log.path.name)}</h1>",
             f"<p>Outcome: <b class='{html.escape(outcome)}'>{html.escape(outcome)}</b>"
             + (f" ({html.escape(detail)})" if detail else "") + f"; duration {end:.1f} s.</p>",
             "<h2>At a glance</h2>", _glance(log),
             "<h2>Summary</h2>", f"<pre>{html.escape(info_text(log))}</pre>",
             f"<h2>Tree at the end (t = {end:.1f} s)</h2>", f"<pre>{html.escape(tree_at_text(log, end))}</pre>"]
    failures = log.failures()
    parts.append("<h2>Failures</h2>")
    parts.append(_table(["time (s)", "category", "kind", "source", "piece", "message"],
                        [[f"{f.time:.2f}", f.category.value, f.kind, f.source, f.piece or "", f.message]
                         for f in failures]) if failures else "<p>none</p>")
    faults = log.faults()
    parts.append("<h2>Injected faults</h2>")
    parts.append(_table(["time (s)", "fault", "target", "parameters", "detail"],
                        [[f"{f.time:.2f}", f.fault, f.target, ", ".join(f"{k}={v}" for k, v in f.params.items()),
                          f.detail] for f in faults]) if faults else "<p>none</p>")
    placements = log.placements()
    parts.append("<h2>Placements chosen</h2>")
    parts.append(_table(["time (s)", "piece", "orientation", "cell", "source", "Q", "mask size"],
                        [[f"{t:.2f}", d.piece, str(d.orientation), str(d.cell), d.source,
                          f"{d.q_value:.3f}" if math.isfinite(d.q_value) else "not recorded",
                          str(d.mask_size) if d.mask_size > 0 else "not recorded"] for t, d in placements])
                 if placements else "<p>none</p>")
    plans = log.grasp_plans()
    parts.append("<h2>Grasp and regrasp plans</h2>")
    parts.append(_table(["time (s)", "piece", "kind", "feasible", "width (mm)", "pick (mm)", "place (mm)", "why"],
                        [[f"{t:.2f}", g.piece, g.kind, "yes" if g.feasible else "no", f"{1000 * g.grasp_width:.1f}",
                          _mm(g.pick_pose.position), _mm(g.place_pose.position), g.reason] for t, g in plans])
                 if plans else "<p>none</p>")
    parts.append(f"<h2>World model at the end</h2><pre>{html.escape(world_at_text(log, end))}</pre>")
    with tempfile.TemporaryDirectory() as tmp:
        for png in write_plots(log, tmp):
            data = base64.b64encode(png.read_bytes()).decode("ascii")
            parts.append(f"<h2>{html.escape(png.stem.replace('_', ' ').capitalize())}</h2>"
                         f"<img alt='{html.escape(png.stem)}' src='data:image/png;base64,{data}'>")
    rows = timeline(log)
    shown = rows[-timeline_limit:]
    parts.append(f"<h2>Status timeline (last {len(shown)} of {len(rows)} changes)</h2>")
    parts.append(_table(["time (s)", "from", "to", "node"], [[f"{r.time:.3f}", r.old, r.new, r.path]
                                                              for r in shown]))
    parts.append("</body></html>")
    return "\n".join(parts)


def write_report(log: RunLog, path: str | Path) -> Path:
    """Write the report page to `path` and return it."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(report_html(log), encoding="utf-8")
    return out
