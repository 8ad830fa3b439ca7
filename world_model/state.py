"""The one `WorldModel` of a run: typed sections every node reads and writes through the blackboard.

Sections (DESIGN.md): `assembly` (target figure, placed pieces), `pieces` (per piece: pose mean and
covariance, last seen, where it is), `robot` (joints, TCP, gripper), `map` (point cloud, camera extrinsics),
`plan` (current placement, grasp, trajectory), `operator` (last command), `failures` (history).
Each section is a mutable dataclass shared by reference: the blackboard entry named after the section holds
it, nodes declare the section as a port and update it in place. Imports nothing outside world_model.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from world_model.failures import Failure, FailureCategory, FaultEvent

Cell = tuple[int, int, int]


class PieceLocation(enum.Enum):
    """Where a piece is believed to be."""

    UNKNOWN = "unknown"  # never seen, or lost
    ON_TABLE = "on_table"
    ON_STAND = "on_stand"  # set down on the regrasp stand (cell_layout.regrasp_stand) to turn it onto another face
    IN_GRIPPER = "in_gripper"
    PLACED = "placed"


@dataclass(frozen=True, slots=True)
class PlacedPiece:
    """A piece the assembly holds: its letter, the figure cells it fills, when it was placed (s), how far (m, in
    the table plane) it was set down off its centred place to keep clear of its neighbours, and how far off
    that Verify measured it (the mean over its cubes)."""

    letter: str
    cells: tuple[Cell, ...]
    time: float
    shift: tuple[float, float] = (0.0, 0.0)
    measured_offset: tuple[float, float] = (0.0, 0.0)


@dataclass
class AssemblySection:
    """The target figure (its cells) and the pieces placed so far, in order."""

    figure_name: str = ""
    figure_cells: tuple[Cell, ...] = ()
    placed: list[PlacedPiece] = field(default_factory=list)

    @property
    def occupied(self) -> frozenset[Cell]:
        """Cells filled by placed pieces."""
        return frozenset(c for p in self.placed for c in p.cells)

    @property
    def placed_letters(self) -> tuple[str, ...]:
        """Letters of the placed pieces, in placement order."""
        return tuple(p.letter for p in self.placed)

    @property
    def complete(self) -> bool:
        """True when every cell of the figure is filled."""
        return bool(self.figure_cells) and self.occupied >= frozenset(self.figure_cells)

    def resting_on(self, letter: str) -> tuple[str, ...]:
        """The placed pieces that rest on `letter`, directly or through others, top-down (highest cube first,
        later placements first among equals): what must come out before `letter` can."""
        placed = {p.letter: p for p in self.placed}
        if letter not in placed:
            return ()
        order = {p.letter: i for i, p in enumerate(self.placed)}
        above: set[str] = set()
        frontier = {letter}
        while frontier:
            below_cells = {(x, y, z + 1) for k in frontier for x, y, z in placed[k].cells}
            frontier = {k for k, p in placed.items() if k != letter and k not in above
                        and below_cells & set(p.cells)}
            above |= frontier
        return tuple(sorted(above, key=lambda k: (-max(c[2] for c in placed[k].cells), -order[k])))

    def remove(self, letter: str) -> PlacedPiece | None:
        """Forget a placed piece (it was taken out again); returns it, or None if it was not placed."""
        for i, p in enumerate(self.placed):
            if p.letter == letter:
                return self.placed.pop(i)
        return None


@dataclass
class PieceEstimate:
    """What the world model believes about one piece: cube centres (n x 3, m, base frame), the 6x6 pose
    covariance over [position (m), rotation (rad)], when it was last seen (s), and where it is."""

    letter: str
    cube_centres: np.ndarray
    covariance: np.ndarray
    last_seen: float
    location: PieceLocation = PieceLocation.ON_TABLE
    cube_size: float = 0.025

    @property
    def position_sigma(self) -> float:
        """Largest standard deviation of the position (m)."""
        return float(np.sqrt(np.max(np.diag(self.covariance)[:3])))

    @property
    def rotation_sigma(self) -> float:
        """Largest standard deviation of the rotation (rad)."""
        return float(np.sqrt(np.max(np.diag(self.covariance)[3:])))


@dataclass
class PiecesSection:
    """Per-piece estimates, keyed by letter; pieces never seen are absent."""

    estimates: dict[str, PieceEstimate] = field(default_factory=dict)

    def at(self, location: PieceLocation) -> tuple[str, ...]:
        """Letters of the pieces believed to be at `location`, sorted."""
        return tuple(sorted(k for k, e in self.estimates.items() if e.location is location))

    def set_location(self, letter: str, location: PieceLocation) -> None:
        """Move a known piece to a new location (KeyError for an unknown piece)."""
        self.estimates[letter].location = location


def take_out(assembly: AssemblySection, pieces: PiecesSection, letter: str, cube_centres: np.ndarray | None,
             time: float, position_sigma: float = 0.01, rotation_sigma: float = 0.2) -> PlacedPiece | None:
    """Un-place `letter` (it was taken back out of the assembly): it leaves `assembly.placed` and, with
    `cube_centres`, rests ON_TABLE there with a grown covariance (dead reckoning until the next look);
    without (it was not where it was believed to be), its location is UNKNOWN so the next look searches for it.
    Returns the placement removed, or None when the piece was not placed."""
    removed = assembly.remove(letter)
    if removed is None:
        return None
    covariance = np.diag([position_sigma**2] * 3 + [rotation_sigma**2] * 3)
    prior = pieces.estimates.get(letter)
    cube_size = prior.cube_size if prior is not None else 0.025
    if cube_centres is None:
        centres = prior.cube_centres if prior is not None else np.zeros((0, 3))
        pieces.estimates[letter] = PieceEstimate(letter, np.asarray(centres, dtype=float), covariance, time,
                                                 PieceLocation.UNKNOWN, cube_size)
    else:
        set_down(pieces, letter, cube_centres, time, position_sigma, rotation_sigma)
    return removed


def set_down(pieces: PiecesSection, letter: str, cube_centres: np.ndarray, time: float,
             position_sigma: float = 0.01, rotation_sigma: float = 0.2) -> None:
    """`letter` was set down by the robot: it rests ON_TABLE at `cube_centres` with a grown covariance (dead
    reckoning until the next look)."""
    prior = pieces.estimates.get(letter)
    cube_size = prior.cube_size if prior is not None else 0.025
    covariance = np.diag([position_sigma**2] * 3 + [rotation_sigma**2] * 3)
    pieces.estimates[letter] = PieceEstimate(letter, np.asarray(cube_centres, dtype=float).copy(), covariance,
                                             time, PieceLocation.ON_TABLE, cube_size)


@dataclass
class RobotSection:
    """The robot as last measured: joints (rad), TCP pose (4x4), gripper width (m), force (N), object held."""

    joints: np.ndarray = field(default_factory=lambda: np.zeros(6))
    tcp_pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    gripper_width: float = 0.0
    gripper_force: float = 0.0
    object_detected: bool = False
    time: float = 0.0


@dataclass
class MapSection:
    """The registered point cloud of the cell (N x 3, m) and the camera extrinsics in the flange frame."""

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    camera_mounting: np.ndarray = field(default_factory=lambda: np.eye(4))
    calibrated: bool = False
    views: int = 0
    table_z: float | None = None  # measured table height (m), from the resting pieces


@dataclass(frozen=True)
class GraspPlan:
    """A planned pick and place of one piece: TCP poses (4x4) to grasp and to release, the grasp width (m),
    joint goals (rad) above both, and whether it is a regrasp (a flip onto the stand, `regrasps` 1) or the
    insertion (0)."""

    letter: str
    pick_tcp: np.ndarray
    place_tcp: np.ndarray
    width: float
    pick_joints: np.ndarray
    place_joints: np.ndarray
    regrasps: int = 0
    note: str = ""
    kind: str = "insert"  # "insert": top-down into the assembly; "flip": tilted onto the regrasp stand
    pick_clear_z: float | None = None  # m: height of the approach above the pick and of the lift (None: default)
    retract_tcps: tuple[np.ndarray, ...] = ()  # a flip's moves after release: along the tool axis, then up
    result_centres: np.ndarray | None = None  # a flip's planned cube centres on the stand (dead reckoning)
    support_z: float | None = None  # m: height of what the piece rested on at the pick (table or stand top)
    flips_left: int = 0  # flips still planned after this one before the insertion
    place_shift: tuple[float, float] = (0.0, 0.0)  # m: an insertion's offset off the centred place (clearance)
    slow_from_z: float | None = None  # m: TCP height below which an insertion descends at the slow speed


@dataclass(frozen=True, slots=True)
class PlacementChoice:
    """A chosen placement: piece letter, the figure cells it will fill, who chose it and its action index; a
    learned chooser adds its Q value, how many actions its mask allowed, and the best (action, Q) pairs."""

    letter: str
    cells: tuple[Cell, ...]
    chooser: str
    action: int = -1
    q_value: float = math.nan
    mask_size: int = 0
    candidates: tuple[tuple[int, float], ...] = ()


@dataclass
class PlanSection:
    """The current placement, grasp plan and trajectory length so far; `rejected` keeps placements that
    failed so a chooser picks another one."""

    placement: PlacementChoice | None = None
    grasp: GraspPlan | None = None
    trajectory_length: float = 0.0  # m of TCP travel planned and executed in this run
    rejected: set[tuple[str, tuple[Cell, ...]]] = field(default_factory=set)
    regrasps: int = 0  # flips on the regrasp stand executed in this run
    choices: list[PlacementChoice] = field(default_factory=list)  # every placement chosen, in order
    last_kind: str = ""  # kind of the last transfer Place completed ("insert" or "flip")

    def clear(self) -> None:
        """Forget the current placement and grasp (a new cycle starts)."""
        self.placement = None
        self.grasp = None


@dataclass(frozen=True, slots=True)
class OperatorCommand:
    """One command from the operator: start, stop, retry, or abort; where it came from; when (s)."""

    name: str
    source: str
    time: float


@dataclass
class OperatorSection:
    """The operator's last command and whether the cell is stopped by them."""

    last: OperatorCommand | None = None
    stopped: bool = False
    waiting_for: str = ""


@dataclass
class FailuresSection:
    """Every classified failure in order, the faults the fault plan injected, and the remedies taken."""

    history: list[Failure] = field(default_factory=list)
    faults: list[FaultEvent] = field(default_factory=list)
    remedies: list[tuple[float, str, str]] = field(default_factory=list)  # (time, failure kind, remedy)
    pending: Failure | None = None
    assembly_rechecked: int = 0  # failures of `history` already weighed for a recheck of the built part

    def record(self, failure: Failure) -> None:
        """Append a failure and mark it as the one Recover must handle next."""
        self.history.append(failure)
        self.pending = failure

    def by_category(self) -> dict[FailureCategory, int]:
        """Failure counts per category (every category present, zero when none)."""
        counts = {c: 0 for c in FailureCategory}
        for f in self.history:
            counts[f.category] += 1
        return counts


@dataclass
class WorldModel:
    """All sections of one run; `entries()` gives the blackboard entries the runner provides."""

    assembly: AssemblySection = field(default_factory=AssemblySection)
    pieces: PiecesSection = field(default_factory=PiecesSection)
    robot: RobotSection = field(default_factory=RobotSection)
    map: MapSection = field(default_factory=MapSection)
    plan: PlanSection = field(default_factory=PlanSection)
    operator: OperatorSection = field(default_factory=OperatorSection)
    failures: FailuresSection = field(default_factory=FailuresSection)

    SECTION_NAMES = ("assembly", "pieces", "robot", "map", "plan", "operator", "failures")

    def entries(self) -> dict[str, Any]:
        """Blackboard entry name -> section object, for every section."""
        return {name: getattr(self, name) for name in self.SECTION_NAMES}

    @staticmethod
    def entry_types() -> dict[str, type]:
        """Blackboard entry name -> section type (what the mission loader is told the runner provides)."""
        return {
            "assembly": AssemblySection, "pieces": PiecesSection, "robot": RobotSection, "map": MapSection,
            "plan": PlanSection, "operator": OperatorSection, "failures": FailuresSection,
        }
