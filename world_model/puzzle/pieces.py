"""The seven Soma pieces as integer cell sets, with Conway's letters and the descriptive names.

A and B are the two screw pieces, mirror images of each other (the paper's "positive" and "negative").
A is the right-handed one: walking its cells as a path, the three unit steps have a positive triple product.
"""

from __future__ import annotations

from dataclasses import dataclass

Cell = tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class Piece:
    """One Soma piece: its letter, its descriptive name, and its cells in a reference pose."""

    letter: str
    name: str
    cells: tuple[Cell, ...]

    @property
    def size(self) -> int:
        """Number of unit cubes (3 for V, 4 for the others)."""
        return len(self.cells)


PIECES: tuple[Piece, ...] = (
    Piece("V", "three", ((0, 0, 0), (1, 0, 0), (0, 1, 0))),
    Piece("L", "ell", ((0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0))),
    Piece("T", "tee", ((0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 1, 0))),
    Piece("Z", "zee", ((0, 0, 0), (1, 0, 0), (1, 1, 0), (2, 1, 0))),
    Piece("A", "right_screw", ((0, 1, 0), (0, 0, 0), (1, 0, 0), (1, 0, 1))),
    Piece("B", "left_screw", ((1, 0, 0), (0, 0, 0), (0, 1, 0), (0, 1, 1))),
    Piece("P", "branch", ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1))),
)

PIECE_LETTERS: tuple[str, ...] = tuple(p.letter for p in PIECES)

# Every accepted spelling, lower-cased: letters, descriptive names and the paper's names.
_ALIASES: dict[str, str] = {
    "v": "V", "three": "V",
    "l": "L", "ell": "L",
    "t": "T", "tee": "T",
    "z": "Z", "zee": "Z", "s": "Z",
    "a": "A", "right_screw": "A", "positive": "A",
    "b": "B", "left_screw": "B", "negative": "B",
    "p": "P", "branch": "P", "corner": "P",
}


def piece_by_name(name: str) -> Piece:
    """The piece for any accepted name (letter, descriptive or paper name; case-insensitive)."""
    letter = _ALIASES.get(name.strip().lower())
    if letter is None:
        known = ", ".join(sorted(_ALIASES))
        raise KeyError(f"unknown Soma piece {name!r}; expected one of: {known}")
    return PIECES[PIECE_LETTERS.index(letter)]
