"""drivers/ imports nothing but world_model from the project (DESIGN.md dependency direction)."""

import ast
from pathlib import Path

DRIVERS = Path(__file__).resolve().parents[2] / "drivers"
FORBIDDEN = ("trees", "skills", "logs", "learned_policy")


def test_drivers_never_import_trees_skills_logs_or_the_policy():
    offenders = []
    for path in DRIVERS.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in FORBIDDEN]
    assert offenders == []
    assert len(list(DRIVERS.rglob("*.py"))) > 10  # the scan saw the package
