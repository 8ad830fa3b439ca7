"""Planning one flip of a resting piece onto the regrasp stand with IK, the singularity guard and the collision
scene (fcl): top-down pick, lift, a joint move that tilts the tool over the stand, a straight descent onto the
stand, release, a straight retract along the tool axis, and a straight move up.

The pure geometry (which flips exist, where the piece lands) is skills.nodes.flips; this module turns one
flip into joint goals for the cell's arm, trying the four yaws of the square stand and both IK branches
nearest the arm first. What is checked is what Place executes: the same joint goals, and straight lines
re-solved on the same branch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from skills.motion.cartesian import straight_line
from skills.motion.singularity_guard import violations
from skills.nodes.cell import Cell
from skills.nodes.flips import StandFlip, flip_pick_tcp, flip_set_down_tcp
from skills.nodes.geometry import RestingGrid, resting_grid
from skills.nodes.steps import at_height
from world_model.robot.collision_scene import CubeSet
from world_model.robot.kinematics import solution_space
from world_model.state import GraspPlan

FLIP_APPROACH = 0.06  # m the set-down is approached from straight above
STAND_CLEAR_HEIGHT = 0.10  # m above the stand's top the TCP ends after a flip
RETRACT_MARGIN = 0.015  # m the fingertips clear the piece's far face after the retract
LIFT_CLEARANCE = 0.08  # m the carried piece's lowest point keeps above the table pieces while tilting
TILT_ABOVE_ASSEMBLY = 0.015  # m the carried piece keeps above the assembly's cubes while tilting over it
TILT_BESIDE_ASSEMBLY = 0.006  # m it keeps beside them, where the tilt dips past the assembly's side
# m the open gripper keeps from the other resting pieces on its way down to a pick: their estimates are 1-2 mm
# off, and housings that passed at no margin touched a neighbour by 0.2-0.3 mm (cube seeds 60005, 60024).
PICK_PIECE_MARGIN = 0.002
# m the carried piece keeps from the resting pieces while tilting and lowering onto the stand: seed 81229's tilt
# passed B's top at under 1 mm in the check (held cubes modelled axis-true, a fast joint move) and knocked it 6 cm.
TILT_PIECE_MARGIN = 0.004
TILT_RAISES = (0.0, 0.04, 0.08)  # m: higher lifts tried when the tilt over the assembly is not clear
JOINT_SAMPLES = 24
_CUBE = 0.025  # m: only for the grid's yaw, which does not depend on it


@dataclass(frozen=True)
class FlipScene:
    """What a move must not touch: the other resting pieces (cube centres) and the assembly's cubes (m)."""

    table_pieces: dict[str, np.ndarray]
    assembly_cubes: np.ndarray
    table_z: float = 0.0  # m: the table's measured height


def _guard_ok(cell: Cell, qs: np.ndarray) -> bool:
    return not cell.guard or not violations(np.atleast_2d(qs), cell.kin().limits)


def _joint_path(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    return qa + np.linspace(0.0, 1.0, JOINT_SAMPLES)[:, None] * (qb - qa)


def pick_is_clear(cell: Cell, pick: np.ndarray, q_above: np.ndarray, half_open: float,
                  scene_contents: FlipScene, piece_margin: float = PICK_PIECE_MARGIN) -> bool:
    """Whether the open gripper at the pick (reached straight down from `q_above`) touches nothing: the
    stand, the other pieces (grown by `piece_margin`), the assembly (the piece itself is not an obstacle)."""
    kin, scene = cell.kin(), cell.collision_scene()
    solutions = kin.ik(pick, reference_q=q_above, branches=(solution_space(q_above),))
    if not solutions:
        return False
    q = min((s.q for s in solutions), key=lambda q: float(np.max(np.abs(q - q_above))))
    set_scene(scene, cell.layout, scene_contents, piece_margin=piece_margin)
    scene.set_held(None)
    return not scene.in_collision(q, half_open)


def set_scene(scene, layout, contents: FlipScene, extra: dict | None = None, piece_margin: float = 0.0) -> None:
    """Put into the collision scene: obstacles on the table as measured (the table, stand and fixture at its
    height), the resting pieces grown by `piece_margin` a side, the `extra` cubes as given, and the assembly."""
    scene.layout = replace(layout, table_height=contents.table_z)
    pieces = {k: CubeSet(v, _grid_rotation(v)) for k, v in contents.table_pieces.items()}
    scene.set_cell_contents(pieces, list(contents.assembly_cubes), piece_margin, extra)


def _grid_rotation(centres: np.ndarray) -> np.ndarray:
    """The yaw of a resting piece's cube grid as a rotation (its cubes are turned with it)."""
    yaw = resting_grid(centres, _CUBE, 0.0).yaw
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _above_assembly(contents: FlipScene) -> dict[str, CubeSet]:
    """A layer of cubes TILT_ABOVE_ASSEMBLY over the assembly's and copies TILT_BESIDE_ASSEMBLY to each side, for
    the tilting move: its joint path dips ~5 cm below its ends, and a piece that grazed a placed piece's top edge
    in the check (held cubes are modelled a little small) knocked it out in the simulator (cube seeds 40005,
    40177); one that passed beside the assembly's corner below its top hit Z's side (seed 60027)."""
    if not len(contents.assembly_cubes):
        return {}
    cubes = np.asarray(contents.assembly_cubes)
    keep_out = {"above_assembly": CubeSet(cubes + [0.0, 0.0, TILT_ABOVE_ASSEMBLY])}
    for name, shift in (("x+", (1, 0)), ("x-", (-1, 0)), ("y+", (0, 1)), ("y-", (0, -1))):
        keep_out[f"beside_assembly_{name}"] = CubeSet(cubes + TILT_BESIDE_ASSEMBLY * np.array([*shift, 0.0]))
    return keep_out


def plan_flip(cell: Cell, grid: RestingGrid, flip: StandFlip, centres: np.ndarray, q_now: np.ndarray,
              scene_contents: FlipScene, letter: str, table_z: float, flips_left: int) -> tuple[GraspPlan | None, str]:
    """A GraspPlan (kind 'flip') for one flip of the piece with cube centres `centres`, or (None, symptom); the lift is
    raised by TILT_RAISES while only a collision stops it."""
    motion = cell.motion
    pick = flip_pick_tcp(grid, flip)
    support_z = float(grid.origin[2]) - grid.cube_size / 2
    # High enough that the piece, turned anywhere about the TCP, passes over every resting piece.
    reach = float(np.max(np.linalg.norm(centres - pick[:3, 3], axis=1))) + grid.cube_size
    lowest = max(support_z + motion.transport_height, table_z + 0.075 + reach + 0.01, pick[2, 3] + 0.04)
    code = "no_ik"
    for extra in TILT_RAISES:
        plan, code = _plan_flip_from(cell, grid, flip, centres, q_now, scene_contents, letter, table_z, flips_left,
                                     pick, support_z, lowest + extra)
        if plan is not None:
            return plan, ""
        if code != "collision":
            break  # only a collision (the tilt over the assembly) can clear higher up
    return None, code


def _plan_flip_from(cell: Cell, grid: RestingGrid, flip: StandFlip, centres: np.ndarray, q_now: np.ndarray,
                    scene_contents: FlipScene, letter: str, table_z: float, flips_left: int, pick: np.ndarray,
                    support_z: float, clear_z: float) -> tuple[GraspPlan | None, str]:
    """plan_flip from the pick TCP `pick` of a piece resting at `support_z`, its approach and lift at `clear_z`."""
    kin, layout, motion = cell.kin(), cell.layout, cell.motion
    stand = layout.regrasp_stand
    scene = cell.collision_scene()
    held_in_tcp = (centres - pick[:3, 3]) @ pick[:3, :3]
    half_open = min(flip.run.width / 2 + motion.finger_clearance, 0.055)
    half_closed = flip.run.width / 2
    code = "no_ik"
    above_pick = at_height(pick, clear_z)
    pick_solutions = [s.q for s in kin.iter_ik(above_pick, reference_q=q_now)]
    for q_pick in pick_solutions[:2]:
        if not _guard_ok(cell, q_pick[None]):
            code = "singular"
            continue
        down = straight_line(kin, q_pick, pick)
        if not down.ok or not _guard_ok(cell, down.joints):
            continue
        if not pick_is_clear(cell, pick, q_pick, half_open, scene_contents):
            code = "collision"
            continue
        for k in range(4):
            set_down = flip_set_down_tcp(flip, stand, table_z, k * math.pi / 2)
            release = set_down.copy()
            release[2, 3] += motion.release_clearance
            pre = release.copy()
            pre[2, 3] += FLIP_APPROACH
            moved = set_down @ np.linalg.inv(pick)
            landed = centres @ moved[:3, :3].T + moved[:3, 3]
            axis = set_down[:3, 2]
            behind = float(np.max(-(landed - set_down[:3, 3]) @ axis)) + grid.cube_size / 2
            retract = release.copy()
            retract[:3, 3] -= axis * (behind + 0.010 + RETRACT_MARGIN)
            up = at_height(retract, stand.top_z(table_z) + STAND_CLEAR_HEIGHT)
            for sol in kin.iter_ik(pre, reference_q=q_pick):
                q_pre = sol.q
                transport = _joint_path(q_pick, q_pre)
                # The whole tilting move, as RegraspIfSingular checks every transport.
                if not _guard_ok(cell, transport) or not cell.kin().limits.within_soft(q_pre):
                    code = "singular"
                    continue
                lower = straight_line(kin, q_pre, release)
                if not lower.ok or not _guard_ok(cell, lower.joints):
                    continue
                back = straight_line(kin, lower.joints[-1], retract)
                if not back.ok or not _guard_ok(cell, back.joints):
                    continue
                rise = straight_line(kin, back.joints[-1], up)
                if not rise.ok or not _guard_ok(cell, rise.joints):
                    continue
                set_scene(scene, layout, scene_contents, _above_assembly(scene_contents), TILT_PIECE_MARGIN)
                scene.set_held(held_in_tcp)
                # The lift is straight up from where the piece rests (it touches its support there).
                carried = np.vstack([transport, lower.joints[1:]])
                if not scene.check_joint_path(carried, half_closed).free:
                    code = "collision"
                    continue
                set_scene(scene, layout, scene_contents, {"flipped": CubeSet(landed)})
                scene.set_held(None)
                if not scene.check_joint_path(np.vstack([back.joints, rise.joints[1:]]), half_open).free:
                    code = "collision"
                    continue
                plan = GraspPlan(letter, pick, release, flip.run.width, q_pick, q_pre, regrasps=1,
                                 note=f"flip {'+' if flip.sign > 0 else '-'}90 deg about the closing axis onto the stand",
                                 kind="flip", pick_clear_z=clear_z, retract_tcps=(retract, up),
                                 result_centres=landed, support_z=support_z, flips_left=flips_left)
                return plan, ""
    return None, code
