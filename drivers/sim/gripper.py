"""The simulated RG2: two coupled fingers driven by a force-limited servo, squeezing with the paper's law.

Holding is pure contact and friction: nothing attaches the piece to the fingers, so a piece slips or falls
when the grip force or friction is too low. While gripping, a 100 Hz controller sets the finger force limit to
F = F_base + Kp (F_target - F_measured) (capped at 20 N), with F_measured the normal force on the left pad.
That law settles at (F_base + Kp F_target) / (1 + Kp), 8.3 N with the paper's numbers.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drivers.interfaces import Gripper, MotionStatus
from drivers.sim.scene import FINGER_GEOMS, FINGER_JOINTS, GRIP_ACTUATOR
from drivers.sim.world import Command, SimWorld
from world_model.robot.tooling import FORCE_LAW, RG2

CONTROL_PERIOD = 0.01  # s, the force law's rate
# m/s of both fingers together. Closing at the law's 12.5 N they move at ~170 mm/s; holding a piece, each 100 Hz
# force-law correction (~0.5 N against 150 N s/m of finger damping) moves them at up to ~7 mm/s, and the impact on
# the piece rebounds at up to ~40 mm/s. So the fingers count as stopped once slower than SETTLED_SPEED and as moving
# again only above MOVING_SPEED (a piece slipping out lets them close at full speed). A single 2 mm/s threshold
# (before session 3) read about 2 % of the ticks of a firm grip as "no object", and a trial's settle check failed.
SETTLED_SPEED = 0.02
MOVING_SPEED = 0.06
DETECT_MARGIN = 0.002  # m: a grip that stops this far short of its target width has an object
MIN_SETTLE_TIME = 0.05  # s after a command before the fingers can count as stopped


class SimGripper(Gripper):
    """RG2 in MuJoCo: `open`, `grip(width, force)` with the paper's force law, width, force, detection."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world
        m = world.model
        self._act = m.actuator(GRIP_ACTUATOR).id
        self._qadr = [m.joint(n).qposadr[0] for n in FINGER_JOINTS]
        self._dadr = [m.joint(n).dofadr[0] for n in FINGER_JOINTS]
        self._pad = m.geom(FINGER_GEOMS[0]).id
        self._target = RG2.stroke_max
        self._gripping = False
        self._law = FORCE_LAW
        self._limit = RG2.force_max
        self._written_limit = float("nan")  # the force limit last written into the model
        self._measured = 0.0
        self._commanded_at = world.time
        self._next_control = 0.0
        self._status = MotionStatus.IDLE
        self._settled = False  # the fingers' stop state, updated at the force law's rate (hysteresis above)
        world.add_controller(self._control)

    def open(self, width: float | None = None) -> None:
        """Open to `width` (fully when None) at the RG2's largest force."""
        self._target = float(np.clip(RG2.stroke_max if width is None else width, RG2.stroke_min, RG2.stroke_max))
        self._gripping = False
        self._limit = RG2.force_max
        self._start()

    def grip(self, width: float, force: float) -> None:
        """Close towards `width`; `force` is the law's target force, within the RG2's range and the 20 N cap."""
        self._target = float(np.clip(width, RG2.stroke_min, RG2.stroke_max))
        target = float(np.clip(force, RG2.force_min, self._law.f_max))
        self._law = dataclasses.replace(FORCE_LAW, f_target=target)
        self._gripping = True
        self._limit = self._law.command(0.0)
        self._start()

    def width(self) -> float:
        """Opening between the pads (m)."""
        q = self._world.data.qpos
        return float(q[self._qadr[0]] + q[self._qadr[1]])

    def force(self) -> float:
        """Measured normal force on the left pad (N)."""
        return self._measured

    def object_detected(self) -> bool:
        """A grip whose fingers stopped short of the target width, pressing on something."""
        return (self._gripping and self._stopped() and self.width() > self._target + DETECT_MARGIN
                and self._measured > 0.5 * RG2.force_min)

    def status(self) -> MotionStatus:
        """MOVING while the fingers travel, DONE once they stopped."""
        if self._status == MotionStatus.MOVING and self._stopped():
            self._status = MotionStatus.DONE
        return self._status

    def _start(self) -> None:
        self._commanded_at = self._world.time
        self._status = MotionStatus.MOVING
        self._settled = False

    def _finger_speed(self) -> float:
        qd = self._world.data.qvel
        return float(abs(qd[self._dadr[0]]) + abs(qd[self._dadr[1]]))

    def _stopped(self) -> bool:
        if self._world.time - self._commanded_at < MIN_SETTLE_TIME:
            return False
        # Between two force-law updates the state is last update's, unless the fingers are plainly moving now.
        speed = self._finger_speed()
        return speed < SETTLED_SPEED or (self._settled and speed <= MOVING_SPEED)

    def _pad_force(self) -> float:
        d = self._world.data
        n = d.ncon
        if n == 0:
            return 0.0
        geom1, geom2 = d.contact.geom1[:n], d.contact.geom2[:n]
        on_pad = (geom1 == self._pad) | (geom2 == self._pad)
        adr = d.contact.efc_address[:n][on_pad]
        adr = adr[adr >= 0]
        return float(d.efc_force[adr].sum()) if len(adr) else 0.0

    def _control(self, times: np.ndarray) -> Command:
        m, d = self._world.model, self._world.data
        now = times[0]
        # (A clock set back, as the backend does after settling the scene, restarts the law's schedule.)
        if now >= self._next_control - 1e-12 or now < self._next_control - CONTROL_PERIOD - 1e-12:
            self._next_control = float(now) + CONTROL_PERIOD
            self._measured = self._pad_force()
            self._settled = self._stopped()
            if self._gripping:
                self._limit = self._law.command(self._measured)
        if self._limit != self._written_limit:
            m.actuator_forcerange[self._act] = (-self._limit, self._limit)
            self._written_limit = self._limit
        d.ctrl[self._act] = self._target
        # The force law's next update ends the span in which these commands hold.
        due = int(np.searchsorted(times, self._next_control - 1e-12, side="left"))
        return Command(max(due, 1))
