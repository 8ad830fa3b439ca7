"""The MuJoCo model and data of one episode, and the per-step controller hooks the simulated drivers use."""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from drivers.sim.m0609_model import JOINT_NAMES


class SimWorld:
    """Owns `mujoco.MjModel`/`MjData`; runs every registered controller before each physics step."""

    def __init__(self, xml: str) -> None:
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._controllers: list[Callable[[float], None]] = []
        self.arm_qpos_adr = np.array([self.model.joint(n).qposadr[0] for n in JOINT_NAMES])
        self.arm_dof_adr = np.array([self.model.joint(n).dofadr[0] for n in JOINT_NAMES])

    @property
    def timestep(self) -> float:
        """Physics step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    def add_controller(self, controller: Callable[[float], None]) -> None:
        """Call `controller(time)` before every physics step (drivers write their actuator commands there)."""
        self._controllers.append(controller)

    def step(self, n: int = 1) -> None:
        """Advance physics by `n` steps."""
        for _ in range(n):
            for controller in self._controllers:
                controller(self.data.time)
            mujoco.mj_step(self.model, self.data)

    def refresh_kinematics(self) -> None:
        """Recompute positions of bodies, sites and cameras from the current state (mj_step leaves them one step
        behind); touches only derived quantities, so it does not change the trajectory."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def arm_q(self) -> np.ndarray:
        """Arm joint positions (rad)."""
        return self.data.qpos[self.arm_qpos_adr].copy()

    def arm_qd(self) -> np.ndarray:
        """Arm joint velocities (rad/s)."""
        return self.data.qvel[self.arm_dof_adr].copy()

    def site_pose(self, name: str) -> np.ndarray:
        """4x4 pose of a site in the world (base) frame, from the current state."""
        self.refresh_kinematics()
        site = self.data.site(name)
        pose = np.eye(4)
        pose[:3, :3] = site.xmat.reshape(3, 3)
        pose[:3, 3] = site.xpos
        return pose

    def body_pose(self, name: str) -> np.ndarray:
        """4x4 pose of a body in the world (base) frame, from the current state."""
        self.refresh_kinematics()
        body = self.data.body(name)
        pose = np.eye(4)
        pose[:3, :3] = body.xmat.reshape(3, 3)
        pose[:3, 3] = body.xpos
        return pose
