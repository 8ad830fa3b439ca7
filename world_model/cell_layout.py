"""Where things are in the work cell, in the robot base frame (metres); shared by planning and simulation.

The robot base sits on the table: the table top is z = 0. The assembly fixture, the staging area (pieces lie
there at the start), and the regrasp area are all in front of the robot, inside the paper's workspace box
x, y in [-0.5, 0.5] m, z in [0, 0.8] m, and within comfortable top-down reach of the M0609.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True, slots=True)
class Area:
    """An axis-aligned rectangle on the table top: centre (x, y) and size (dx, dy) in metres."""

    center: tuple[float, float]
    size: tuple[float, float]

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        """Whether (x, y) lies inside the area shrunk by `margin` on every side."""
        return (
            abs(x - self.center[0]) <= self.size[0] / 2 - margin
            and abs(y - self.center[1]) <= self.size[1] / 2 - margin
        )


@dataclass(frozen=True, slots=True)
class Stand:
    """A fixed block standing on the table: centre (x, y), top size (dx, dy) and height, in metres."""

    center: tuple[float, float]
    size: tuple[float, float]
    height: float

    def top_z(self, table_height: float = 0.0) -> float:
        """Height of the stand's top face above the base frame origin."""
        return table_height + self.height


@dataclass(frozen=True, slots=True)
class CellLayout:
    """The fixed geometry of the cell: cube size, table, fixture, staging/regrasp areas, workspace box."""

    cube_size: float = 0.025
    table_height: float = 0.0
    table_size: tuple[float, float] = (1.2, 1.2)
    # Corner of cell (0, 0, 0) of the target figure: the fixture's inner corner on the table.
    assembly_origin: tuple[float, float, float] = (0.45, -0.0375, 0.0)
    # An L-shaped fixture along the -x and -y sides of the assembly keeps the first pieces from sliding.
    fixture_height: float = 0.010
    fixture_thickness: float = 0.010
    staging: Area = field(default_factory=lambda: Area(center=(0.30, 0.32), size=(0.36, 0.22)))
    regrasp: Area = field(default_factory=lambda: Area(center=(0.30, -0.30), size=(0.16, 0.16)))
    # A raised stand in the regrasp area: a piece set down on it with the tool horizontal turns onto another
    # face while the tilted housing and wrist pass beside the stand, below its top (the table would block them).
    regrasp_stand: Stand = field(default_factory=lambda: Stand(center=(0.30, -0.30), size=(0.05, 0.05), height=0.08))
    workspace_min: tuple[float, float, float] = (-0.5, -0.5, 0.0)
    workspace_max: tuple[float, float, float] = (0.5, 0.5, 0.8)

    def cell_center(self, cell: tuple[int, int, int]) -> tuple[float, float, float]:
        """Centre of an integer figure cell in the base frame (metres)."""
        s = self.cube_size
        ox, oy, oz = self.assembly_origin
        return (ox + (cell[0] + 0.5) * s, oy + (cell[1] + 0.5) * s, oz + self.table_height + (cell[2] + 0.5) * s)


DEFAULT_LAYOUT = CellLayout()
