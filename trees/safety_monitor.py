"""The run's evaluation-only safety monitors: the simulator's true contacts, never seen by skills.

`count_new_contacts` runs every tick from the wiring's before-tick hook; `robot_contacts` is the pure rule of what
counts as a collision, tested on its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

ROBOT_BODIES = ("base_link", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "rg2", "d435i")
FINGER_BODIES = ("finger_l_body", "finger_r_body")


@dataclass
class SafetyCounters:
    """What the monitors saw during a run (from the before-tick hook)."""

    joint_limit_violations: int = 0
    collisions: int = 0
    collision_pairs: set = field(default_factory=set)
    _touching: set = field(default_factory=set)


def count_new_contacts(safety: SafetyCounters, sim_world: Any, grasp_target: str | None) -> None:
    """Add the robot contacts that began this tick to `safety` (`grasp_target`: the planned grasp's body name)."""
    m, d = sim_world.model, sim_world.data
    pairs = [(m.body(int(m.geom_bodyid[c.geom1])).name, m.body(int(m.geom_bodyid[c.geom2])).name)
             for c in d.contact[: d.ncon]]
    touching = robot_contacts(pairs, grasp_target)
    new = touching - safety._touching
    safety.collisions += len(new)
    safety.collision_pairs |= new
    safety._touching = touching


def robot_contacts(pairs: list[tuple[str, str]], target: str | None = None) -> set[tuple[str, str]]:
    """The (robot body, other body) contacts among simulator body pairs that count as collisions.

    Arm links, the housing and the camera touching anything count. A finger touching a piece is a grasp, not a
    collision, when the piece is the planned grasp's `target` or when both fingers touch it (a piece held for a
    set-down or a take-out has no planned grasp). The carried piece's own contacts are not counted here.
    """
    fingers: dict[str, set[str]] = {f: set() for f in FINGER_BODIES}
    for a, b in pairs:
        for finger, other in ((a, b), (b, a)):
            if finger in fingers:
                fingers[finger].add(other)
    gripped = {b for b in set.intersection(*fingers.values()) if b.startswith("piece_")} | ({target} if target else set())
    touching = set()
    for a, b in pairs:
        for robot_body, other in ((a, b), (b, a)):
            if other in ROBOT_BODIES or other in FINGER_BODIES:
                continue
            if robot_body in ROBOT_BODIES or (robot_body in FINGER_BODIES and other not in gripped):
                touching.add((robot_body, other))
    return touching
