"""Fixtures for the log tests: one scripted run written once per session."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from logs.sample_run import write_sample_run
from logs.writer import open_run_log
from trees.engine.status import Status

SAMPLE_SECONDS = 30.0


@pytest.fixture(scope="session")
def sample_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished log of the scripted assembly run (every channel used)."""
    return write_sample_run(tmp_path_factory.mktemp("logs") / "sample.mcap", SAMPLE_SECONDS)


@pytest.fixture
def record_tree(tmp_path: Path) -> Callable:
    """`record_tree(name, tree, clock, dt=0.1)`: log a tree (a drivers.clock.SimClock drives it) as the run's
    observer, ticking it every dt until it stops running; returns the finished log's path."""

    def record(name: str, tree, clock, dt: float = 0.1) -> Path:
        path = tmp_path / f"{name}.mcap"
        with open_run_log(path, name, clock=clock) as log:
            log.log_tree(tree)
            tree.add_observer(log)
            while tree.tick() is Status.RUNNING:
                clock.advance(dt)
        return path

    return record
