"""The simulation backend: one episode's cell with its arm, gripper, camera and clock, stepped by the runner.

`make_sim(seed)` builds a fresh, seeded episode. `SimBackend.step(dt)` advances physics and the SimClock
together; nothing moves between steps. `SimBackend.ground_truth()` is the only way to the true state: for
tests and evaluation, never for skills.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from drivers.clock import SimClock
from drivers.interfaces import CartesianSolver
from drivers.sim.arm import SimArm
from drivers.sim.camera import SimCamera, true_mounting
from drivers.sim.gripper import SimGripper
from drivers.sim.layouts import PiecePose, random_layout
from drivers.sim.m0609_model import JOINT_NAMES
from drivers.sim.randomization import DomainParams, nominal_domain, sample_domain
from drivers.sim.scene import FINGER_GEOMS, TCP_SITE, build_scene_xml
from drivers.sim.world import SimWorld
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.puzzle.pieces import PIECE_LETTERS

HOME_JOINTS = np.deg2rad([0.0, 0.0, 90.0, 0.0, 90.0, 0.0])  # Doosan "home": flange down above the table
SETTLE_TIME = 0.2  # s of physics before time zero, so the pieces rest on the table


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """The true state of the simulated cell (tests and evaluation only)."""

    time: float
    piece_poses: dict[str, np.ndarray]  # 4x4 piece frames (origin at the centre of reference cell 0)
    piece_speeds: dict[str, float]  # linear speed of each piece (m/s)
    held_pieces: tuple[str, ...]  # pieces touching both finger pads
    contacts: tuple[tuple[str, str], ...]  # body pairs in contact
    joint_positions: np.ndarray
    tcp_pose: np.ndarray
    gripper_width: float
    table_z: float
    camera_mounting: np.ndarray  # true optical frame in the flange frame
    domain: DomainParams


class SimBackend:
    """The simulated cell: `arm`, `gripper`, `camera`, `clock`; `step(dt)` is the runner's per-tick hook."""

    def __init__(self, seed: int, layout: CellLayout, domain: DomainParams, initial_poses: dict[str, PiecePose],
                 solver: CartesianSolver | None = None, initial_joints: np.ndarray = HOME_JOINTS) -> None:
        self.seed = seed
        self.layout = layout
        self.domain = domain
        self.world = SimWorld(build_scene_xml(layout, domain, initial_poses))
        w = self.world
        w.data.qpos[w.arm_qpos_adr] = initial_joints
        mujoco.mj_forward(w.model, w.data)
        self.arm = SimArm(w, solver)
        self.gripper = SimGripper(w)
        self.gripper.open()
        w.step(int(round(SETTLE_TIME / w.timestep)))
        w.data.time = 0.0
        self.clock = SimClock(0.0)
        self.camera = SimCamera(w, self.clock, domain, np.random.default_rng([seed, 1]))
        self._step_hooks: list[Callable[[float], None]] = []
        m = w.model
        self._piece_body = {k: m.body(f"piece_{k}").id for k in PIECE_LETTERS}
        self._piece_qadr = {k: m.joint(f"piece_{k}_free").qposadr[0] for k in PIECE_LETTERS}
        self._piece_dadr = {k: m.joint(f"piece_{k}_free").dofadr[0] for k in PIECE_LETTERS}
        self._pads = [m.geom(g).id for g in FINGER_GEOMS]

    @property
    def timestep(self) -> float:
        """Physics step (s)."""
        return self.world.timestep

    def step(self, dt: float) -> None:
        """Advance the clock by `dt` and physics by as many whole steps as keep it at or behind the clock."""
        target = self.clock.advance(dt)
        n = int(np.floor((target - self.world.time) / self.world.timestep + 1e-9))
        if n > 0:
            self.world.step(n)
        for hook in self._step_hooks:
            hook(target)

    def add_step_hook(self, hook: Callable[[float], None]) -> None:
        """Call `hook(now)` after every `step` (the fault injector polls its time triggers there)."""
        self._step_hooks.append(hook)

    def disturb_piece(self, letter: str, offset: tuple[float, float, float], yaw: float = 0.0) -> None:
        """Move a piece by `offset` (m) and turn it by `yaw` about the vertical (a knock; used by fault injection)."""
        adr = self._piece_qadr[letter]
        q = self.world.data.qpos
        q[adr:adr + 3] += np.asarray(offset, dtype=float)
        w, x, y, z = q[adr + 3:adr + 7]
        turned = Rotation.from_euler("z", yaw) * Rotation.from_quat([x, y, z, w])
        x, y, z, w = turned.as_quat()
        q[adr + 3:adr + 7] = (w, x, y, z)
        dadr = self._piece_dadr[letter]
        self.world.data.qvel[dadr:dadr + 6] = 0.0
        mujoco.mj_forward(self.world.model, self.world.data)

    def ground_truth(self) -> GroundTruth:
        """The true state now. For tests and evaluation only: skills must never call this."""
        w = self.world
        w.refresh_kinematics()
        m, d = w.model, w.data
        poses, speeds = {}, {}
        for k, body in self._piece_body.items():
            pose = np.eye(4)
            pose[:3, :3] = d.xmat[body].reshape(3, 3)
            pose[:3, 3] = d.xpos[body]
            poses[k] = pose
            dadr = self._piece_dadr[k]
            speeds[k] = float(np.linalg.norm(d.qvel[dadr:dadr + 3]))
        pairs = set()
        touching: dict[int, set[str]] = {g: set() for g in self._pads}
        body_to_piece = {b: k for k, b in self._piece_body.items()}
        for c in d.contact[: d.ncon]:
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            pairs.add(tuple(sorted((m.body(b1).name, m.body(b2).name))))
            for pad, other in ((c.geom1, b2), (c.geom2, b1)):
                if pad in touching and other in body_to_piece:
                    touching[pad].add(body_to_piece[other])
        held = tuple(sorted(set.intersection(*touching.values())))
        return GroundTruth(
            time=w.time,
            piece_poses=poses,
            piece_speeds=speeds,
            held_pieces=held,
            contacts=tuple(sorted(pairs)),
            joint_positions=w.arm_q(),
            tcp_pose=w.site_pose(TCP_SITE),
            gripper_width=self.gripper.width(),
            table_z=self.layout.table_height + self.domain.table_offset,
            camera_mounting=true_mounting(self.domain),
            domain=self.domain,
        )

    def close(self) -> None:
        """Release the renderer."""
        self.camera.close()


def make_sim(seed: int = 0, randomize: bool = True, layout: CellLayout = DEFAULT_LAYOUT,
             cartesian_solver: CartesianSolver | None = None,
             initial_joints: np.ndarray = HOME_JOINTS) -> SimBackend:
    """A fresh seeded episode: domain parameters (randomised or nominal) and a random stable piece layout."""
    rng = np.random.default_rng(seed)
    domain = sample_domain(rng, layout.cube_size) if randomize else nominal_domain(layout.cube_size)
    table_z = layout.table_height + domain.table_offset
    sizes = {k: p.cube_size for k, p in domain.pieces.items()}
    poses = random_layout(rng, layout.staging, sizes, table_z)
    return SimBackend(seed, layout, domain, poses, cartesian_solver, np.asarray(initial_joints, dtype=float))


__all__ = ["GroundTruth", "SimBackend", "make_sim", "HOME_JOINTS", "JOINT_NAMES"]
