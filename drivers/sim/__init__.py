"""MuJoCo simulation backend: `make_sim(seed)` -> `SimBackend` with `arm`, `gripper`, `camera`, `clock`,
`step(dt)` and the tests-only `ground_truth()`. Set MUJOCO_GL=egl (or osmesa) for headless rendering."""

import os

# Headless by default: MuJoCo reads MUJOCO_GL when it is first imported (EGL; OSMesa also works).
os.environ.setdefault("MUJOCO_GL", "egl")

from drivers.sim.backend import HOME_JOINTS, GroundTruth, SimBackend, make_sim  # noqa: E402

__all__ = ["HOME_JOINTS", "GroundTruth", "SimBackend", "make_sim"]
