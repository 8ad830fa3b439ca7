"""The MuJoCo model and data of one episode, and the controller protocol the simulated drivers use.

Speed: the drivers' Python controllers are not called before every physics step. Each one is asked once per
span of steps for a `Command`: how many of the coming steps its commands stay as written, optionally with a
per-step schedule of actuator values (the arm's trajectory samples for those steps). Spans without a
schedule run in one `mj_step(m, d, nstep)` call. The commands, and so the trajectory of states, are exactly
those of calling every controller before every step: the step start times are accumulated as MuJoCo
accumulates `data.time`, and each schedule row is computed with the same arithmetic as a single sample.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from drivers.sim.m0609_model import JOINT_NAMES


@dataclass(frozen=True, slots=True)
class Command:
    """A controller's answer for the coming steps: its commands hold for `steps` (>= 1) physics steps; with
    `rows`, the world writes `ctrl[actuators] = rows[k]` before step k of them."""

    steps: int
    actuators: np.ndarray | slice | None = None
    rows: np.ndarray | None = None


# controller(step_start_times) -> Command; times[0] is now, times[k] the start of the k-th step from now.
Controller = Callable[[np.ndarray], Command]


class SimWorld:
    """Owns `mujoco.MjModel`/`MjData`; asks the registered controllers for their commands between steps."""

    def __init__(self, xml: str) -> None:
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self._controllers: list[Controller] = []
        self.arm_qpos_adr = np.array([self.model.joint(n).qposadr[0] for n in JOINT_NAMES])
        self.arm_dof_adr = np.array([self.model.joint(n).dofadr[0] for n in JOINT_NAMES])
        self._arm_qpos = index_or_slice(self.arm_qpos_adr)
        self._arm_dof = index_or_slice(self.arm_dof_adr)

    @property
    def timestep(self) -> float:
        """Physics step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    def add_controller(self, controller: Controller) -> None:
        """Ask `controller(times)` for its commands before every span of steps (see `Command`)."""
        self._controllers.append(controller)

    def step_times(self, n: int) -> np.ndarray:
        """Start times of the next `n` physics steps, accumulated exactly as MuJoCo advances `data.time`."""
        increments = np.full(n, self.model.opt.timestep)
        increments[0] = self.data.time
        return np.cumsum(increments)

    def step(self, n: int = 1) -> None:
        """Advance physics by `n` steps."""
        m, d = self.model, self.data
        left = n
        while left > 0:
            times = self.step_times(left)
            commands = [controller(times) for controller in self._controllers]
            span = min((c.steps for c in commands), default=left)
            tracks = [(c.actuators, c.rows) for c in commands if c.rows is not None]
            if tracks:
                ctrl = d.ctrl
                for k in range(span):
                    for actuators, rows in tracks:
                        ctrl[actuators] = rows[k]
                    mujoco.mj_step(m, d)
            else:
                mujoco.mj_step(m, d, span)
            left -= span

    def refresh_kinematics(self) -> None:
        """Recompute positions of bodies, sites and cameras from the current state (mj_step leaves them one step
        behind); touches only derived quantities, so it does not change the trajectory."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def arm_q(self) -> np.ndarray:
        """Arm joint positions (rad)."""
        return self.data.qpos[self._arm_qpos].copy()

    def arm_qd(self) -> np.ndarray:
        """Arm joint velocities (rad/s)."""
        return self.data.qvel[self._arm_dof].copy()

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


def index_or_slice(indices: np.ndarray) -> np.ndarray | slice:
    """A slice for consecutive indices (cheaper to index with than an index array), else the indices."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices
