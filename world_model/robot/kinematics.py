"""M0609 + RG2 kinematics on placo: forward kinematics, Jacobians and inverse kinematics over all 8 branches.

IK: a closed-form solve of the ideal arm (spherical wrist, shoulder offset d2) gives one seed per Doosan
solution space; placo's solver then polishes each seed on the real model (the vendor's rounded pi/2 leaves
the ideal model 0.2 mm off), under the software joint limits. Seeding per branch makes the result complete
and fast (a few placo iterations per branch instead of a blind multi-start search).

Solution-space code (DRL manual bit layout, see reference/m0609/ros2_interface.md): bit 2 shoulder
(0: wrist centre in front of J1, 1: behind), bit 1 elbow (1: above), bit 0 wrist (1: flipped, J5 < 0).
Home [0, 0, 90, 0, 90, 0] deg is solution space 2.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import placo

from world_model.robot.joint_limits import DEFAULT_LIMITS, JOINT_NAMES, JointLimits
from world_model.robot.posx import rot_x, rot_z

URDF_PATH = Path(__file__).with_name("m0609_rg2.urdf")
FINGER_JOINTS: tuple[str, str] = ("rg2_finger_left_joint", "rg2_finger_right_joint")

# Ideal-model lengths from the URDF (m), for the closed-form seed.
D1, D2, A3, D4, D6 = 0.1345, 0.0062, 0.411, 0.368, 0.121
TCP_OFFSET = 0.195  # flange to TCP along the flange z axis; equals tooling.RG2.flange_to_tcp (tested)


@dataclass(frozen=True, slots=True)
class IKSolution:
    """One joint solution (rad) for a target pose, its Doosan solution space (0-7) and its residual."""

    q: np.ndarray
    sol_space: int
    position_error: float
    rotation_error: float


def solution_space(q: np.ndarray) -> int:
    """Doosan solution-space code (0-7) of a joint configuration, from the geometry of the ideal arm."""
    q1, q2, q3, q4, q5, q6 = (float(v) for v in q)
    reach = A3 * math.sin(q2) + D4 * math.sin(q2 + q3)  # wrist centre along link_1 x, in the arm plane
    shoulder = 1 if reach < 0 else 0
    elbow = 1 if (q3 > 0) != bool(shoulder) else 0
    wrist = 1 if math.sin(q5) < 0 else 0
    return shoulder * 4 + elbow * 2 + wrist


def solution_spaces(qs: np.ndarray) -> np.ndarray:
    """`solution_space` of every row of qs (vectorised, same formula)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    reach = A3 * np.sin(qs[:, 1]) + D4 * np.sin(qs[:, 1] + qs[:, 2])
    shoulder = (reach < 0).astype(int)
    elbow = ((qs[:, 2] > 0) != shoulder.astype(bool)).astype(int)
    wrist = (np.sin(qs[:, 4]) < 0).astype(int)
    return shoulder * 4 + elbow * 2 + wrist


def _wrap_near(q: np.ndarray, reference: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray | None:
    """The 2*pi-equivalent of q nearest `reference` inside [lower, upper]; None if none fits."""
    out = q + 2.0 * np.pi * np.round((reference - q) / (2.0 * np.pi))
    for i in range(len(out)):
        while out[i] < lower[i]:
            out[i] += 2.0 * np.pi
        while out[i] > upper[i]:
            out[i] -= 2.0 * np.pi
        if out[i] < lower[i]:
            return None
    return out


# Rz(-pi/2) Ry(-pi/2): the fixed rotation from link_1 to link_2 at q2 = 0 (ideal model).
_M12 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
_RX90_T = rot_x(np.pi / 2).T


def analytic_seeds(flange: np.ndarray, q4_hint: float = 0.0) -> dict[int, np.ndarray]:
    """Closed-form IK of the ideal M0609 for a flange pose: {solution space: q} for every reachable branch."""
    rot = flange[:3, :3]
    wx, wy, wz = (flange[:3, 3] - D6 * rot[:, 2]).tolist()
    r = math.hypot(wx, wy)
    seeds: dict[int, np.ndarray] = {}
    if r < D2:
        return seeds  # wrist centre inside the offset cylinder around J1: no shoulder solution
    phi = math.atan2(wy, wx)
    off = math.asin(D2 / r)
    v = wz - D1
    for shoulder, q1 in ((0, phi - off), (1, phi - math.pi + off)):
        u = wx * math.cos(q1) + wy * math.sin(q1)
        cos_q3 = (u * u + v * v - A3 * A3 - D4 * D4) / (2.0 * A3 * D4)
        if abs(cos_q3) > 1.0:
            continue
        r01 = rot_z(q1) @ _M12
        for elbow_up in (1, 0):
            q3 = math.acos(cos_q3) * (1.0 if elbow_up != shoulder else -1.0)
            q2 = math.atan2(u, v) - math.atan2(D4 * math.sin(q3), A3 + D4 * math.cos(q3))
            # R03 = Rz(q1) M12 Rz(q2 + q3 + pi/2); the wrist then is Rz(q4) Ry(q5) Rz(q6).
            w = (_RX90_T @ (r01 @ rot_z(q2 + q3 + math.pi / 2)).T @ rot).tolist()
            sin_b = math.hypot(w[0][2], w[1][2])
            b = math.atan2(sin_b, w[2][2])
            if sin_b < 1e-9:
                a = q4_hint
                c = math.atan2(w[1][0], w[0][0]) - a
            else:
                a = math.atan2(w[1][2], w[0][2])
                c = math.atan2(w[2][1], -w[2][0])
            seeds[shoulder * 4 + elbow_up * 2] = np.array([q1, q2, q3, a, b, c])
            seeds[shoulder * 4 + elbow_up * 2 + 1] = np.array([q1, q2, q3, a + math.pi, -b, c + math.pi])
    return seeds


def rotation_angle(rotation: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix, accurate near 0 (arccos of the trace alone is not)."""
    r = rotation
    sin_angle = 0.5 * math.sqrt((r[2, 1] - r[1, 2]) ** 2 + (r[0, 2] - r[2, 0]) ** 2 + (r[1, 0] - r[0, 1]) ** 2)
    return math.atan2(sin_angle, (r[0, 0] + r[1, 1] + r[2, 2] - 1.0) / 2.0)


def urdf_origin(element: ET.Element | None) -> np.ndarray:
    """4x4 pose of a URDF <origin xyz rpy> element (identity when absent); rpy is fixed-axis roll-pitch-yaw."""
    pose = np.eye(4)
    if element is None:
        return pose
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    roll, pitch, yaw = (float(v) for v in element.get("rpy", "0 0 0").split())
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    pose[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    pose[:3, 3] = xyz
    return pose


@dataclass(frozen=True, slots=True)
class _ChainJoint:
    parent: str
    origin: np.ndarray
    axis: np.ndarray
    kind: str  # 'revolute', 'prismatic' or 'fixed'
    arm_index: int  # 0-5 for the arm joints, -1 for the fingers (driven by the half opening)


class ChainFK:
    """Forward kinematics of the URDF's kinematic tree for many configurations at once (numpy).

    Path checks need the frames of hundreds of configurations per motion; one batched matrix product per
    joint is ~100x cheaper than as many placo updates. Tested against placo to 1e-9 m.
    """

    def __init__(self, urdf_path: Path = URDF_PATH) -> None:
        self.joints: dict[str, _ChainJoint] = {}
        for joint in ET.parse(urdf_path).getroot().iter("joint"):
            name = joint.get("name")
            axis = joint.find("axis")
            self.joints[joint.find("child").get("link")] = _ChainJoint(
                joint.find("parent").get("link"), urdf_origin(joint.find("origin")),
                np.array([float(v) for v in (axis.get("xyz").split() if axis is not None else "0 0 1".split())]),
                joint.get("type"), JOINT_NAMES.index(name) if name in JOINT_NAMES else -1)
        for link, joint in self.joints.items():
            if joint.kind in ("revolute", "continuous") and not np.allclose(joint.axis, (0.0, 0.0, 1.0)):
                raise ValueError(f"{urdf_path}: the joint to {link} turns about {joint.axis}, expected z")
        self._rz_parts: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for link, joint in self.joints.items():
            if joint.kind in ("revolute", "continuous"):
                o = joint.origin
                p, q, c = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4))
                p[:3, 0], p[:3, 1] = o[:3, 0], o[:3, 1]
                q[:3, 0], q[:3, 1] = o[:3, 1], -o[:3, 0]
                c[:, 2], c[:, 3] = o[:, 2], o[:, 3]
                self._rz_parts[link] = (p, q, c)

    def _moving_ancestor(self, link: str, finger_half_opening: float) -> tuple[str, np.ndarray]:
        """The nearest link at or above `link` that an arm joint moves (or the root), and the constant
        transform from it to `link` (fixed joints, fingers at the given opening)."""
        offset = np.eye(4)
        while link in self.joints and self.joints[link].kind in ("fixed", "prismatic"):
            joint = self.joints[link]
            step = joint.origin.copy()
            if joint.kind == "prismatic":
                step[:3, 3] += finger_half_opening * (joint.origin[:3, :3] @ joint.axis)
            offset = step @ offset
            link = joint.parent
        return link, offset

    def poses_of(self, qs, targets: tuple[tuple[str, np.ndarray], ...], finger_half_opening: float = 0.0) -> np.ndarray:
        """(N, len(targets), 4, 4) world poses of `link @ offset` for each (link, offset) target at each row of
        qs: the arm links once, then one batched product with the constant offsets (fewer numpy calls than
        one product per frame, which matters at a few dozen configurations)."""
        return self.poses_by_plan(qs, self.target_plan(targets, finger_half_opening))

    def target_plan(self, targets: tuple[tuple[str, np.ndarray], ...],
                    finger_half_opening: float = 0.0) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
        """What `poses_of` computes for these targets (arm links to update, which one each target hangs on,
        and the constant offsets), for callers that reuse the same targets many times."""
        resolved = [self._moving_ancestor(link, finger_half_opening) for link, _ in targets]
        anchors = tuple(dict.fromkeys(link for link, _ in resolved))
        index = np.array([anchors.index(link) for link, _ in resolved])
        offsets = np.array([const @ offset for (_, const), (_, offset) in zip(resolved, targets, strict=True)])
        return anchors, index, offsets

    def poses_by_plan(self, qs, plan: tuple[tuple[str, ...], np.ndarray, np.ndarray]) -> np.ndarray:
        """`poses_of` with a precomputed `target_plan`."""
        anchors, index, offsets = plan
        return self.poses(np.atleast_2d(np.asarray(qs, dtype=float)), anchors)[:, index] @ offsets

    def poses(self, qs, frames: tuple[str, ...], finger_half_opening: float = 0.0) -> np.ndarray:
        """(N, len(frames), 4, 4) world poses of the frames at each row of qs (N, 6)."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        cos, sin = np.cos(qs)[:, :, None, None], np.sin(qs)[:, :, None, None]
        known: dict[str, np.ndarray] = {}

        def pose_of(link: str) -> np.ndarray:
            if link not in known:
                joint = self.joints.get(link)
                if joint is None:  # the root
                    known[link] = np.broadcast_to(np.eye(4), (len(qs), 4, 4))
                elif joint.kind == "fixed":
                    known[link] = pose_of(joint.parent) @ joint.origin
                elif joint.kind == "prismatic":
                    moved = joint.origin.copy()
                    moved[:3, 3] += finger_half_opening * (joint.origin[:3, :3] @ joint.axis)
                    known[link] = pose_of(joint.parent) @ moved
                else:  # origin @ Rz(q) = cos q * P + sin q * Q + C, every revolute axis being z (checked)
                    p, q, c = self._rz_parts[link]
                    k = joint.arm_index
                    known[link] = pose_of(joint.parent) @ (cos[:, k] * p + sin[:, k] * q + c)
            return known[link]

        return np.stack([pose_of(f) for f in frames], axis=1)


class M0609Kinematics:
    """FK, Jacobians and IK of the M0609 + RG2 on placo; not thread-safe (one placo model per instance)."""

    def __init__(self, limits: JointLimits = DEFAULT_LIMITS, urdf_path: Path = URDF_PATH) -> None:
        self.limits = limits
        self._urdf_path = urdf_path
        self.robot = placo.RobotWrapper(str(urdf_path), placo.Flags.ignore_collisions)
        self._arm = slice(7, 13)
        self._fingers = slice(13, 15)
        self._soft = (limits.soft_lower, limits.soft_upper)
        lo, hi = self._soft
        for name, low, high in zip(JOINT_NAMES, lo, hi, strict=True):
            self.robot.set_joint_limits(name, float(low), float(high))
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.mask_fbase(True)
        for name in FINGER_JOINTS:
            self.solver.mask_dof(name)
        self.solver.enable_joint_limits(True)
        self._task = self.solver.add_frame_task("tcp", np.eye(4))
        self._task.configure("tcp", "soft", 1.0, 1.0)
        self.solver.add_regularization_task(1e-6)

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame of the model."""
        return tuple(self.robot.frame_names())

    def _set(self, q: np.ndarray, finger_half_opening: float = 0.0) -> None:
        self.robot.state.q[self._arm] = q
        self.robot.state.q[self._fingers] = finger_half_opening
        self.robot.update_kinematics()

    def fk(self, q, frame: str = "tcp") -> np.ndarray:
        """4x4 pose of `frame` (default the TCP; 'link_6' is the flange) in the base frame."""
        self._set(np.asarray(q, dtype=float))
        return np.array(self.robot.get_T_world_frame(frame))

    def frame_poses(self, q, frames: tuple[str, ...], finger_half_opening: float = 0.0) -> list[np.ndarray]:
        """Poses of several frames at q (fingers at the given half opening, m), one kinematics update."""
        self._set(np.asarray(q, dtype=float), finger_half_opening)
        return [self.robot.get_T_world_frame(f) for f in frames]

    @cached_property
    def chain(self) -> ChainFK:
        """Batched numpy forward kinematics of the same URDF (for path checks)."""
        return ChainFK(self._urdf_path)

    def frame_poses_batch(self, qs, frames: tuple[str, ...], finger_half_opening: float = 0.0) -> np.ndarray:
        """(N, len(frames), 4, 4) poses of several frames at many configurations (rows of qs)."""
        return self.chain.poses(qs, frames, finger_half_opening)

    def jacobian(self, q, frame: str = "tcp") -> np.ndarray:
        """6x6 Jacobian [linear; angular] of `frame` in base-aligned axes at the frame origin."""
        self._set(np.asarray(q, dtype=float))
        return np.array(self.robot.frame_jacobian(frame, "local_world_aligned"))[:, 6:12]

    def refine(self, target: np.ndarray, seed: np.ndarray, iterations: int = 30, tol: float = 1e-8):
        """Polish a seed with placo's solver toward the TCP target; returns (q, position err m, angle err rad)."""
        state = self.robot.state.q
        state[self._arm] = seed
        state[self._fingers] = 0.0
        self.robot.update_kinematics()
        self._task.T_world_frame = target
        pos_err = rot_err = math.inf
        # Quadratic convergence: a 0.2 mm seed (closed form) or an extrapolated line waypoint reaches ~1e-8
        # in one step, so the error is checked after every step (cheaper than a second solve).
        for _ in range(iterations):
            self.solver.solve(True)
            self.robot.update_kinematics()
            current = self.robot.get_T_world_frame("tcp")
            d = current[:3, 3] - target[:3, 3]
            pos_err = math.sqrt(float(d @ d))
            rot_err = rotation_angle(current[:3, :3].T @ target[:3, :3])
            if pos_err < tol and rot_err < tol:
                break
        # Read q afresh: the solver may replace the state's array, leaving `state` stale.
        return np.array(self.robot.state.q[self._arm]), pos_err, rot_err

    def ik(self, target: np.ndarray, reference_q=None, branches: tuple[int, ...] | None = None,
           tol: float = 1e-6) -> list[IKSolution]:
        """Every distinct IK solution of a TCP pose within the software limits, one per solution space.

        Each is the 2*pi-equivalent nearest `reference_q` (default zeros); `branches` restricts the spaces.
        """
        found = list(self.iter_ik(target, reference_q, branches, tol, nearest_first=False))
        return sorted(found, key=lambda s: s.sol_space)

    def iter_ik(self, target: np.ndarray, reference_q=None, branches: tuple[int, ...] | None = None,
                tol: float = 1e-6, nearest_first: bool = True) -> Iterator[IKSolution]:
        """The solutions of `ik`, polished lazily: nearest `reference_q` first (by the closed-form seed's
        joint distance) when `nearest_first`, so a caller that takes the first clean one polishes one."""
        target = np.asarray(target, dtype=float)
        reference = np.zeros(6) if reference_q is None else np.asarray(reference_q, dtype=float)
        flange = target.copy()
        flange[:3, 3] = target[:3, 3] - TCP_OFFSET * target[:3, 2]
        lo, hi = self._soft
        seeds = []
        for space, seed in sorted(analytic_seeds(flange, float(reference[3])).items()):
            if branches is not None and space not in branches:
                continue
            seed = _wrap_near(seed, reference, lo, hi)
            if seed is not None:
                seeds.append((space, seed))
        if nearest_first:
            seeds.sort(key=lambda item: float(np.sum(np.abs(item[1] - reference))))
        solutions: list[IKSolution] = []
        for space, seed in seeds:
            q, pos_err, rot_err = self.refine(target, seed)
            if pos_err > tol or rot_err > tol or not self.limits.within_soft(q, 1e-7):
                continue
            if solution_space(q) != space:
                continue  # polishing slid onto another branch (a singular target): keep that branch's own
            if any(float(np.max(np.abs(q - s.q))) < 1e-5 for s in solutions):
                continue
            solution = IKSolution(q, space, pos_err, rot_err)
            solutions.append(solution)
            yield solution
