"""Runtime monitors for an executing motion: software joint limits, the Cartesian workspace box and speed
limits. A violation stops the motion and reports what, where and by how much."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.robot.joint_limits import DEFAULT_LIMITS, JointLimits


@dataclass(frozen=True, slots=True)
class MonitorViolation:
    """Why the monitor stopped the motion: the kind ('joint_limit', 'workspace', 'speed'), and the details."""

    kind: str
    message: str


@dataclass(frozen=True, slots=True)
class MonitorVerdict:
    """`stop` is True when a violation was seen; `violations` says which (first one first)."""

    stop: bool
    violations: tuple[MonitorViolation, ...]


@dataclass(frozen=True, slots=True)
class MotionMonitor:
    """Checks one sample of the robot state against the limits; stateless, so it can be used from any tick."""

    limits: JointLimits = DEFAULT_LIMITS
    layout: CellLayout = DEFAULT_LAYOUT
    speed_tolerance: float = 1.05  # measured velocities may exceed the limit by 5 % (filtering noise)
    tcp_speed_max: float = 1.0  # m/s, cobot speed for the cell

    def check(self, q, qd=None, tcp_position=None, tcp_speed: float | None = None) -> MonitorVerdict:
        """Joint positions (rad), optional joint velocities (rad/s), TCP position (m) and speed (m/s)."""
        q = np.asarray(q, dtype=float)
        found: list[MonitorViolation] = []
        lo, hi = self.limits.soft_lower, self.limits.soft_upper
        for i in np.nonzero((q < lo - 1e-9) | (q > hi + 1e-9))[0]:
            bound = lo[i] if q[i] < lo[i] else hi[i]
            found.append(MonitorViolation("joint_limit", f"J{i + 1} at {math.degrees(q[i]):.2f} deg is past its "
                                                         f"software limit {math.degrees(bound):.1f} deg"))
        if qd is not None:
            qd = np.asarray(qd, dtype=float)
            vmax = np.asarray(self.limits.velocity) * self.speed_tolerance
            for i in np.nonzero(np.abs(qd) > vmax)[0]:
                found.append(MonitorViolation("speed", f"J{i + 1} at {math.degrees(abs(qd[i])):.1f} deg/s exceeds "
                                                       f"{math.degrees(self.limits.velocity[i]):.0f} deg/s"))
        if tcp_position is not None:
            p = np.asarray(tcp_position, dtype=float)
            low, high = np.asarray(self.layout.workspace_min), np.asarray(self.layout.workspace_max)
            if np.any(p < low) or np.any(p > high):
                mm = ", ".join(f"{1000 * v:.0f}" for v in p)
                found.append(MonitorViolation("workspace", f"TCP at ({mm}) mm is outside the workspace box "
                                                           f"{tuple(1000 * low)}..{tuple(1000 * high)} mm"))
        if tcp_speed is not None and tcp_speed > self.tcp_speed_max * self.speed_tolerance:
            found.append(MonitorViolation("speed", f"TCP at {tcp_speed:.2f} m/s exceeds {self.tcp_speed_max:.2f} m/s"))
        return MonitorVerdict(bool(found), tuple(found))

    def check_trajectory(self, positions, velocities, tcp_positions=None) -> MonitorVerdict:
        """Every sample of a trajectory; stops at the first violating sample."""
        for k, q in enumerate(positions):
            verdict = self.check(q, velocities[k], None if tcp_positions is None else tcp_positions[k])
            if verdict.stop:
                return MonitorVerdict(True, tuple(MonitorViolation(v.kind, f"sample {k}: {v.message}")
                                                  for v in verdict.violations))
        return MonitorVerdict(False, ())
