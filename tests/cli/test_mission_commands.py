"""`soma run/validate/draw/nodes`: exit codes, one-line errors without tracebacks, help, Ctrl-C."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from trees.cli.main import build_parser, main

DEMO = str(Path(__file__).resolve().parents[2] / "trees/missions/demo.yaml")


def test_run_demo_succeeds_and_prints_summary(capsys):
    assert main(["run", DEMO, "--print", "quiet"]) == 0
    out = capsys.readouterr().out
    assert "demo: SUCCESS (finished) after 45 ticks, 2.20 s clock time" in out


def test_run_with_substitution_fails_and_names_the_failed_leaf(tmp_path, capsys):
    rules = tmp_path / "rules.yaml"
    rules.write_text("- name: verify\n  scripted: [FAILURE]\n")
    assert main(["run", DEMO, "--print", "changes", "--substitute", str(rules)]) == 1
    out = capsys.readouterr().out
    assert "demo/Delay/verify  RUNNING -> FAILURE" in out or "demo/Delay/verify  IDLE -> FAILURE" in out
    assert "failed leaves: demo/Delay/verify (Scripted)" in out


def test_run_max_ticks_stops_and_exits_1(capsys):
    assert main(["run", DEMO, "--print", "quiet", "--max-ticks", "3"]) == 1
    assert "RUNNING (max_ticks) after 3 ticks" in capsys.readouterr().out


def bad_mission(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("tree:\n  Sequence:\n    children:\n      - Retry: {num_attempts: many, child: AlwaysSuccess}\n")
    return path


@pytest.mark.parametrize("command", ["run", "validate", "draw"])
def test_bad_mission_is_one_line_exit_2(tmp_path, capsys, command):
    path = bad_mission(tmp_path)
    assert main([command, str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"soma {command}: error: {path}:4:31: Retry: parameter 'num_attempts' has the wrong type "
        "(found str 'many'; expected int)"
    )


def test_validate_reports_each_file(tmp_path, capsys):
    assert main(["validate", DEMO, str(bad_mission(tmp_path))]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith(f"ok: {DEMO}: mission 'demo', 19 nodes, 20 Hz, sim clock")
    assert captured.err.count("\n") == 1


def test_validate_bad_rules_file(tmp_path, capsys):
    rules = tmp_path / "r.yaml"
    rules.write_text("- name: [x\n")
    assert main(["validate", DEMO, "--substitute", str(rules)]) == 2
    assert f"{rules}:2:1: YAML syntax error" in capsys.readouterr().err


def test_draw_text_and_dot(tmp_path, capsys):
    assert main(["draw", DEMO, "--ascii"]) == 0
    text = capsys.readouterr().out
    assert text.splitlines()[0] == "- demo (Sequence)" and text.isascii()
    out = tmp_path / "tree.dot"
    assert main(["draw", DEMO, "-o", str(out)]) == 0
    dot = out.read_text()
    assert dot.startswith('digraph "demo"') and dot.count(" -> ") == 18


def test_draw_svg_without_graphviz_writes_dot(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main(["draw", DEMO, "-o", str(tmp_path / "tree.svg")]) == 0
    assert (tmp_path / "tree.dot").exists() and not (tmp_path / "tree.svg").exists()
    assert "graphviz 'dot' is not on PATH" in capsys.readouterr().out


@pytest.mark.skipif(shutil.which("dot") is None, reason="graphviz is not installed")
def test_draw_svg_with_graphviz(tmp_path):
    out = tmp_path / "tree.svg"
    assert main(["draw", DEMO, "-o", str(out)]) == 0
    assert "<svg" in out.read_text()


def test_draw_unknown_format(tmp_path, capsys):
    assert main(["draw", DEMO, "-o", str(tmp_path / "tree.jpg")]) == 2
    assert "unknown output format '.jpg'" in capsys.readouterr().err


def test_nodes_lists_and_describes(capsys):
    assert main(["nodes"]) == 0
    assert "Retry" in capsys.readouterr().out
    assert main(["nodes", "Delay"]) == 0
    assert "param seconds: float [s], required" in capsys.readouterr().out
    assert main(["nodes", "Dealy"]) == 2
    assert "did you mean Delay" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["run", "validate", "draw", "nodes"])
def test_every_command_has_help(capsys, command):
    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert len(capsys.readouterr().out) > 200


def test_top_level_help_lists_commands():
    help_text = build_parser().format_help()
    for command in ("run", "validate", "draw", "nodes"):
        assert command in help_text


def test_ctrl_c_halts_and_exits_130(tmp_path):
    mission = tmp_path / "forever.yaml"
    mission.write_text("clock: wall\nrate_hz: 50\ntree: {Sequence: {children: [{Scripted: {name: work, statuses: [RUNNING]}}]}}\n")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "trees.cli.main", "run", str(mission), "--print", "changes"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        # Ctrl-C's default handling even when the runner was started with SIGINT ignored (a background job).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    first = proc.stdout.readline()  # the first status change: the tree is ticking
    assert "IDLE -> RUNNING" in first
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=20)
    assert proc.returncode == 130
    assert "Traceback" not in err
    assert "interrupted; the tree was halted cleanly" in err
    assert "forever/work  RUNNING -> IDLE" in out or "Sequence/work  RUNNING -> IDLE" in out
    assert "RUNNING (interrupted)" in out


class FakeReport:
    def __init__(self, success, stopped_by):
        self.success, self.stopped_by = success, stopped_by

    def summary(self):
        return f"wired: {'SUCCESS' if self.success else 'FAILURE'} ({self.stopped_by})"


class FakeWiring:
    """Stands in for trees.wiring: missions with a driver: section are run by it."""

    def __init__(self, report):
        self.report = report
        self.calls = []

    def is_wired_mission(self, path):
        return "driver" in Path(path).read_text()

    def run_mission_file(self, path, **kw):
        self.calls.append((path, kw))
        return self.report


@pytest.mark.parametrize(("success", "stopped_by", "code"), [(True, "finished", 0), (False, "finished", 1),
                                                             (False, "interrupted", 130)])
def test_missions_with_a_driver_section_go_to_the_wiring(tmp_path, capsys, monkeypatch, success, stopped_by, code):
    fake = FakeWiring(FakeReport(success, stopped_by))
    monkeypatch.setitem(sys.modules, "trees.wiring", fake)
    mission = tmp_path / "wired.yaml"
    mission.write_text("driver: {backend: sim}\ntree: AlwaysSuccess\n")
    assert main(["run", str(mission), "--seed", "4", "--max-ticks", "9", "--print", "quiet"]) == code
    assert fake.calls == [(str(mission), {"seed": 4, "progress": None, "max_ticks": 9, "timeout_s": None})]
    assert capsys.readouterr().out.startswith("wired:")
    assert main(["run", DEMO, "--print", "quiet"]) == 0  # a bare tree still runs here
    assert len(fake.calls) == 1


def test_seed_needs_a_wired_mission(capsys):
    assert main(["run", DEMO, "--seed", "1"]) == 2
    assert "--seed applies to missions with a 'driver:' section" in capsys.readouterr().err


def test_registering_the_commands_imports_nothing_heavy():
    code = ("import argparse, sys, trees.cli.mission_commands as m; "
            "m.register(argparse.ArgumentParser().add_subparsers()); "
            "print(sorted(n for n in sys.modules if n.startswith(('trees.engine', 'trees.mission', 'yaml', 'skills'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
