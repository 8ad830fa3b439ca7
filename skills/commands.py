"""The operator command channel: start / stop / retry / abort from the keyboard, a script, or (later) voice.

Every source implements `CommandSource.poll(now)`, which never blocks and returns the commands that
arrived since the last poll. A voice recogniser only has to turn utterances into these command names.
"""

from __future__ import annotations

import os
import select
import sys
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol, TextIO

COMMANDS: tuple[str, ...] = ("start", "stop", "retry", "abort")
# Keyboard shortcuts and spoken/typed synonyms map onto the four commands.
ALIASES: dict[str, str] = {
    "s": "start", "go": "start", "start": "start", "resume": "start",
    "x": "stop", "stop": "stop", "halt": "stop", "pause": "stop",
    "r": "retry", "retry": "retry", "again": "retry",
    "q": "abort", "abort": "abort", "quit": "abort",
}


def parse_command(text: str) -> str | None:
    """The command a line of text names (case-insensitive, synonyms allowed), or None."""
    return ALIASES.get(text.strip().lower())


@dataclass(frozen=True, slots=True)
class Command:
    """One operator command: its name (one of COMMANDS), its source and the clock time it arrived (s)."""

    name: str
    source: str
    time: float


class CommandSource(Protocol):
    """Anything that can be polled for operator commands without blocking."""

    def poll(self, now: float) -> list[Command]:
        """Commands that arrived since the last poll."""
        ...


class ScriptedCommands:
    """Commands given in advance with the clock time they arrive (tests and fault plans use it)."""

    def __init__(self, schedule: Iterable[tuple[float, str]] = (), source: str = "script") -> None:
        self._pending = deque(sorted(schedule))
        for _, name in self._pending:
            if name not in COMMANDS:
                raise ValueError(f"unknown operator command {name!r} (expected one of {', '.join(COMMANDS)})")
        self.source = source

    def push(self, time: float, name: str) -> None:
        """Schedule one more command."""
        if name not in COMMANDS:
            raise ValueError(f"unknown operator command {name!r} (expected one of {', '.join(COMMANDS)})")
        self._pending.append((time, name))
        self._pending = deque(sorted(self._pending))

    def poll(self, now: float) -> list[Command]:
        """Every scheduled command due by `now`."""
        out = []
        while self._pending and self._pending[0][0] <= now + 1e-9:
            t, name = self._pending.popleft()
            out.append(Command(name, self.source, t))
        return out


class KeyboardCommands:
    """Lines typed on a terminal (s/x/r/q or the words); reads only what is ready, so it never blocks."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stdin
        self.unknown: list[str] = []

    def poll(self, now: float) -> list[Command]:
        """Parse the lines waiting on the stream."""
        out: list[Command] = []
        try:
            fd = self.stream.fileno()
        except (OSError, ValueError, AttributeError):
            return out
        if os.name == "nt" or not self.stream.isatty():
            return out
        while select.select([fd], [], [], 0.0)[0]:
            line = self.stream.readline()
            if not line:
                break
            name = parse_command(line)
            if name is None:
                self.unknown.append(line.strip())
            else:
                out.append(Command(name, "keyboard", now))
        return out


class CommandChannel:
    """All command sources of a run merged in arrival order; `poll(now)` asks each source once."""

    def __init__(self, sources: Sequence[CommandSource] = ()) -> None:
        self.sources = list(sources)
        self.log: list[Command] = []

    def add(self, source: CommandSource) -> None:
        """Add one more source (a voice recogniser, a ROS topic, ...)."""
        self.sources.append(source)

    def poll(self, now: float) -> list[Command]:
        """New commands from every source, oldest first."""
        new = sorted((c for s in self.sources for c in s.poll(now)), key=lambda c: c.time)
        self.log.extend(new)
        return new
