"""Shared pytest configuration: headless MuJoCo rendering and hypothesis profiles sized for 2-core CI machines."""

import os

# Before any test module imports mujoco: its GL backend is chosen at import (`pytest tests/missions` alone aborted).
os.environ.setdefault("MUJOCO_GL", "egl")

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("thorough", max_examples=1000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
