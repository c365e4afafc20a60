"""The layers run one way (docs/ARCHITECTURE.md): each package imports only the layers below it.

Read from the source (every import, also those inside functions), so an import that runs only on
some code path counts too.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

import lerobot_ff

PACKAGE = Path(lerobot_ff.__file__).parent
# What each layer may import of the project besides itself. Layers not listed (experiments,
# benchmarks, demo, cli, the package's __init__) sit on top and may import anything.
ALLOWED = {
    "contracts": set(),
    "rendezvous": set(),
    "trajectory": {"contracts"},  # what a pose is (check_pose)
    "control": {"trajectory", "contracts"},
    "processors": {"trajectory", "contracts"},
    "datasets": {"trajectory", "contracts"},
    "viz": {"contracts"},
    "sim": {"control", "trajectory", "contracts"},  # the driver below the robot
    "robots": {"sim", "control", "trajectory", "contracts", "rendezvous"},
    "teleoperators.omy_l100": {"trajectory", "contracts", "rendezvous"},
    "teleoperators.ff_scripted": {"sim", "trajectory", "contracts", "rendezvous"},  # sim: the scene geometry
    "envs": {"robots", "sim", "contracts"},
    "compat": set(),
    "rollout": {"compat"},  # --inference.type=ff_rtc
    "preflight": {"compat"},  # the pi0.5 preflight
    "async_inference": {"compat", "robots"},  # LeRobot's robot_client driving ur_ff
}
TRAJECTORY_EXTERNAL = {"numpy", "scipy"}  # trajectory/ is the math alone


def layer_of(module: str) -> str:
    """The most specific layer of ALLOWED that ``module`` (dotted, below lerobot_ff) belongs to, else
    its top-level package."""
    parts = module.split(".")
    for depth in range(len(parts), 0, -1):
        if (name := ".".join(parts[:depth])) in ALLOWED:
            return name
    return parts[0]


def module_name(path: Path) -> str:
    """Dotted name below lerobot_ff of a source file."""
    relative = path.relative_to(PACKAGE).with_suffix("")
    return ".".join(relative.parts[:-1] if relative.name == "__init__" else relative.parts)


def imports_of(source: str, module: str, is_package: bool = False) -> list[str]:
    """Absolute names of every module ``source`` (module ``module`` below lerobot_ff) imports, relative
    imports resolved; ``from a import b`` yields ``a`` and ``a.b`` (``b`` may be a module)."""
    package = module.split(".") if is_package else module.split(".")[:-1]
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(["lerobot_ff", *package[: len(package) - node.level + 1]])
                origin = f"{base}.{node.module}" if node.module else base
            else:
                origin = node.module or ""
            names += [origin, *(f"{origin}.{alias.name}" for alias in node.names)]
    return names


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """The project imports of ``module`` that its layer may not make."""
    layer = layer_of(module)
    if layer not in ALLOWED:
        return []
    found = []
    for name in imports_of(source, module, is_package):
        parts = name.split(".")
        if parts[0] != "lerobot_ff" or len(parts) < 2:
            continue
        if not ((PACKAGE / parts[1]).is_dir() or (PACKAGE / f"{parts[1]}.py").exists()):
            continue  # a name, not a module: from lerobot_ff import __version__
        target = layer_of(".".join(parts[1:]))
        if target != layer and target not in ALLOWED[layer]:
            found.append(f"{module} ({layer}) imports {name}")
    return found


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_every_layer_imports_only_the_layers_below_it():
    broken = [
        line
        for path in MODULES
        for line in violations(path.read_text(), module_name(path), path.name == "__init__.py")
    ]
    assert not broken, "\n".join(broken)


@pytest.mark.parametrize("layer", ["trajectory", "control"])
def test_the_math_imports_no_lerobot(layer):
    for path in sorted((PACKAGE / layer).glob("*.py")):
        for name in imports_of(path.read_text(), module_name(path)):
            root = name.split(".")[0]
            assert root != "lerobot", f"{path.name} imports {name}"
            if layer == "trajectory" and root != "lerobot_ff":
                assert root in TRAJECTORY_EXTERNAL | set(sys.stdlib_module_names), (
                    f"{path.name} imports {name}"
                )


@pytest.mark.parametrize(
    "module, source",
    [
        ("robots.ur_ff.ur_ff", "from lerobot_ff.teleoperators.omy_l100 import OmyL100"),
        ("robots.ur_ff.ur_ff", "def connect():\n    from lerobot_ff import experiments"),
        ("robots.ur_ff.ur_ff", "from lerobot_ff.datasets import convert"),
        ("sim.driver", "from lerobot_ff.robots.ur_ff import UrFf"),
        ("teleoperators.ff_scripted.ff_scripted", "from ..omy_l100 import OmyL100"),
        ("teleoperators.omy_l100.omy_l100", "import lerobot_ff.robots.ur_ff"),
        ("control.loop", "from lerobot_ff.processors import bspline"),
        ("contracts", "from lerobot_ff import rendezvous"),
    ],
)
def test_the_rules_catch_an_import_against_the_layers(module, source):
    assert violations(source, module)


def test_the_rules_read_the_real_imports():
    ur_ff = PACKAGE / "robots" / "ur_ff" / "ur_ff.py"
    names = imports_of(ur_ff.read_text(), module_name(ur_ff))
    assert "lerobot_ff.rendezvous" in names
    assert "lerobot_ff.robots.ur_ff.dataset_hooks" in names  # from . import dataset_hooks
    assert sum(layer_of(module_name(path)) in ALLOWED for path in MODULES) > 50
