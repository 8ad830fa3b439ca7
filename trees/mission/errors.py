"""Mission errors: one message with `file:line:column`, what was found and what was expected."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Location:
    """A place in a mission file; line and column count from 1 (0 means unknown)."""

    file: str
    line: int = 0
    column: int = 0

    def __str__(self) -> str:
        if self.line <= 0:
            return self.file
        return f"{self.file}:{self.line}:{self.column}"


class MissionError(Exception):
    """A mission (or substitution rules) file cannot be loaded; `str()` is the one-line message."""

    def __init__(self, location: Location, message: str, found: str = "", expected: str = "") -> None:
        self.location = location
        self.message = message
        self.found = found
        self.expected = expected
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """`file:line:col: message (found ...; expected ...)`."""
        detail = []
        if self.found:
            detail.append(f"found {self.found}")
        if self.expected:
            detail.append(f"expected {self.expected}")
        tail = f" ({'; '.join(detail)})" if detail else ""
        return f"{self.location}: {self.message}{tail}"
