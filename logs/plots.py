"""PNG plots of a run log: a Gantt chart of skill activity, joint positions over time, placement decisions."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from logs.reader import RunLog, StatusRecord
from logs.records import TreeNodeInfo
from logs.ros_messages import PIECE_COLORS

_OUTCOME_COLORS = {"SUCCESS": "#4caf50", "FAILURE": "#e53935", "IDLE": "#9e9e9e", "RUNNING": "#fbc02d"}


@dataclass(frozen=True, slots=True)
class Activity:
    """One stretch of a leaf running: node, start and end times, and how it ended (SUCCESS, FAILURE, IDLE
    when halted, RUNNING when the log ends first)."""

    node_id: int
    path: str
    type: str
    start: float
    end: float
    result: str


def leaf_activities(nodes: list[TreeNodeInfo], changes: list[StatusRecord], end_time: float) -> list[Activity]:
    """Every RUNNING stretch of every leaf (a node without children), in start order."""
    parents = {n.parent_id for n in nodes}
    leaves = {n.id: n for n in nodes if n.id not in parents}
    open_since: dict[int, float] = {}
    out: list[Activity] = []
    for c in changes:
        leaf = leaves.get(c.node_id)
        if leaf is None:
            continue
        if c.new == "RUNNING":
            open_since.setdefault(c.node_id, c.time)
        elif c.node_id in open_since:
            out.append(Activity(c.node_id, leaf.path, leaf.type, open_since.pop(c.node_id), c.time, c.new))
        elif c.new in ("SUCCESS", "FAILURE"):  # a leaf that finished within one tick
            out.append(Activity(c.node_id, leaf.path, leaf.type, c.time, c.time, c.new))
    for node_id, start in open_since.items():
        out.append(Activity(node_id, leaves[node_id].path, leaves[node_id].type, start, end_time, "RUNNING"))
    return sorted(out, key=lambda a: (a.start, a.node_id))


_CONTINUE = {"Sequence": "SUCCESS", "SequenceWithMemory": "SUCCESS", "Fallback": "FAILURE"}


def unlogged_runs(nodes: list[TreeNodeInfo], changes: list[StatusRecord], end_time: float) -> list[Activity]:
    """The leaf runs that left no status change, inferred from the Sequences and Fallbacks around them.

    The engine reports a status only when it changes, so a leaf that finishes within one tick with the same
    result as last time (a second ChoosePlacement SUCCESS) leaves no trace of its own. Within one run of a
    Sequence (Fallback), every child before one that did change, or all of them if the run ended SUCCESS
    (FAILURE), returned SUCCESS (FAILURE); such a child without a change in the run ran at the time its
    previous sibling finished. A composite inferred that way stands for its own children, by their sticky
    status (a Sequence up to its first FAILURE, a Fallback up to its first SUCCESS)."""
    by_id = {n.id: n for n in nodes}
    children: dict[int, list[int]] = {}
    for n in nodes:
        if n.parent_id is not None:
            children.setdefault(n.parent_id, []).append(n.id)
    history: dict[int, list[StatusRecord]] = {}
    for c in changes:
        history.setdefault(c.node_id, []).append(c)
    out: list[Activity] = []

    def sticky(node_id: int, t: float) -> str:
        status = "IDLE"
        for c in history.get(node_id, ()):
            if c.time > t:
                break
            status = c.new
        return status

    def changed(node_id: int, t0: float, t1: float) -> list[StatusRecord]:
        return [c for c in history.get(node_id, ()) if t0 <= c.time <= t1]

    def infer(node_id: int, t: float, result: str) -> None:
        kids = children.get(node_id, [])
        if not kids:
            node = by_id[node_id]
            out.append(Activity(node_id, node.path, node.type, t, t, result))
            return
        stop = {"Sequence": "FAILURE", "SequenceWithMemory": "FAILURE", "Fallback": "SUCCESS"}.get(
            by_id[node_id].type)
        for kid in kids:
            status = sticky(kid, t)
            if status in ("SUCCESS", "FAILURE") and not changed(kid, t, t):
                infer(kid, t, status)
            if status == stop:
                break

    for parent in nodes:
        go_on = _CONTINUE.get(parent.type)
        if go_on is None or parent.id not in children:
            continue
        own = history.get(parent.id, [])
        for i, c in enumerate(own):
            if c.new == "RUNNING" or c.old == "RUNNING":
                if c.new != "RUNNING":
                    continue  # the end of a run that started at an earlier change
                t0 = c.time
                end = next((d for d in own[i + 1:] if d.new != "RUNNING"), None)
            else:  # a whole run within one tick: e.g. IDLE -> SUCCESS
                t0, end = c.time, c
            t1 = end.time if end is not None else end_time
            result = end.new if end is not None else "RUNNING"
            kids = children[parent.id]
            last_changed = max((k for k in range(len(kids)) if changed(kids[k], t0, t1)), default=-1)
            reached = len(kids) if result == go_on else last_changed + 1
            previous = t0
            for k in range(reached):
                seen = changed(kids[k], t0, t1)
                if seen:
                    previous = seen[-1].time
                    if seen[-1].new != go_on:
                        break
                else:
                    infer(kids[k], previous, go_on)
    return out


def _figure(width: float, height: float):  # noqa: ANN202 - matplotlib types stay local
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, plt.figure(figsize=(width, height), dpi=100)


def _empty(ax, text: str) -> None:  # noqa: ANN001
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="#777")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_gantt(log: RunLog, path: Path) -> Path:
    """One row per skill type, one bar per time a leaf of that type ran, coloured by how it ended."""
    nodes, changes = log.tree_structure(), log.status_changes()
    acts = sorted(leaf_activities(nodes, changes, log.duration) + unlogged_runs(nodes, changes, log.duration),
                  key=lambda a: (a.start, a.node_id))
    types = list(dict.fromkeys(a.type for a in acts))
    plt, fig = _figure(11, 1.2 + 0.45 * max(1, len(types)))
    ax = fig.add_subplot(111)
    if not acts:
        _empty(ax, "no leaf activity logged")
    else:
        row = {t: i for i, t in enumerate(types)}
        min_width = max(log.duration, 1e-3) / 400  # instantaneous leaves stay visible
        for a in acts:
            ax.barh(row[a.type], max(a.end - a.start, min_width), left=a.start, height=0.6,
                    color=_OUTCOME_COLORS.get(a.result, "#607d8b"), edgecolor="black", linewidth=0.3)
        ax.set_yticks(range(len(types)), types)
        ax.invert_yaxis()
        ax.set_xlabel("time since start (s)")
        handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in _OUTCOME_COLORS.values()]
        ax.legend(handles, ["success", "failure", "halted", "still running"], loc="lower right", fontsize=8,
                  ncol=4, bbox_to_anchor=(1.0, 1.0), frameon=False)
    ax.set_title(f"Skill activity — {log.mission or log.path.name}", loc="left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_joints(log: RunLog, path: Path) -> Path:
    """Joint positions (deg) over time from /joint_states."""
    names, times, rows = log.joint_states()
    plt, fig = _figure(11, 4)
    ax = fig.add_subplot(111)
    if not times:
        _empty(ax, "no joint states logged")
    else:
        for j, name in enumerate(names):
            ax.plot(times, [math.degrees(r[j]) if j < len(r) else math.nan for r in rows], label=name, lw=1)
        ax.set_xlabel("time since start (s)")
        ax.set_ylabel("position (deg)")
        ax.legend(loc="upper right", fontsize=8, ncol=min(6, len(names)))
        ax.grid(alpha=0.3)
    ax.set_title("Joint positions")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_placements(log: RunLog, path: Path) -> Path:
    """The placement decisions over time: assembly progress (pieces placed, from the world snapshots) with each
    decision marked by piece and chooser, then the chosen Q-value and the mask size where the chooser gave them."""
    decisions = log.placements()
    snapshots = log.world_snapshots()
    plt, fig = _figure(11, 5)
    ax_p = fig.add_subplot(211)
    ax_q = fig.add_subplot(212, sharex=ax_p)
    if not decisions and not snapshots:
        _empty(ax_p, "no placement decisions or world snapshots logged")
        _empty(ax_q, "")
    else:
        if snapshots:
            times = [t for t, _ in snapshots] + [log.duration]
            counts = [len(s.placed) for _, s in snapshots]
            ax_p.step(times, counts + counts[-1:], where="post", color="#333", lw=1.2, label="pieces placed")
        for t, d in decisions:
            ax_p.axvline(t, color=PIECE_COLORS.get(d.piece, (0.5, 0.5, 0.5, 1.0)), lw=2, alpha=0.8)
            ax_p.annotate(f"{d.piece} ({d.source})", (t, 0), textcoords="offset points", xytext=(3, 3), fontsize=7)
        ax_p.set_ylabel("pieces placed")
        ax_p.grid(alpha=0.3)
        q_known = [(t, d) for t, d in decisions if math.isfinite(d.q_value)]
        masks = [(t, d.mask_size) for t, d in decisions if d.mask_size > 0]
        regrasps = [t for t, g in log.grasp_plans() if g.kind == "regrasp"]
        if regrasps:
            ax_p.scatter(regrasps, [0.5] * len(regrasps), marker="v", color="#333", s=30, zorder=3,
                         label="regrasp planned")
            ax_p.legend(loc="upper left", fontsize=7, frameon=False)
        if not q_known and not masks:
            # Not _empty(): clearing the x ticks of a shared axis would clear the top plot's too.
            ax_q.text(0.5, 0.5, "Q-values and mask sizes not recorded: the chooser did not report them",
                      ha="center", va="center", transform=ax_q.transAxes, color="#777")
            ax_q.set_yticks([])
        else:
            for t, d in q_known:
                alts = [q for _, q in d.candidates[1:]]
                ax_q.scatter([t] * len(alts), alts, marker="_", color="#999", s=60)
            ax_q.scatter([t for t, _ in q_known], [d.q_value for _, d in q_known], edgecolor="black", s=50,
                         c=[PIECE_COLORS.get(d.piece, (0.5, 0.5, 0.5, 1.0)) for _, d in q_known], zorder=3)
            ax_q.set_ylabel("Q-value (chosen, alternatives)")
            ax_q.grid(alpha=0.3)
            if masks:
                ax_m = ax_q.twinx()
                ax_m.plot([t for t, _ in masks], [m for _, m in masks], "s--", color="#607d8b", ms=4, lw=0.8)
                ax_m.set_ylabel("legal actions (mask size)", color="#607d8b")
        ax_q.set_xlabel("time since start (s)")
    ax_p.set_title("Placement decisions")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


PLOTS = (("skills_gantt.png", plot_gantt), ("joint_positions.png", plot_joints),
         ("placements.png", plot_placements))


def write_plots(log: RunLog, out_dir: str | Path) -> list[Path]:
    """All three PNGs into `out_dir` (created if needed); returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [fn(log, out / name) for name, fn in PLOTS]
