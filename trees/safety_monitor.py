"""The run's evaluation-only safety monitors: the simulator's true contacts, never seen by skills.

`count_new_contacts` runs every tick from the wiring's before-tick hook; `robot_contacts` and `carried_contacts`
are the pure rules of what counts as a collision, tested on their own.

What the trial's `collisions` counter counts: each contact pair that begins (was not touching the tick before)
between
- an arm link, the gripper housing or the camera and anything that is not the robot;
- a finger and anything but the piece it grips (the planned grasp's piece, or a piece both fingers touch); a
  finger that touches a piece nobody planned to grip counts only if the piece is not gripped by both fingers
  within `FIRST_TOUCH_GRACE_S` (a take-out's first finger reaching its piece is a grasp, not a collision);
- a carried piece (gripped by both fingers, or gripped the tick before and still on one finger: an impact jolts
  it off a pad for that tick, seed 81229) and another piece, placed or resting, touching side on (a piece that
  already touched the other before it was gripped, e.g. resting side by side on the table, is not a new contact).
The carried piece touching the table, the stand or the fixture is not counted, nor a piece of the figure under it
(a contact normal within 30 deg of vertical, inside the figure's footprint): setting a piece down on them is the
task, and cubes 2 % larger than nominal make a piece touch its support a little before the release (seed 7).
Outside the footprint a carried piece coming down on a resting one counts. A carried piece that lands on a wrong
piece far above its seat tilts in the grip and then touches it side on, which counts. World geoms are named by
geom (table, regrasp_stand, fixture_x, ...), the rest by body.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

ROBOT_BODIES = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "rg2", "d435i")
FINGER_BODIES = ("finger_l_body", "finger_r_body")
FIRST_TOUCH_GRACE_S = 0.5  # s: a gripper closes on a piece well within this after its first finger touches it
# (x, y) lower and upper corners (m, base frame) of the area where pieces are stacked on purpose: the figure.
StackArea = tuple[tuple[float, float], tuple[float, float]]
VERTICAL_NORMAL_Z = 0.866  # |normal z| at or above this (30 deg from vertical) makes a piece-piece contact a stacking


@dataclass
class SafetyCounters:
    """What the monitors saw during a run (from the before-tick hook)."""

    joint_limit_violations: int = 0
    collisions: int = 0
    collision_pairs: set = field(default_factory=set)
    _touching: set = field(default_factory=set)
    _pieces_touching: set = field(default_factory=set)
    _pending: dict = field(default_factory=dict)  # (finger, piece) -> sim time of the first touch
    _gripped: set = field(default_factory=set)  # the pieces both fingers touched the tick before


@dataclass(frozen=True)
class _ContactNames:
    """Per-geom names of one model, and which geoms can take part in a counted contact."""

    names: np.ndarray  # object array: body name, or the geom name for geoms of the world body
    relevant: np.ndarray  # bool: robot, finger or piece geoms
    piece: np.ndarray  # bool: piece geoms


_NAMES_CACHE: dict[int, tuple[Any, _ContactNames]] = {}


def _contact_names(model: Any) -> _ContactNames:
    """The geom name table of `model`, built once per model."""
    cached = _NAMES_CACHE.get(id(model))
    if cached is not None and cached[0] is model:
        return cached[1]
    names, relevant, piece = [], [], []
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        name = model.body(body).name if body != 0 else (model.geom(g).name or "world")
        names.append(name)
        piece.append(name.startswith("piece_"))
        relevant.append(name in ROBOT_BODIES or name in FINGER_BODIES or piece[-1])
    table = _ContactNames(np.array(names, dtype=object), np.array(relevant, dtype=bool), np.array(piece, dtype=bool))
    _NAMES_CACHE[id(model)] = (model, table)
    return table


def contact_pairs(sim_world: Any) -> list[tuple[str, str]]:
    """The (name, name) pairs of the simulator's current contacts that involve the robot or a piece."""
    m, d = sim_world.model, sim_world.data
    n = int(d.ncon)
    if n == 0:
        return []
    table = _contact_names(m)
    g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
    # Only contacts touching the robot or a piece can count; the rest (camera-invisible static geoms) are skipped.
    keep = table.relevant[g1] | table.relevant[g2]
    return list(zip(table.names[g1[keep]].tolist(), table.names[g2[keep]].tolist(), strict=True))


def side_contacts(sim_world: Any, stack_area: StackArea | None = None) -> set[tuple[str, str]]:
    """The piece-piece contacts now, each as a sorted pair, less the stackings: a contact whose normal is within
    30 deg of vertical counts as the upper piece resting on (or being set down on) the lower one, where it lies
    inside `stack_area` (the figure's footprint; None: anywhere)."""
    m, d = sim_world.model, sim_world.data
    n = int(d.ncon)
    if n == 0:
        return set()
    table = _contact_names(m)
    g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
    stacked = np.abs(d.contact.frame[:n, 2]) >= VERTICAL_NORMAL_Z
    if stack_area is not None:
        xy = np.asarray(d.contact.pos[:n, :2])
        stacked &= np.all((xy >= stack_area[0]) & (xy <= stack_area[1]), axis=1)
    # Two geoms of different pieces, touching side on (the name table, vectorised: no per-contact Python).
    keep = table.piece[g1] & table.piece[g2] & (table.names[g1] != table.names[g2]) & ~stacked
    if not keep.any():
        return set()
    return {tuple(sorted((a, b))) for a, b in zip(table.names[g1[keep]].tolist(), table.names[g2[keep]].tolist(),
                                                  strict=True)}


def count_new_contacts(safety: SafetyCounters, sim_world: Any, grasp_target: str | None,
                       stack_area: StackArea | None = None) -> None:
    """Add the collisions that began this tick to `safety` (`grasp_target`: the planned grasp's body name;
    `stack_area`: where a piece set down on another is building, see side_contacts)."""
    now = float(sim_world.data.time)
    pairs = contact_pairs(sim_world)
    gripped = gripped_pieces(pairs)
    touching = robot_contacts(pairs, grasp_target)
    pieces_touching = side_contacts(sim_world, stack_area)
    new = touching - safety._touching
    # Gripped now, or a tick ago and still on one finger: the impact that knocks a piece jolts the carried one off
    # a finger pad for that tick (seed 81229: L's tilt hit B, uncounted). A released piece is off both fingers.
    on_a_finger = {b for a, b in pairs if a in FINGER_BODIES} | {a for a, b in pairs if b in FINGER_BODIES}
    jolted = safety._gripped & on_a_finger
    new |= carried_contacts(pieces_touching, safety._pieces_touching, gripped | jolted)
    for pair in new:
        robot_body, other = pair
        if robot_body in FINGER_BODIES and other.startswith("piece_"):
            safety._pending.setdefault(pair, now)
        else:
            _count(safety, pair)
    for pair, since in list(safety._pending.items()):
        if pair[1] in gripped or pair[1] == grasp_target:
            del safety._pending[pair]
        elif now - since > FIRST_TOUCH_GRACE_S:
            del safety._pending[pair]
            _count(safety, pair)
    safety._touching = touching
    safety._pieces_touching = pieces_touching
    safety._gripped = gripped


def _count(safety: SafetyCounters, pair: tuple[str, str]) -> None:
    safety.collisions += 1
    safety.collision_pairs.add(pair)


def gripped_pieces(pairs: list[tuple[str, str]]) -> set[str]:
    """The pieces that both fingers touch."""
    fingers: dict[str, set[str]] = {f: set() for f in FINGER_BODIES}
    for a, b in pairs:
        for finger, other in ((a, b), (b, a)):
            if finger in fingers:
                fingers[finger].add(other)
    return {b for b in set.intersection(*fingers.values()) if b.startswith("piece_")}


def carried_contacts(pieces_now: set[tuple[str, str]], pieces_before: set[tuple[str, str]],
                     gripped: set[str]) -> set[tuple[str, str]]:
    """(carried piece, other piece) for each piece-piece contact that began this tick while one of them is
    gripped; a contact that already existed when the piece was gripped is not new."""
    out = set()
    for a, b in pieces_now - pieces_before:
        if a in gripped:
            out.add((a, b))
        elif b in gripped:
            out.add((b, a))
    return out


def robot_contacts(pairs: list[tuple[str, str]], target: str | None = None) -> set[tuple[str, str]]:
    """The (robot body, other body) contacts among simulator body pairs that count as collisions.

    Arm links, the housing and the camera touching anything count. A finger touching a piece is a grasp, not a
    collision, when the piece is the planned grasp's `target` or when both fingers touch it (a piece held for a
    set-down or a take-out has no planned grasp). The carried piece's contacts are `carried_contacts`.
    """
    gripped = gripped_pieces(pairs) | ({target} if target else set())
    touching = set()
    for a, b in pairs:
        for robot_body, other in ((a, b), (b, a)):
            if other in ROBOT_BODIES or other in FINGER_BODIES:
                continue
            if robot_body in ROBOT_BODIES or (robot_body in FINGER_BODIES and other not in gripped):
                touching.add((robot_body, other))
    return touching
