"""Fixtures for the driver tests: fresh simulated cells and the benchmark's ground-truth pick harness."""

import importlib.util
import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

BENCHMARK = Path(__file__).resolve().parents[2] / "benchmarks" / "sim.py"


@pytest.fixture(scope="session")
def bench():
    """benchmarks/sim.py as a module (its pick-and-place harness and motion helpers)."""
    name = "soma_sim_benchmark"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, BENCHMARK)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


@pytest.fixture
def sim():
    """A nominal (unrandomised) cell, seed 3."""
    from drivers.sim import make_sim

    backend = make_sim(seed=3, randomize=False)
    yield backend
    backend.close()


def _run_until(backend, done, timeout: float, tick: float = 0.01) -> bool:
    end = backend.clock.now() + timeout
    while backend.clock.now() < end:
        backend.step(tick)
        if done():
            return True
    return False


@pytest.fixture
def run_until():
    """`run_until(backend, done, timeout)`: step until `done()` or `timeout` sim seconds; True if done."""
    return _run_until
