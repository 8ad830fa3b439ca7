"""The singularity guard: measures how close a configuration is to the M0609's own singularities and to the
software joint limits, checks whole paths for singular crossings, and decides what to do when it fires.

Measures (all from the arm's kinematics; the ZYZ representation singularity at B = 0/180 deg is handled by
world_model.robot.posx and is not a property of the arm):
- wrist: |sin q5| (J5 near 0 aligns J4 and J6);
- elbow: |sin q3| (q3 near 0: arm stretched, the workspace boundary);
- shoulder: horizontal distance of the wrist centre from the J1 axis beyond the shoulder offset d2;
- the smallest singular value and the manipulability of the flange Jacobian (angular rows scaled by 0.3 m);
- joint-limit proximity: distance of each joint to its software limit.
When the guard fires on a candidate, the planner tries, in this order: another IK branch, a split of the
rotation through an intermediate waypoint, a regrasp; each decision carries the reason.

Where it applies: every sample of a straight Cartesian move, and where each joint move ends. The inside of
a joint-interpolated move may pass a singular set (that is how the arm changes IK branch; joint interpolation
is well defined there and the controller does no Cartesian control) but never a joint limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from world_model.robot.joint_limits import JointLimits
from world_model.robot.kinematics import A3, D4, M0609Kinematics

JACOBIAN_LENGTH_SCALE = 0.3  # m: makes angular and linear Jacobian rows comparable


@dataclass(frozen=True, slots=True)
class GuardConfig:
    """Thresholds below which a configuration counts as near-singular or too close to a limit."""

    wrist_min_deg: float = 10.0
    elbow_min_deg: float = 10.0
    shoulder_min_radius: float = 0.06
    limit_min_deg: float = 0.0  # distance inside the software limits (which already carry their margins)


@dataclass(frozen=True, slots=True)
class SingularityMeasures:
    """How far one configuration is from each singularity and from the software limits."""

    wrist_deg: float
    elbow_deg: float
    shoulder_radius: float
    limit_deg: float
    sigma_min: float
    manipulability: float


class GuardAction(Enum):
    """What the planner does about a candidate motion."""

    PROCEED = "proceed"
    OTHER_BRANCH = "other_branch"
    INTERMEDIATE_WAYPOINT = "intermediate_waypoint"
    REGRASP = "regrasp"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True, slots=True)
class GuardDecision:
    """A guard decision and the reason for it, in words a log reader understands."""

    action: GuardAction
    reason: str


def _axis_distance_deg(angles: np.ndarray) -> np.ndarray:
    """Distance (deg) of each angle from the nearest multiple of pi."""
    return np.degrees(np.arcsin(np.minimum(1.0, np.abs(np.sin(angles)))))


def batch_measures(qs: np.ndarray, limits: JointLimits) -> dict[str, np.ndarray]:
    """Closed-form wrist, elbow, shoulder and limit measures for many configurations (rows of qs)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    reach = A3 * np.sin(qs[:, 1]) + D4 * np.sin(qs[:, 1] + qs[:, 2])
    limit = np.degrees(np.min(np.minimum(qs - limits.soft_lower, limits.soft_upper - qs), axis=1))
    return {
        "wrist_deg": _axis_distance_deg(qs[:, 4]),
        "elbow_deg": _axis_distance_deg(qs[:, 2]),
        "shoulder_radius": np.abs(reach),
        "limit_deg": limit,
    }


def measures(kin: M0609Kinematics, q) -> SingularityMeasures:
    """All measures at one configuration, including the Jacobian's smallest singular value."""
    q = np.asarray(q, dtype=float)
    m = batch_measures(q, kin.limits)
    jac = kin.jacobian(q, "link_6")
    jac[3:] *= JACOBIAN_LENGTH_SCALE
    sv = np.linalg.svd(jac, compute_uv=False)
    return SingularityMeasures(
        wrist_deg=float(m["wrist_deg"][0]), elbow_deg=float(m["elbow_deg"][0]),
        shoulder_radius=float(m["shoulder_radius"][0]), limit_deg=float(m["limit_deg"][0]),
        sigma_min=float(sv[-1]), manipulability=float(np.prod(sv)),
    )


def violations(qs: np.ndarray, limits: JointLimits, config: GuardConfig = GuardConfig()) -> list[str]:
    """Why a sampled path is unsafe: near-singular samples, sign changes across a singular set, limits."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    m = batch_measures(qs, limits)
    found: list[str] = []

    def first(mask: np.ndarray) -> int:
        return int(np.argmax(mask))

    if np.any(m["wrist_deg"] < config.wrist_min_deg):
        k = first(m["wrist_deg"] < config.wrist_min_deg)
        found.append(f"wrist singularity: J5 {math.degrees(qs[k, 4]):.1f} deg at sample {k}")
    if np.any(np.diff(np.sign(np.sin(qs[:, 4]))) != 0):
        found.append("wrist singularity: J5 crosses 0/180 deg between samples")
    if np.any(m["elbow_deg"] < config.elbow_min_deg):
        k = first(m["elbow_deg"] < config.elbow_min_deg)
        found.append(f"elbow stretched: J3 {math.degrees(qs[k, 2]):.1f} deg at sample {k}")
    if np.any(np.diff(np.sign(np.sin(qs[:, 2]))) != 0):
        found.append("elbow singularity: J3 crosses 0 between samples")
    if np.any(m["shoulder_radius"] < config.shoulder_min_radius):
        k = first(m["shoulder_radius"] < config.shoulder_min_radius)
        found.append(f"shoulder singularity: wrist centre {1000 * m['shoulder_radius'][k]:.0f} mm from the J1 axis "
                     f"at sample {k}")
    if np.any(m["limit_deg"] < config.limit_min_deg):
        k = first(m["limit_deg"] < config.limit_min_deg)
        joint = int(np.argmin(np.minimum(qs[k] - limits.soft_lower, limits.soft_upper - qs[k]))) + 1
        found.append(f"joint limit: J{joint} {m['limit_deg'][k]:.1f} deg from its software limit at sample {k}")
    return found


def joint_move_violations(qs: np.ndarray, limits: JointLimits, config: GuardConfig = GuardConfig()) -> list[str]:
    """The guard on a joint-interpolated move: full checks where it ends, joint limits all along. Its start is
    where the arm already is (checked as the end of the motion before, or the state the plan starts from)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    found = violations(qs[-1:], limits, config)
    found += [r for r in violations(qs, limits, config) if r.startswith("joint limit") and r not in found]
    return found


def is_singular_crossing(reason: str) -> bool:
    """Whether a violation reason is a singularity (as opposed to a joint limit)."""
    return not reason.startswith("joint limit")


def decide(reasons_per_branch: dict[int, list[str]], chosen: int, can_split: bool, can_regrasp: bool) -> GuardDecision:
    """The guard's decision given each IK branch's violations for one motion (empty list = clean)."""
    if not reasons_per_branch.get(chosen):
        return GuardDecision(GuardAction.PROCEED, f"solution space {chosen} is clear")
    clean = [b for b, reasons in reasons_per_branch.items() if not reasons]
    why = "; ".join(reasons_per_branch[chosen])
    if clean:
        return GuardDecision(GuardAction.OTHER_BRANCH, f"solution space {chosen}: {why}; solution space {clean[0]} is clear")
    if can_split:
        return GuardDecision(GuardAction.INTERMEDIATE_WAYPOINT, f"every branch fails ({why}); split the rotation")
    if can_regrasp:
        return GuardDecision(GuardAction.REGRASP, f"every branch fails ({why}); regrasp to change the hand pose")
    return GuardDecision(GuardAction.INFEASIBLE, f"every branch fails ({why}) and no regrasp is left")
