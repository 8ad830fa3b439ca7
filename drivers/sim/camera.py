"""The simulated wrist D435i: headless MuJoCo rendering of colour and aligned depth on request.

Nothing is rendered until `capture()` is called; the GL context is made on the first capture. Depth gets the
D435i's Gaussian noise (sigma 2 mm) and reads 0 outside its range; colour gets the episode's brightness.
`mounting()` returns the calibrated extrinsics, which carry the episode's calibration error.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from drivers.clock import Clock
from drivers.interfaces import Camera, CameraFrame
from drivers.sim.randomization import DomainParams
from drivers.sim.scene import CAMERA_NAME, camera_mount_rotation
from drivers.sim.world import SimWorld
from world_model.robot.tooling import D435I, CameraIntrinsics


def true_mounting(params: DomainParams) -> np.ndarray:
    """The camera optical frame in the flange frame as built in the scene (nominal mount + pose error)."""
    mount = np.eye(4)
    mount[:3, :3] = camera_mount_rotation().as_matrix()
    mount[:3, 3] = np.add(D435I.mount_offset, params.camera_offset)
    return mount


def calibrated_mounting(params: DomainParams) -> np.ndarray:
    """What hand-eye calibration reports: the true mount perturbed by the calibration error."""
    true = true_mounting(params)
    reported = np.eye(4)
    reported[:3, :3] = Rotation.from_rotvec(params.calib_rotvec).as_matrix() @ true[:3, :3]
    reported[:3, 3] = true[:3, 3] + np.asarray(params.calib_translation)
    return reported


class SimCamera(Camera):
    """RGB-D frames of the MuJoCo scene from the wrist camera, 640x480, stamped with the sim clock."""

    def __init__(self, world: SimWorld, clock: Clock, params: DomainParams, rng: np.random.Generator) -> None:
        self._world = world
        self._clock = clock
        self._params = params
        self._rng = rng
        self._renderer = None
        self._mounting = calibrated_mounting(params)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """The D435i colour intrinsics at 640x480."""
        return D435I.intrinsics

    def mounting(self) -> np.ndarray:
        """Calibrated optical frame in the flange frame (includes the episode's calibration error)."""
        return self._mounting.copy()

    def capture(self) -> CameraFrame:
        """Render colour and depth of the current state."""
        import mujoco

        intr = D435I.intrinsics
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self._world.model, intr.height, intr.width)
        renderer = self._renderer
        self._world.refresh_kinematics()
        renderer.update_scene(self._world.data, camera=CAMERA_NAME)
        rgb = renderer.render()
        renderer.enable_depth_rendering()
        depth = renderer.render()
        renderer.disable_depth_rendering()
        if self._params.brightness != 1.0:
            rgb = np.clip(rgb.astype(np.float32) * self._params.brightness, 0, 255).astype(np.uint8)
        depth = depth + self._params.depth_noise_sigma * self._rng.standard_normal(depth.shape, dtype=np.float32)
        depth[(depth < D435I.depth_min) | (depth > D435I.depth_max)] = 0.0
        return CameraFrame(rgb=rgb, depth=depth.astype(np.float32), stamp=self._clock.now())

    def close(self) -> None:
        """Free the GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
