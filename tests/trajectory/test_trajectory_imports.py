"""lerobot_ff.trajectory is pure numpy/scipy: it imports no LeRobot and, of the project, only itself and
the bottom layer ``lerobot_ff.contracts`` (what a pose is)."""

import ast
from pathlib import Path

import lerobot_ff.trajectory

ALLOWED_ROOTS = {"__future__", "dataclasses", "math", "typing", "numpy", "scipy"}


def test_trajectory_modules_import_only_numpy_scipy_and_themselves():
    package = Path(lerobot_ff.trajectory.__file__).parent
    modules = sorted(package.glob("*.py"))
    assert len(modules) >= 6
    for path in modules:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
            else:
                continue
            for name in names:
                assert name.split(".")[0] in ALLOWED_ROOTS or name.startswith(
                    ("lerobot_ff.trajectory", "lerobot_ff.contracts")
                ), f"{path.name} imports {name}"
