"""Fixtures for the log tests: one scripted run written once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from logs.sample_run import write_sample_run

SAMPLE_SECONDS = 30.0


@pytest.fixture(scope="session")
def sample_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished log of the scripted assembly run (every channel used)."""
    return write_sample_run(tmp_path_factory.mktemp("logs") / "sample.mcap", SAMPLE_SECONDS)
