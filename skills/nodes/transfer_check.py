"""The collision check of a whole top-down transfer, phase by phase as Place executes it: the approach (a joint
move to above the pick), the descent with open fingers, the lift and the transport with the piece in hand, the
lowering into the assembly, and the retract with open fingers beside the piece just placed.

PlanGrasp used to check only the open gripper at the pick; in session 3's trials the RG2 housing came down on a
placed piece beside the target column (seed 5013) and the arm stalled there ("did not settle"). Every phase now
goes through the fcl scene (skills' estimates of the other pieces, the assembly's cubes, table, fixture, stand).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.nodes.cell import Cell
from skills.nodes.flip_plan import PICK_PIECE_MARGIN, FlipScene, set_scene
from skills.nodes.steps import at_height, line_joints
from world_model.robot.collision_scene import CubeSet


@dataclass(frozen=True, slots=True)
class TransferCheck:
    """Whether a transfer is collision-free; otherwise the first phase that touches something, and what."""

    free: bool
    phase: str = ""
    contact: str = ""


@dataclass(frozen=True, slots=True)
class TransferMotion:
    """What Place will execute for one top-down transfer (SI, base frame)."""

    q_start: np.ndarray  # the arm now
    q_pick: np.ndarray  # above the pick
    pick: np.ndarray  # grasp TCP
    q_place: np.ndarray  # above the release
    release: np.ndarray  # release TCP (the seat plus the release clearance)
    half_open: float  # m, each finger from the TCP when open
    half_closed: float  # m, each finger from the TCP on the piece
    held_in_tcp: np.ndarray  # (n, 3) the piece's cube centres in the TCP frame at the grasp
    placed_centres: np.ndarray  # (n, 3) the piece's cube centres once released (base frame)
    retract_z: float  # m, the TCP height the retract ends at


def _joint_path(qa: np.ndarray, qb: np.ndarray, n: int = 24) -> np.ndarray:
    return qa + np.linspace(0.0, 1.0, n)[:, None] * (qb - qa)


def check_transfer(cell: Cell, motion: TransferMotion, contents: FlipScene) -> TransferCheck:
    """Every phase of the transfer against the scene; the piece itself is not in `contents`."""
    kin, scene = cell.kin(), cell.collision_scene()
    down, why = line_joints(kin, motion.q_pick, motion.pick)
    if down is None:
        return TransferCheck(False, "descend", f"no straight line ({why})")
    up, why = line_joints(kin, down[-1], at_height(motion.pick, float(kin.fk(motion.q_pick)[2, 3])))
    if up is None:
        return TransferCheck(False, "lift", f"no straight line ({why})")
    lower, why = line_joints(kin, motion.q_place, motion.release)
    if lower is None:
        return TransferCheck(False, "lower", f"no straight line ({why})")
    back, why = line_joints(kin, lower[-1], at_height(motion.release, motion.retract_z))
    if back is None:
        return TransferCheck(False, "retract", f"no straight line ({why})")
    set_scene(scene, cell.layout, contents, piece_margin=PICK_PIECE_MARGIN)
    scene.set_held(None)
    empty = (("approach", _joint_path(motion.q_start, motion.q_pick)), ("descend", down))
    for phase, path in empty:
        found = scene.check_joint_path(path, motion.half_open)
        if not found.free:
            return TransferCheck(False, phase, _contact_text(found))
    set_scene(scene, cell.layout, contents)
    scene.set_held(motion.held_in_tcp)
    carried = (("lift", up), ("transport", _joint_path(up[-1], motion.q_place)), ("lower", lower))
    for phase, path in carried:
        found = scene.check_joint_path(path, motion.half_closed)
        if not found.free:
            return TransferCheck(False, phase, _contact_text(found))
    set_scene(scene, cell.layout, contents, {"placed": CubeSet(motion.placed_centres)})
    scene.set_held(None)
    found = scene.check_joint_path(back, motion.half_open)
    if not found.free:
        return TransferCheck(False, "retract", _contact_text(found))
    return TransferCheck(True)


def _contact_text(found) -> str:
    c = found.contacts[0] if found.contacts else None
    return f"{c.part} touches {c.other}" if c is not None else "contact"
