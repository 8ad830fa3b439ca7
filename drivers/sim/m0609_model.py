"""The Doosan M0609 as MJCF, generated from the joint table and inertials of its URDF.

Source: `reference/m0609/facts.md` / `m0609.urdf` (doosan-robot2 @ jazzy 816ecb5). The joint origins keep the
URDF's rounded 1.571 rad so the simulated flange matches the published model (about 0.2 mm from an ideal one).
Collision shapes are primitives (capsules/cylinders); only the wrist links collide (with pieces), because the
upper arm never comes near them in top-down work and fewer contact pairs keep the physics fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

JOINT_NAMES: tuple[str, ...] = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")


@dataclass(frozen=True, slots=True)
class JointSpec:
    """One revolute joint of the URDF: origin in the parent link, limits, and its link's inertial."""

    name: str
    origin_xyz: tuple[float, float, float]
    origin_rpy: tuple[float, float, float]
    limit: float  # symmetric position limit, rad
    velocity: float  # rad/s
    effort: float  # N m
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # ixx iyy izz ixy ixz iyz


BASE_MASS = 3.18
BASE_COM = (-2.8e-05, -0.006045, 0.038403)
BASE_INERTIA = (0.017789, 0.011135, 0.020054, -7.4356e-06, 3.0378e-06, -0.00029038)

M0609_JOINTS: tuple[JointSpec, ...] = (
    JointSpec("joint_1", (0, 0, 0.1345), (0, 0, 0), 6.2832, 2.618, 163, 5.02, (7.2e-05, 0.036227, -0.003417),
              (0.026195, 0.016899, 0.022944, 2.3904e-05, -1.3319e-05, -0.00071987)),
    JointSpec("joint_2", (0, 0.0062, 0), (0, -1.571, -1.571), 6.2832, 2.618, 163, 8.04, (0.20447, 2.6e-05, 0.16005),
              (0.026743, 0.30084, 0.29898, -0.00019461, -0.00058734, -6.7892e-06)),
    JointSpec("joint_3", (0.411, 0, 0), (0, 0, 1.571), 2.618, 3.1416, 96, 3.6, (-2.2e-05, -0.006867, 0.043445),
              (0.018342, 0.018239, 0.01326, 1.1302e-05, -4.5308e-06, -0.00099247)),
    JointSpec("joint_4", (0, -0.368, 0), (1.571, 0, 0), 6.2832, 3.927, 50, 3.57, (4e-05, 0.097079, -0.10981),
              (0.08035, 0.066005, 0.029763, -4.6119e-06, -8.1798e-06, -0.028996)),
    JointSpec("joint_5", (0, 0, 0), (-1.571, 0, 0), 6.2832, 3.927, 50, 2.83, (-6.8e-05, 0.003827, 0.031969),
              (0.014275, 0.012569, 0.0085318, 2.2026e-05, 3.3017e-06, 0.00045077)),
    JointSpec("joint_6", (0, -0.121, 0), (1.571, 0, 0), 6.2832, 3.927, 50, 1.16, (-3e-05, -4.5e-05, -0.0539),
              (0.0080226, 0.0053992, 0.0053912, 1.371e-06, 6.3578e-06, 7.4676e-06)),
)

JOINT_LIMITS = np.array([j.limit for j in M0609_JOINTS])
VELOCITY_LIMITS = np.array([j.velocity for j in M0609_JOINTS])

# Position-servo gains per joint (N m/rad, N m s/rad) and reflected rotor inertia (kg m^2). The armature stands
# for the harmonic drives; together with implicit damping it keeps a 2 ms step stable and tracking within 1 mrad.
_KP = (6000.0, 6000.0, 4000.0, 1500.0, 1500.0, 1000.0)
_KV = (400.0, 400.0, 250.0, 60.0, 60.0, 40.0)
# A position servo's damping pulls toward zero speed; commanding q_d + (kv / kp) qd_d turns it into damping
# toward the desired speed (velocity feed-forward), which removes the lag of a moving target.
VELOCITY_FEEDFORWARD = np.array(_KV) / np.array(_KP)
_ARMATURE = (0.6, 0.6, 0.3, 0.08, 0.08, 0.05)

# Primitive shapes per link, in the link frame: (kind, fromto or None, size, collides).
_LINK_SHAPES: dict[str, tuple[tuple[str, tuple[float, ...], float, bool], ...]] = {
    "link_1": (("cylinder", (0, 0, -0.06, 0, 0, 0.06), 0.075, False),),
    "link_2": (("cylinder", (0, 0, 0.0, 0, 0, 0.16), 0.07, False),
               ("capsule", (0.0, 0, 0.16, 0.411, 0, 0.16), 0.06, False),
               ("cylinder", (0.411, 0, 0.0, 0.411, 0, 0.16), 0.06, False)),
    "link_3": (("cylinder", (0, 0, -0.06, 0, 0, 0.06), 0.06, False),),
    "link_4": (("capsule", (0, 0, -0.30, 0, 0, -0.06), 0.045, False),),
    "link_5": (("capsule", (0, 0, 0.0, 0, -0.085, 0), 0.042, True),),
    "link_6": (("cylinder", (0, 0, -0.035, 0, 0, 0.0), 0.035, True),),
}


def rpy_to_quat(rpy: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """URDF roll-pitch-yaw (fixed X, Y, Z) to a MuJoCo quaternion (w, x, y, z)."""
    x, y, z, w = Rotation.from_euler("xyz", rpy).as_quat()
    return (float(w), float(x), float(y), float(z))


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _link_geoms(link: str, rgba: str, collide_bits: tuple[int, int]) -> str:
    parts = []
    for i, (kind, fromto, size, collides) in enumerate(_LINK_SHAPES.get(link, ())):
        contype, conaffinity = collide_bits if collides else (0, 0)
        parts.append(
            f'<geom name="{link}_g{i}" type="{kind}" fromto="{_fmt(fromto)}" size="{size}" rgba="{rgba}" '
            f'contype="{contype}" conaffinity="{conaffinity}" mass="0"/>'
        )
    return "\n".join(parts)


def arm_mjcf(flange_children: str, collide_bits: tuple[int, int] = (4, 2)) -> str:
    """The arm's `<body>` tree (base_link .. link_6) with `flange_children` inserted into link_6.

    Link masses and inertias come from the URDF; geoms carry no mass. Bodies are gravity-compensated through
    the actuators (`actuatorgravcomp`), as the Doosan controller does, so torques still respect the limits.
    """
    white = "0.92 0.92 0.92 1"
    bi = BASE_INERTIA
    xml = (
        f'<body name="base_link" pos="0 0 0">'
        f'<inertial pos="{_fmt(BASE_COM)}" mass="{BASE_MASS}" fullinertia="{_fmt(bi)}"/>'
        f'<geom name="base_link_g0" type="cylinder" fromto="0 0 0 0 0 0.12" size="0.08" rgba="{white}" '
        f'contype="0" conaffinity="0" mass="0"/>'
    )
    closing = "</body>"
    for k, j in enumerate(M0609_JOINTS):
        link = f"link_{k + 1}"
        quat = rpy_to_quat(j.origin_rpy)
        xml += (
            f'<body name="{link}" pos="{_fmt(j.origin_xyz)}" quat="{_fmt(quat)}" gravcomp="1">'
            f'<inertial pos="{_fmt(j.com)}" mass="{j.mass}" fullinertia="{_fmt(j.inertia)}"/>'
            f'<joint name="{j.name}" type="hinge" axis="0 0 1" range="{-j.limit} {j.limit}" '
            f'armature="{_ARMATURE[k]}" actuatorgravcomp="true"/>'
            + _link_geoms(link, white, collide_bits)
        )
        closing += "</body>"
    xml += flange_children
    return xml + closing


def arm_actuators_mjcf() -> str:
    """Position servos on the six joints, force-limited to the URDF efforts, commands within the limits."""
    lines = []
    for k, j in enumerate(M0609_JOINTS):
        lines.append(
            f'<position name="act_{j.name}" joint="{j.name}" kp="{_KP[k]}" kv="{_KV[k]}" '
            f'ctrlrange="{-j.limit} {j.limit}" forcerange="{-j.effort} {j.effort}"/>'
        )
    return "\n".join(lines)
