"""Time-parameterised joint trajectories within velocity and acceleration limits, with jerk reported.

The path is a cubic spline through the joint waypoints (a straight line for two), traversed with the
minimum-jerk time scaling s(t) = 10 u^3 - 15 u^4 + 6 u^5 (u = t / T): smooth velocity and acceleration, zero
at both ends. T is the shortest duration for which the peak of every joint's velocity and acceleration stays
within its limit (peaks 1.875 / T and 5.774 / T^2 times the path's largest derivative), so it is not
time-optimal, but it is smooth and provably inside the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from world_model.robot.joint_limits import DEFAULT_LIMITS, JointLimits

_PEAK_VEL = 1.875  # max of ds/du for the quintic
_PEAK_ACC = 10.0 / math.sqrt(3.0)  # max of |d2s/du2|
_PEAK_JERK = 60.0  # max of |d3s/du3|


@dataclass(frozen=True, slots=True)
class JointTrajectory:
    """Sampled joint trajectory: times (s), positions (rad), velocities, accelerations, and its peaks."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    duration: float
    peak_jerk: float  # rad/s^3, largest over joints
    velocity_ratio: float  # largest |qd| / limit over joints and samples
    acceleration_ratio: float

    @property
    def waypoints(self) -> np.ndarray:
        """The sampled positions, one row per time."""
        return self.positions

    def path_length(self) -> float:
        """Joint-space length of the path (rad, Euclidean over joints)."""
        return float(np.sum(np.linalg.norm(np.diff(self.positions, axis=0), axis=1)))


def _path(waypoints: np.ndarray):
    if len(waypoints) == 2:
        delta = waypoints[1] - waypoints[0]
        return (lambda s: waypoints[0] + np.outer(s, delta), lambda s: np.tile(delta, (len(s), 1)),
                lambda s: np.zeros((len(s), waypoints.shape[1])), np.abs(delta), np.zeros_like(delta))
    knots = np.linspace(0.0, 1.0, len(waypoints))
    spline = CubicSpline(knots, waypoints, axis=0, bc_type="natural")

    def d1(s: np.ndarray) -> np.ndarray:
        return spline(s, 1)

    def d2(s: np.ndarray) -> np.ndarray:
        return spline(s, 2)

    dense = np.linspace(0.0, 1.0, 8 * len(waypoints))
    return spline, d1, d2, np.abs(d1(dense)).max(axis=0), np.abs(d2(dense)).max(axis=0)


def time_parameterize(waypoints, limits: JointLimits = DEFAULT_LIMITS, speed_scale: float = 1.0,
                      dt: float = 0.008) -> JointTrajectory:
    """A smooth trajectory through the waypoints within `speed_scale` x the velocity/acceleration limits."""
    q = np.asarray(waypoints, dtype=float)
    if q.ndim != 2 or len(q) < 2:
        raise ValueError(f"need at least two joint waypoints, got shape {q.shape}")
    vmax = np.asarray(limits.velocity) * speed_scale
    amax = np.asarray(limits.acceleration) * speed_scale
    pos, d1, d2, d1_peak, d2_peak = _path(q)
    # q'(t) = q_s s', q''(t) = q_ss s'^2 + q_s s''. Bound both terms by their peaks.
    t_vel = float(np.max(_PEAK_VEL * d1_peak / vmax))
    t_acc = float(np.sqrt(np.max((_PEAK_ACC * d1_peak + _PEAK_VEL**2 * d2_peak) / amax)))
    duration = max(t_vel, t_acc, 1e-3)
    n = max(2, int(math.ceil(duration / dt)) + 1)
    times = np.linspace(0.0, duration, n)
    u = times / duration
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / duration
    sdd = (60 * u - 180 * u**2 + 120 * u**3) / duration**2
    qs, qd_s, qdd_s = pos(s), d1(s), d2(s)
    qd = qd_s * sd[:, None]
    qdd = qdd_s * (sd**2)[:, None] + qd_s * sdd[:, None]
    jerk = float(np.max(d1_peak) * _PEAK_JERK / duration**3 + np.max(d2_peak) * 3 * _PEAK_VEL * _PEAK_ACC / duration**3)
    return JointTrajectory(
        times=times, positions=qs, velocities=qd, accelerations=qdd, duration=duration, peak_jerk=jerk,
        velocity_ratio=float(np.max(np.abs(qd) / np.asarray(limits.velocity))),
        acceleration_ratio=float(np.max(np.abs(qdd) / np.asarray(limits.acceleration))),
    )
