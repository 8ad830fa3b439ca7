"""`soma train` refuses out-of-range numeric options with one clear line and exit code 2, before any work."""

from __future__ import annotations

import pytest

from trees.cli.main import main


@pytest.mark.parametrize(("option", "value", "expected"), [
    ("--demos", "-1", "--demos must be >= 0, got -1"),
    ("--batch-size", "0", "--batch-size must be >= 1, got 0"),
    ("--epsilon-start", "1.5", "--epsilon-start must be in [0, 1], got 1.5"),
    ("--buffer", "10", "--buffer must be >= 1000, got 10"),
    ("--promote-at", "0", "--promote-at must be in (0, 1], got 0.0"),
])
def test_out_of_range_options_are_refused(option, value, expected, tmp_path, capsys):
    assert main(["train", "--order", "agent", "--minutes", "1", option, value, "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == f"soma: {expected}"
    assert not any(tmp_path.iterdir())
