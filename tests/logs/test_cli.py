"""`soma logs ...` end to end: outputs, files written, and one-line errors with exit code 2."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import pytest
from mcap_ros2.writer import Writer as Ros2Writer

from trees.cli.main import main


def _soma(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["logs", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _foreign_log(path: Path) -> Path:
    """A ROS 2 MCAP written by another tool (plain mcap-ros2-support, no soma metadata)."""
    with open(path, "wb") as f:
        writer = Ros2Writer(f)
        schema = writer.register_msgdef("std_msgs/msg/String", "string data")
        for i in range(3):
            writer.write_message("/chatter", schema, {"data": f"hi {i}"}, log_time=i * 1_000_000_000)
        writer.finish()
    return path


def test_info_timeline_tree_world(sample_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _soma(capsys, "info", str(sample_log))
    assert code == 0 and "outcome   success" in out and "/soma/tree/status" in out
    code, out, _ = _soma(capsys, "timeline", str(sample_log), "--node", "piece_V", "--from", "0", "--to", "5")
    lines = out.strip().splitlines()
    assert code == 0 and lines and all("piece_V" in ln for ln in lines)
    assert all(0.0 <= float(ln.split()[0]) <= 5.0 for ln in lines)
    code, out, _ = _soma(capsys, "tree", str(sample_log), "--at", "0.5")
    assert code == 0 and out.startswith("t = 0.500 s") and "▶ perceive (Perceive)" in out
    code, out, _ = _soma(capsys, "world", str(sample_log), "--at", "25")
    assert code == 0 and "z=0" in out and "piece state" in out


def test_failures_plot_report(sample_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _soma(capsys, "failures", str(sample_log))
    assert code == 0 and re.search(r"grasp\s+slip\s+1", out)
    code, out, _ = _soma(capsys, "plot", str(sample_log), "-o", str(tmp_path / "plots"))
    pngs = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert code == 0 and pngs == ["joint_positions.png", "placements.png", "skills_gantt.png"]
    assert all((tmp_path / "plots" / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    report = tmp_path / "report.html"
    code, out, _ = _soma(capsys, "report", str(sample_log), "-o", str(report))
    html = report.read_text()
    assert code == 0 and "<h1>Run report: sample_assembly</h1>" in html
    images = re.findall(r"src='data:image/png;base64,([^']+)'", html)
    assert len(images) == 3 and all(base64.b64decode(i)[:4] == b"\x89PNG" for i in images)
    assert "src='http" not in html and "<script" not in html  # self-contained


def test_recover_command(tmp_path: Path, sample_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cut = tmp_path / "cut.mcap"
    data = sample_log.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    code, _, err = _soma(capsys, "info", str(cut))
    assert code == 2 and "truncated" in err and "soma logs recover" in err and len(err.strip().splitlines()) == 1
    code, out, _ = _soma(capsys, "recover", str(cut), "-o", str(tmp_path / "ok.mcap"))
    assert code == 0 and out.startswith("recovered ")
    code, out, _ = _soma(capsys, "info", str(tmp_path / "ok.mcap"))
    assert code == 0 and "outcome   unfinished" in out and f"recovered from {cut}" in out


def test_clear_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _soma(capsys, "info", str(tmp_path / "missing.mcap"))
    assert code == 2 and "missing.mcap: no such file" in err
    text = tmp_path / "notes.mcap"
    text.write_text("just text\n")
    code, _, err = _soma(capsys, "tree", str(text), "--at", "1")
    assert code == 2 and "not an MCAP file" in err and "Traceback" not in err
    foreign = _foreign_log(tmp_path / "other.mcap")
    code, out, _ = _soma(capsys, "info", str(foreign))
    assert code == 0 and "not a Soma BT run log" in out and "/chatter" in out and "std_msgs/msg/String" in out
    code, _, err = _soma(capsys, "timeline", str(foreign))
    assert code == 2 and "not a Soma BT run log" in err and "/chatter (std_msgs/msg/String)" in err
    code, _, err = _soma(capsys, "plot", str(text), "-o", str(tmp_path / "p"))
    assert code == 2


def test_bad_options_exit_2(sample_log: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["logs", "tree", str(sample_log), "--at", "soon"])
    assert exc.value.code == 2
    assert "expected seconds since the run started" in capsys.readouterr().err
    code, _, err = _soma(capsys, "timeline", str(sample_log), "--from", "5", "--to", "1")
    assert code == 2 and "--from 5.0 is after --to 1.0" in err
    code, _, err = _soma(capsys, "timeline", str(sample_log), "--node", "perceeve")
    assert code == 2 and "did you mean perceive" in err


def test_help_of_every_subcommand(capsys: pytest.CaptureFixture[str]) -> None:
    for sub in ("info", "timeline", "tree", "world", "failures", "plot", "report", "recover"):
        with pytest.raises(SystemExit) as exc:
            main(["logs", sub, "--help"])
        assert exc.value.code == 0
        assert "usage: soma logs " + sub in capsys.readouterr().out
