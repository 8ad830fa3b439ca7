"""Fault injection for any driver backend: a FaultPlan (from a mission's `faults:` list or code), a
FaultInjector that fires it and reports FaultEvents to observers, and wrappers for Arm, Gripper, Camera and
perception detections. `inject(backend, plan)` wraps a whole backend at once; `install(backend, section, record)`
also puts the wrapped drivers on the backend (so drivers taken from it afterwards carry the faults)."""

from __future__ import annotations

from collections.abc import Callable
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
from world_model.failures import FaultEvent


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


@dataclass(frozen=True)
class CallbackObserver:
    """An observer that hands every FaultEvent to a function (e.g. a list's append)."""

    callback: Callable[[FaultEvent], Any]

    def on_fault(self, event: FaultEvent) -> None:
        """Forward the event."""
        self.callback(event)


def install(backend: Any, section: Any, record: Callable[[FaultEvent], Any] | None = None,
            source: str = "faults") -> FaultyDrivers:
    """Parse a mission's `faults:` section (or take a FaultPlan), wrap the backend's drivers, put the wrapped
    ones on the backend (`backend.arm`, `.gripper`, `.camera`) and report every fault to `record`.

    Hand the drivers to the skills after this call: references taken before it bypass the faults.
    """
    plan = section if isinstance(section, FaultPlan) else FaultPlan.from_config(section, source)
    drivers = inject(backend, plan, seed=int(getattr(backend, "seed", 0)))
    if record is not None:
        drivers.injector.add_observer(CallbackObserver(record))
    backend.arm, backend.gripper, backend.camera = drivers.arm, drivers.gripper, drivers.camera
    return drivers


__all__ = [
    "EVENTS", "FAULT_KINDS", "ActiveFault", "CallbackObserver", "FaultInjector", "FaultObserver", "FaultPlan", "FaultPlanError",
    "FaultSpec", "FaultyArm", "FaultyCamera", "FaultyDrivers", "FaultyGripper", "Trigger", "filter_detections",
    "inject", "install", "parse_entry",
]
