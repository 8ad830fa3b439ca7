"""A Soma piece as the fewest boxes: straight runs of its cubes that together fill exactly its cells.

Why: a resting box meets the table in at most four contact points whatever its length, so a piece built from
runs has fewer resting contacts than one built cube by cube (44 instead of 69 for the seven pieces lying in
the staging area), and the constraint work of every physics step shrinks with it. The solid, its mass and its
inertia are the same; only the seams between the cubes of a run are gone (a real wooden piece has none).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Cell = tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class CellRun:
    """Cubes in a straight line: the first cell, the axis (0, 1, 2) it runs along, and how many cubes."""

    start: Cell
    axis: int
    length: int

    @property
    def cells(self) -> tuple[Cell, ...]:
        """The cells of the run, in order."""
        step = np.eye(3, dtype=int)[self.axis]
        return tuple(tuple(int(v) for v in np.add(self.start, k * step)) for k in range(self.length))

    def centre(self) -> np.ndarray:
        """Centre of the run in cell units."""
        return np.mean(np.array(self.cells, dtype=float), axis=0)

    def half_extents(self) -> np.ndarray:
        """Half sizes of the run's box in cell units."""
        half = np.full(3, 0.5)
        half[self.axis] = self.length / 2
        return half


def _runs_from(cell: Cell, free: frozenset[Cell]) -> list[CellRun]:
    """Every run that starts at `cell` (its lowest cell along the run) and uses only free cells."""
    runs = [CellRun(cell, 0, 1)]
    for axis in range(3):
        step = np.eye(3, dtype=int)[axis]
        length = 1
        while tuple(int(v) for v in np.add(cell, length * step)) in free:
            length += 1
            runs.append(CellRun(cell, axis, length))
    return runs


def fewest_runs(cells: Sequence[Cell]) -> tuple[CellRun, ...]:
    """The smallest set of straight runs that covers `cells` exactly (ties: longest runs first, then the
    cells' order), found by exhaustive search (Soma pieces have at most four cells)."""
    order = {tuple(c): k for k, c in enumerate(cells)}
    best: list[tuple[CellRun, ...]] = []

    def search(free: frozenset[Cell], chosen: tuple[CellRun, ...]) -> None:
        if best and len(chosen) >= len(best[0]):
            return
        if not free:
            best[:] = [chosen]
            return
        first = min(free, key=lambda c: order[c])
        # Runs through `first` start at it or below it along their axis: try every start on each axis.
        candidates = []
        for run_start in sorted(free, key=lambda c: order[c]):
            for run in _runs_from(run_start, free):
                if first in run.cells and run not in candidates:
                    candidates.append(run)
        for run in sorted(candidates, key=lambda r: -r.length):
            search(free - frozenset(run.cells), (*chosen, run))

    search(frozenset(order), ())
    return best[0]
