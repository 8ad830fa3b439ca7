"""The Cartesian solver `move_line` uses by default: the world model's M0609 kinematics (placo), polishing
the previous waypoint's joints toward the next TCP pose, so a line stays on one IK branch."""

from __future__ import annotations

import numpy as np

POSITION_TOLERANCE = 1e-5  # m
ROTATION_TOLERANCE = 1e-4  # rad


class KinematicsLineSolver:
    """Callable (TCP pose, seed q) -> q or None, backed by `world_model.robot.kinematics.M0609Kinematics`."""

    def __init__(self) -> None:
        from world_model.robot.kinematics import M0609Kinematics  # placo loads in ~0.5 s: only when used

        self._kinematics = M0609Kinematics()

    def __call__(self, target: np.ndarray, seed: np.ndarray) -> np.ndarray | None:
        """Joint positions reaching `target` near `seed`, or None when the refinement does not converge."""
        q, pos_err, rot_err = self._kinematics.refine(np.asarray(target, dtype=float), np.asarray(seed, dtype=float),
                                                      iterations=60, tol=1e-9)
        if pos_err > POSITION_TOLERANCE or rot_err > ROTATION_TOLERANCE:
            return None
        return q
