"""MuJoCo simulation backend: `make_sim(seed)` -> `SimBackend` with `arm`, `gripper`, `camera`, `clock`,
`step(dt)` and the tests-only `ground_truth()`. Set MUJOCO_GL=egl (or osmesa) for headless rendering."""

from drivers.sim.backend import HOME_JOINTS, GroundTruth, SimBackend, make_sim

__all__ = ["HOME_JOINTS", "GroundTruth", "SimBackend", "make_sim"]
