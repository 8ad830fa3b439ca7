"""The MuJoCo scene of the cell, generated as MJCF from the cell layout, the tooling data and an episode's
domain parameters: table, areas, fixture, the M0609 with the RG2 and the wrist D435i, and the seven pieces.

Physics settings (chosen for >= 20x real time with every piece present): 2 ms step (the paper's PyBullet ran
at 4.2 ms; at 3-4 ms grasps became unreliable), implicit-fast integration (stiff servos stay stable), elliptic
friction cones with impratio 10, the Newton solver with 30 iterations at tolerance 1e-6 and 50 line-search
iterations (10 made grasps unstable). MuJoCo 4's body sleeping was 3x faster but let the fingers pass through
a sleeping piece, so it stays off. Each piece is built from the fewest boxes that are straight runs of its
cubes (15 boxes for the 27 cubes; same solid, mass and inertia): 44 resting contacts instead of 69 with every
piece lying in the staging area, and about a quarter less time per step. Contacts: pieces collide with the
table, the fixture, each other, the finger pads (explicit pairs) and the wrist; the finger pads also touch the
table; the arm never collides with the table or itself.

Piece-piece contacts go through a massless, invisible convex-mesh twin of each box (`HULL_SUFFIX`), not the
boxes: MuJoCo's box-box collider switches a resting face contact between one and two corner points at constant
penetration (~20 um), and each switch kicks a piece that rests on two supports of different heights; the kicks
kept it rocking at ~17 Hz and walking 0.1 mm/s for minutes (seed 8006: P on B, 4.7 mm in 60 s). Mesh-mesh
contacts of the same solids keep their points (0.04 mm in 20 s). The boxes keep every other contact (table,
fixture, pads, robot), so grasping is unchanged. The regrasp stand, a box itself, meets the pieces through a
twin in the same way.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from drivers.sim.calibration_board import calibration_board_mjcf
from drivers.sim.layouts import PiecePose
from drivers.sim.m0609_model import arm_actuators_mjcf, arm_mjcf
from drivers.sim.piece_boxes import fewest_runs
from drivers.sim.randomization import DomainParams
from world_model.cell_layout import CellLayout
from world_model.puzzle.pieces import PIECES
from world_model.robot.tooling import D435I, RG2

TIMESTEP = 0.002
SOLVER_ITERATIONS = 30
SOLVER_TOLERANCE = 1e-6
CAMERA_NAME = "wrist_camera"
TCP_SITE = "tcp"
GRIP_ACTUATOR = "act_grip"
FINGER_JOINTS = ("finger_l", "finger_r")
FINGER_GEOMS = ("pad_l", "pad_r")
# Finger damping lives in the joints, not in the force-limited servo: MuJoCo's implicit integration keeps an
# actuator's damping even while its force is clamped, which made the saturated fingers chatter.
FINGER_DAMPING = 150.0  # N s/m per finger: about 0.08 m/s per finger at the law's 12.5 N

# Contact bits: static (table, fixture) = 1, pieces = 2, moving robot parts = 4, finger pads = 8. Pads meet the
# table through the bits and the pieces only through explicit pairs (below).
_STATIC = 'contype="1" conaffinity="0"'
_PIECE = 'contype="2" conaffinity="5"'
_PIECE_HULL = 'contype="16" conaffinity="16" group="3" rgba="0 0 0 0" mass="0"'
HULL_SUFFIX = "_hull"  # piece_<letter>_<k>_hull: the convex twin of box k that meets the other pieces' twins
_FINGER = 'contype="8" conaffinity="1"'
# The regrasp stand: its box meets only the pads (conaffinity 8), its convex twin only the pieces' twins.
_STAND_BOX = 'contype="0" conaffinity="8"'
_STAND_HULL = 'contype="16" conaffinity="16" group="3" rgba="0 0 0 0"'
# Pad-piece contacts: the piece's friction, but a stiffer, critically damped contact (4 ms) than the pieces'
# 10 ms: the tangential compliance of a soft contact let a held piece creep ~3 mm per transfer, 0.7 mm now.
PAD_SOLREF = (0.004, 1.0)
_ROBOT = (4, 0)
# Each piece is built from the fewest boxes that are straight runs of its cubes (see piece_boxes).
PIECE_RUNS = {piece.letter: fewest_runs(piece.cells) for piece in PIECES}


def _f(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _quat_wxyz(rot: Rotation) -> tuple[float, float, float, float]:
    x, y, z, w = rot.as_quat()
    return (w, x, y, z)


def camera_mount_rotation(yaw: float = D435I.mount_yaw) -> Rotation:
    """Rotation of the camera optical frame (z forward, y down) in the flange frame."""
    return Rotation.from_euler("z", yaw)


def _gripper_mjcf() -> str:
    bx, by, bz = RG2.body_size
    fx, fy, fz = RG2.finger_size
    tip = RG2.flange_to_tcp + RG2.pad_length / 2
    zc = tip - fz / 2
    link_z = (bz + zc - fz / 2) / 2
    link_half = max((zc - fz / 2 - bz) / 2, 0.001)
    finger = []
    for name, axis, sign in (("l", "1 0 0", 1.0), ("r", "-1 0 0", -1.0)):
        finger.append(
            f'<body name="finger_{name}_body" gravcomp="1">'
            f'<joint name="finger_{name}" type="slide" axis="{axis}" range="0 {RG2.stroke_max / 2}" damping="{FINGER_DAMPING}"/>'
            f'<geom name="pad_{name}" type="box" pos="{sign * fx / 2} 0 {zc}" size="{fx / 2} {fy / 2} {fz / 2}" '
            f'mass="0.05" rgba="0.25 0.25 0.25 1" {_FINGER}/>'
            f'<geom name="link_{name}" type="box" pos="{sign * fx / 2} 0 {link_z}" size="{fx / 2 * 0.8} {fy / 2 * 0.8} '
            f'{link_half}" mass="0.01" rgba="0.6 0.6 0.6 1" contype="0" conaffinity="0"/>'
            f"</body>"
        )
    return (
        f'<body name="rg2" pos="0 0 0" gravcomp="1">'
        f'<geom name="rg2_housing" type="box" pos="0 0 {bz / 2}" size="{bx / 2} {by / 2} {bz / 2}" mass="0.78" '
        f'rgba="0.85 0.85 0.85 1" contype="{_ROBOT[0]}" conaffinity="{_ROBOT[1]}"/>'
        f'<site name="{TCP_SITE}" pos="0 0 {RG2.flange_to_tcp}" size="0.003" rgba="1 0 0 1" group="5"/>'
        + "".join(finger)
        + "</body>"
    )


def _camera_mjcf(params: DomainParams) -> str:
    intr = D435I.intrinsics
    pos = np.add(D435I.mount_offset, params.camera_offset)
    # MuJoCo cameras look along their -z with +y up; the optical frame looks along +z with +y down.
    rot = camera_mount_rotation() * Rotation.from_euler("x", np.pi)
    # MuJoCo puts the principal point at the image centre in corner coordinates (319.5 in OpenCV pixel-centre
    # terms for 640 px); the offsets move it to the D435i's (cx, cy).
    dx = (intr.width - 1) / 2 - intr.cx
    dy = (intr.height - 1) / 2 - intr.cy
    pixel = 3e-6
    return (
        f'<body name="d435i" pos="{_f(pos)}" gravcomp="1">'
        f'<geom name="d435i_housing" type="box" pos="0 0 -0.013" size="0.045 0.0125 0.0125" rgba="0.15 0.15 0.15 1" '
        f'contype="0" conaffinity="0" mass="0.07"/>'
        f'<camera name="{CAMERA_NAME}" quat="{_f(_quat_wxyz(rot))}" resolution="{intr.width} {intr.height}" '
        f'focalpixel="{intr.fx} {intr.fy}" principalpixel="{dx} {dy}" '
        f'sensorsize="{intr.width * pixel} {intr.height * pixel}"/>'
        f"</body>"
    )


def _areas_mjcf(layout: CellLayout, table_z: float) -> str:
    s = layout.cube_size
    z = table_z + 0.0002
    ox, oy, _ = layout.assembly_origin
    parts = []
    for name, area, rgba in (("staging", layout.staging, "0.75 0.85 0.95 1"),
                             ("regrasp", layout.regrasp, "0.95 0.85 0.70 1")):
        parts.append(
            f'<geom name="area_{name}" type="box" pos="{area.center[0]} {area.center[1]} {z}" '
            f'size="{area.size[0] / 2} {area.size[1] / 2} 0.0002" rgba="{rgba}" contype="0" conaffinity="0"/>'
        )
    parts.append(
        f'<geom name="area_assembly" type="box" pos="{ox + 1.5 * s} {oy + 1.5 * s} {z}" '
        f'size="{1.5 * s} {1.5 * s} 0.0002" rgba="0.80 0.80 0.80 1" contype="0" conaffinity="0"/>'
    )
    stand = layout.regrasp_stand
    centre = f"{stand.center[0]} {stand.center[1]} {table_z + stand.height / 2}"
    # The pieces rest on the stand's convex twin, not its box: a box-box contact switches between one and two
    # corner points and kept an upright L turning ~3 deg/s (no-fault trial 100036); the box meets the pads.
    parts.append(
        f'<geom name="regrasp_stand" type="box" pos="{centre}" size="{stand.size[0] / 2} {stand.size[1] / 2} '
        f'{stand.height / 2}" rgba="0.45 0.45 0.50 1" friction="0.7" {_STAND_BOX}/>'
        f'<geom name="regrasp_stand{HULL_SUFFIX}" type="mesh" mesh="regrasp_stand{HULL_SUFFIX}" pos="{centre}" '
        f'friction="0.7" {_STAND_HULL}/>'
    )
    parts.append(calibration_board_mjcf(layout, table_z))
    h, t = layout.fixture_height, layout.fixture_thickness
    length = 3 * s + t
    parts.append(
        f'<geom name="fixture_x" type="box" pos="{ox - t / 2} {oy + 3 * s / 2 - t / 2} {table_z + h / 2}" '
        f'size="{t / 2} {length / 2} {h / 2}" rgba="0.4 0.4 0.45 1" friction="0.7" {_STATIC}/>'
    )
    parts.append(
        f'<geom name="fixture_y" type="box" pos="{ox + 3 * s / 2 - t / 2} {oy - t / 2} {table_z + h / 2}" '
        f'size="{length / 2} {t / 2} {h / 2}" rgba="0.4 0.4 0.45 1" friction="0.7" {_STATIC}/>'
    )
    return "".join(parts)


def _box_vertices(half: np.ndarray) -> str:
    return " ".join(_f(half * (sx, sy, sz)) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1))


def _stand_hull_asset_mjcf(layout: CellLayout) -> str:
    """The 8-vertex mesh of the regrasp stand, for its twin that the pieces' twins rest on."""
    stand = layout.regrasp_stand
    half = np.array([stand.size[0] / 2, stand.size[1] / 2, stand.height / 2])
    return f'<mesh name="regrasp_stand{HULL_SUFFIX}" vertex="{_box_vertices(half)}"/>'


def _piece_hull_assets_mjcf(params: DomainParams) -> str:
    """The 8-vertex mesh of every piece box, for the piece-piece twins."""
    return "".join(
        f'<mesh name="piece_{piece.letter}_{k}{HULL_SUFFIX}" '
        f'vertex="{_box_vertices(run.half_extents() * params.pieces[piece.letter].cube_size)}"/>'
        for piece in PIECES
        for k, run in enumerate(PIECE_RUNS[piece.letter])
    )


def _pieces_mjcf(params: DomainParams, poses: dict[str, PiecePose]) -> str:
    parts = []
    for piece in PIECES:
        p = params.pieces[piece.letter]
        pose = poses[piece.letter]
        rgba = f"{_f(p.colour)} 1"
        material = f'friction="{p.friction} 0.005 0.0001" solref="{p.timeconst} {p.dampratio}" priority="1"'
        geoms = "".join(
            f'<geom name="piece_{piece.letter}_{k}" type="box" pos="{_f(run.centre() * p.cube_size)}" '
            f'size="{_f(run.half_extents() * p.cube_size)}" density="{p.density}" {material} '
            f'rgba="{rgba}" {_PIECE}/>'
            f'<geom name="piece_{piece.letter}_{k}{HULL_SUFFIX}" type="mesh" mesh="piece_{piece.letter}_{k}{HULL_SUFFIX}" '
            f'pos="{_f(run.centre() * p.cube_size)}" {material} {_PIECE_HULL}/>'
            for k, run in enumerate(PIECE_RUNS[piece.letter])
        )
        parts.append(
            f'<body name="piece_{piece.letter}" pos="{_f(pose.position)}" quat="{_f(pose.quat)}">'
            f'<freejoint name="piece_{piece.letter}_free"/>{geoms}</body>'
        )
    return "".join(parts)


def _pad_pairs_mjcf(params: DomainParams) -> str:
    pairs = []
    for piece in PIECES:
        f = params.pieces[piece.letter].friction
        for k in range(len(PIECE_RUNS[piece.letter])):
            for pad in FINGER_GEOMS:
                pairs.append(f'<pair geom1="{pad}" geom2="piece_{piece.letter}_{k}" condim="3" '
                             f'friction="{f} {f} 0.005 0.0001 0.0001" solref="{_f(PAD_SOLREF)}"/>')
    return "".join(pairs)


def build_scene_xml(layout: CellLayout, params: DomainParams, poses: dict[str, PiecePose]) -> str:
    """The whole cell as one MJCF string for an episode's parameters and initial piece poses."""
    intr = D435I.intrinsics
    table_z = layout.table_height + params.table_offset
    tx, ty = layout.table_size
    flange = _gripper_mjcf() + _camera_mjcf(params)
    return f"""<mujoco model="soma_cell">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic" impratio="10" iterations="{SOLVER_ITERATIONS}"
          ls_iterations="50" tolerance="{SOLVER_TOLERANCE}"/>
  <visual>
    <global offwidth="{intr.width}" offheight="{intr.height}"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.25 0.25 0.25" specular="0 0 0"/>
    <map znear="0.01" zfar="10"/>
  </visual>
  <asset>{_piece_hull_assets_mjcf(params)}{_stand_hull_asset_mjcf(layout)}</asset>
  <worldbody>
    <light name="overhead" pos="0.3 0 1.8" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <geom name="table" type="plane" pos="{tx / 2 - 0.3} 0 {table_z}" size="{tx / 2} {ty / 2} 0.05"
          rgba="0.55 0.50 0.45 1" friction="0.7" {_STATIC}/>
    {_areas_mjcf(layout, table_z)}
    {arm_mjcf(flange, collide_bits=_ROBOT)}
    {_pieces_mjcf(params, poses)}
  </worldbody>
  <tendon>
    <fixed name="grip_width"><joint joint="finger_l" coef="1"/><joint joint="finger_r" coef="1"/></fixed>
  </tendon>
  <equality>
    <joint joint1="finger_l" joint2="finger_r" polycoef="0 1 0 0 0" solref="0.005 1"/>
  </equality>
  <actuator>
    {arm_actuators_mjcf()}
    <position name="{GRIP_ACTUATOR}" tendon="grip_width" kp="5000" ctrlrange="0 {RG2.stroke_max}"
              forcerange="-{RG2.force_max} {RG2.force_max}"/>
  </actuator>
  <contact>
    <exclude body1="base_link" body2="link_1"/>
    {_pad_pairs_mjcf(params)}
  </contact>
</mujoco>
"""
