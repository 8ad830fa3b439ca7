"""M0609 joint limits: physical range from the hardware, software margins, velocity and acceleration limits.

Numbers from shared/reference/m0609/facts.md (URDF + controller file); accelerations are the controller's
[150, 150, 180, 225, 225, 225] deg/s^2. Default software margins follow the paper: 5 deg on J2, J3, J5 and
10 deg on J1, J4, J6.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

JOINT_NAMES: tuple[str, ...] = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")


def _deg(values: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(float(np.deg2rad(v)) for v in values)


@dataclass(frozen=True, slots=True)
class JointLimits:
    """Per-joint position range (rad), software margins (rad), velocity (rad/s) and acceleration (rad/s^2)."""

    lower: tuple[float, ...] = _deg((-360.0, -360.0, -150.0, -360.0, -360.0, -360.0))
    upper: tuple[float, ...] = _deg((360.0, 360.0, 150.0, 360.0, 360.0, 360.0))
    margin: tuple[float, ...] = _deg((10.0, 5.0, 5.0, 10.0, 5.0, 10.0))
    velocity: tuple[float, ...] = _deg((150.0, 150.0, 180.0, 225.0, 225.0, 225.0))
    acceleration: tuple[float, ...] = _deg((150.0, 150.0, 180.0, 225.0, 225.0, 225.0))
    _soft: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo = np.asarray(self.lower) + np.asarray(self.margin)
        hi = np.asarray(self.upper) - np.asarray(self.margin)
        if np.any(lo >= hi):
            raise ValueError(f"software margins {self.margin} leave no range inside {self.lower}..{self.upper}")
        object.__setattr__(self, "_soft", (lo, hi))

    @property
    def soft_lower(self) -> np.ndarray:
        """Lower software limit per joint (physical lower + margin), rad."""
        return self._soft[0].copy()

    @property
    def soft_upper(self) -> np.ndarray:
        """Upper software limit per joint (physical upper - margin), rad."""
        return self._soft[1].copy()

    def within_soft(self, q: np.ndarray, tolerance: float = 1e-9) -> bool:
        """Whether every joint of q lies inside the software limits."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self._soft[0] - tolerance) and np.all(q <= self._soft[1] + tolerance))

    def distance_to_soft(self, q: np.ndarray) -> np.ndarray:
        """Per joint, the distance (rad) from q to the nearer software limit; negative when outside."""
        q = np.asarray(q, dtype=float)
        return np.minimum(q - self._soft[0], self._soft[1] - q)

    def with_margins_deg(self, margins: tuple[float, ...]) -> JointLimits:
        """A copy with other software margins, given in degrees per joint."""
        return JointLimits(self.lower, self.upper, _deg(margins), self.velocity, self.acceleration)


DEFAULT_LIMITS = JointLimits()
