"""Fault injection for any driver backend: a FaultPlan (from a mission's `faults:` list or code), a
FaultInjector that fires it and reports FaultEvents to observers, and wrappers for Arm, Gripper, Camera and
perception detections. `inject(backend, plan)` wraps a whole backend at once."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from drivers.clock import Clock
from drivers.faults.detections import filter_detections
from drivers.faults.injector import ActiveFault, FaultInjector, FaultObserver
from drivers.faults.plan import (
    EVENTS,
    FAULT_KINDS,
    FaultPlan,
    FaultPlanError,
    FaultSpec,
    Trigger,
    parse_entry,
)
from drivers.faults.wrappers import FaultyArm, FaultyCamera, FaultyGripper


@dataclass
class FaultyDrivers:
    """A backend's drivers behind fault wrappers, sharing one injector."""

    arm: FaultyArm
    gripper: FaultyGripper
    camera: FaultyCamera
    clock: Clock
    injector: FaultInjector

    def filter_detections(self, detections: list[Any]) -> list[Any]:
        """Apply the active perception faults to a list of detections."""
        return filter_detections(self.injector, detections)


def inject(backend: Any, plan: FaultPlan, seed: int = 0) -> FaultyDrivers:
    """Wrap a backend's arm, gripper and camera (anything with those attributes and a clock).

    A backend with `disturb_piece` (the simulator) can take knocked-piece faults; one with `add_step_hook`
    gets its time-triggered faults fired on every step even when no driver is called.
    """
    world = backend if hasattr(backend, "disturb_piece") else None
    injector = FaultInjector(plan, backend.clock, world=world, seed=seed)
    gripper = FaultyGripper(backend.gripper, injector)
    arm = FaultyArm(backend.arm, injector, gripper=backend.gripper)
    camera = FaultyCamera(backend.camera, injector)
    if hasattr(backend, "add_step_hook"):
        backend.add_step_hook(lambda _now: injector.poll())
    return FaultyDrivers(arm, gripper, camera, backend.clock, injector)


__all__ = [
    "EVENTS", "FAULT_KINDS", "ActiveFault", "FaultInjector", "FaultObserver", "FaultPlan", "FaultPlanError",
    "FaultSpec", "FaultyArm", "FaultyCamera", "FaultyDrivers", "FaultyGripper", "Trigger", "filter_detections",
    "inject", "parse_entry",
]
