"""The live console printer (an observer) and the end-of-run summary."""

from __future__ import annotations

import sys
import time
from collections import Counter
from typing import Literal, TextIO

from trees.engine import BehaviorTree, Status, StatusChange, TickEvent, render_tree
from trees.runner import RunResult

PrintMode = Literal["tree", "changes", "quiet"]


def _supports_unicode(stream: TextIO) -> bool:
    encoding = (getattr(stream, "encoding", None) or "ascii").lower()
    return "utf" in encoding


class ConsolePrinter:
    """Prints the tree with live statuses, every status change, or nothing until the summary.

    Mode 'tree' draws at most once per `interval_s` of wall time and only after a change (redrawn in
    place on a terminal); 'changes' prints one line per status change; 'quiet' prints nothing.
    """

    def __init__(
        self,
        tree: BehaviorTree,
        stream: TextIO | None = None,
        *,
        mode: PrintMode = "tree",
        interval_s: float = 0.5,
        unicode: bool | None = None,
        color: bool | None = None,
    ) -> None:
        self.tree = tree
        self.stream = stream if stream is not None else sys.stdout
        self.mode = mode
        self.interval_s = interval_s
        self.unicode = _supports_unicode(self.stream) if unicode is None else unicode
        self.is_tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.color = self.is_tty if color is None else color
        self.structure = tree.structure()
        self.statuses: dict[int, Status] = tree.statuses()
        self.change_count = 0
        self.frames = 0
        self._dirty = False
        self._last_frame = float("-inf")
        self._frame_lines = 0

    def on_status_change(self, event: StatusChange) -> None:
        """Track the status; in 'changes' mode print the change."""
        self.statuses[event.node_id] = event.new
        self.change_count += 1
        self._dirty = True
        if self.mode == "changes":
            self.stream.write(f"t={event.time:8.3f}  {event.path}  {event.old.value} -> {event.new.value}\n")

    def on_tick(self, event: TickEvent) -> None:
        """In 'tree' mode redraw after changes, throttled to one frame per interval."""
        if self.mode != "tree" or not self._dirty:
            return
        now = time.monotonic()
        if now - self._last_frame < self.interval_s:
            return
        self._last_frame = now
        self._dirty = False
        self.frames += 1
        frame = f"-- tick {event.tick}  t={event.time:.2f} s  {event.status.value}\n{self.render()}\n"
        if self.is_tty and self._frame_lines:
            # Redraw in place on a terminal: back to the previous frame's first line, clear below.
            self.stream.write(f"\033[{self._frame_lines}F\033[J")
        self.stream.write(frame)
        self._frame_lines = frame.count("\n")
        self.stream.flush()

    def render(self) -> str:
        """The tree with the statuses seen so far."""
        return render_tree(self.structure, self.statuses, unicode=self.unicode, color=self.color)


def format_summary(result: RunResult, tree: BehaviorTree, change_count: int | None = None) -> str:
    """A few lines: final status, why it stopped, ticks and times, node counts, failed leaves."""
    counts = Counter(node.status for node in tree)
    head = (
        f"{tree.name}: {result.status.value} ({result.stopped_by}) after {result.ticks} ticks, "
        f"{result.sim_time:.2f} s clock time, {result.wall_time:.3f} s wall time"
    )
    parts = ", ".join(f"{s.value.lower()} {counts[s]}" for s in Status if counts[s])
    lines = [head, f"nodes: {len(tree)} ({parts})" + (f"; status changes: {change_count}" if change_count else "")]
    if result.overruns:
        lines.append(f"overruns: {result.overruns} ticks took longer than the period")
    failed = [node for node in tree if node.status is Status.FAILURE and not node.children]
    if failed:
        lines.append("failed leaves: " + ", ".join(f"{n.path} ({n.type_name})" for n in failed[:10]))
    return "\n".join(lines)
