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
# What each layer may import of the project besides itself, from the bottom up.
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
    "teleoperators": set(),
    "teleoperators.omy_l100": {"trajectory", "contracts", "rendezvous"},
    "teleoperators.ff_scripted": {"sim", "trajectory", "contracts", "rendezvous"},  # sim: the scene geometry
    "envs": {"robots", "sim", "contracts"},
    "compat": set(),
    "machine": set(),  # machine_info, for the benchmarks' and the experiments' results
    "rollout": {"compat"},  # --inference.type=ff_rtc
    "preflight": {"compat"},  # the pi0.5 preflight
    "policy_provenance": {"compat", "contracts", "rendezvous"},
    "async_inference": {"compat", "robots"},  # LeRobot's robot_client driving ur_ff
    "training": {"compat"},  # lerobot-train with its dataset frames served from memory
    "view": {"contracts", "control", "datasets", "trajectory", "viz"},
}
BELOW_THE_TOP = set(ALLOWED)
# The top layers, each above the ones before it: the benchmarks, envs, robots and teleoperators
# under the experiments, the experiments under the demo and the command line (cli and its
# arguments, commands), the package's own __init__ ("", registration) over the lower layers alone.
ALLOWED |= {
    "": BELOW_THE_TOP,
    "benchmarks": BELOW_THE_TOP,
    "experiments": BELOW_THE_TOP | {"benchmarks"},
    "demo": BELOW_THE_TOP | {"benchmarks", "experiments"},
    "commands": BELOW_THE_TOP,  # the arguments of the subcommands: light, nothing of the work
    "cli": BELOW_THE_TOP | {"benchmarks", "experiments", "demo", "commands"},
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


def is_module(name: str) -> bool:
    """Whether dotted ``name`` below lerobot_ff is a module or package of the project."""
    path = PACKAGE.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def module_name(path: Path) -> str:
    """Dotted name below lerobot_ff of a source file."""
    relative = path.relative_to(PACKAGE).with_suffix("")
    return ".".join(relative.parts[:-1] if relative.name == "__init__" else relative.parts)


def origin_of(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    """The absolute module name a ``from ... import`` statement of ``module`` imports from."""
    if not node.level:
        return node.module or ""
    package = module.split(".") if is_package else module.split(".")[:-1]
    base = ".".join(["lerobot_ff", *package[: len(package) - node.level + 1]])
    return f"{base}.{node.module}" if node.module else base


def imports_of(source: str, module: str, is_package: bool = False) -> list[str]:
    """Absolute names of every module ``source`` (module ``module`` below lerobot_ff) imports, relative
    imports resolved; ``from a import b`` yields ``a`` and ``a.b`` (``b`` may be a module)."""
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            origin = origin_of(node, module, is_package)
            names += [origin, *(f"{origin}.{alias.name}" for alias in node.names)]
    return names


def project_imports(source: str, module: str, is_package: bool = False) -> set[str]:
    """The project modules (dotted below lerobot_ff) that ``source`` imports: ``from a import b`` is an
    import of ``a.b`` where that is a module, else of ``a``. The parent packages an import runs on
    the way are not counted (the importer's own are importing already)."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            origin = origin_of(node, module, is_package)
            names = [
                f"{origin}.{alias.name}"
                if is_module(f"{origin}.{alias.name}"[len("lerobot_ff.") :])
                else origin
                for alias in node.names
            ]
        else:
            continue
        found |= {
            name[len("lerobot_ff.") :]
            for name in names
            if name.startswith("lerobot_ff.") and is_module(name[len("lerobot_ff.") :])
        }
    return found


def violations(source: str, module: str, is_package: bool = False) -> list[str]:
    """The project imports of ``module`` that its layer may not make."""
    layer = layer_of(module)
    if layer not in ALLOWED:
        return []
    found = []
    for name in imports_of(source, module, is_package):
        parts = name.split(".")
        if parts[0] != "lerobot_ff" or len(parts) < 2 or not is_module(parts[1]):
            continue  # not the project's, or a name, not a module: from lerobot_ff import __version__
        target = layer_of(".".join(parts[1:]))
        if target != layer and target not in ALLOWED[layer]:
            found.append(f"{module} ({layer}) imports {name}")
    return found


MODULES = sorted(PACKAGE.rglob("*.py"))


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (or a module importing itself) of
    ``graph`` (module -> the modules it imports), each sorted (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in sorted(graph.get(node, ())):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1 or node in graph.get(node, ()):
                cycles.append(sorted(group))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return cycles


def package_graph() -> dict[str, set[str]]:
    graph = {}
    for path in MODULES:
        name = module_name(path)
        graph[name] = project_imports(path.read_text(), name, path.name == "__init__.py") - {name}
    return graph


def test_every_layer_imports_only_the_layers_below_it():
    broken = [
        line
        for path in MODULES
        for line in violations(path.read_text(), module_name(path), path.name == "__init__.py")
    ]
    assert not broken, "\n".join(broken)


def test_the_package_has_no_import_cycle():
    cycles = import_cycles(package_graph())
    assert not cycles, "\n".join(" <-> ".join(cycle) for cycle in cycles)


def test_the_cycle_check_finds_a_circle_and_passes_a_chain():
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    hook = "def create():\n    from lerobot_ff.rollout.config import FFRTCInferenceConfig"
    config = "from lerobot_ff.rollout.hook import require_ff_rtc_support"
    graph = {
        "rollout.hook": project_imports(hook, "rollout.hook"),
        "rollout.config": project_imports(config, "rollout.config"),
    }
    assert import_cycles(graph) == [["rollout.config", "rollout.hook"]]  # inside a function counts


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
        ("benchmarks.startup", "from lerobot_ff.cli import SUBCOMMANDS"),
        ("experiments.report", "from lerobot_ff import demo"),
        ("robots.ur_ff.ur_ff", "from lerobot_ff.envs import cube_in_hole"),
        ("envs.cube_in_hole", "from lerobot_ff.experiments import episode"),
        ("commands.demo", "from lerobot_ff import demo"),
        ("rollout.queue", "from lerobot_ff.policy_provenance import attach_provenance"),
        ("", "from lerobot_ff import experiments"),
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


REPO = PACKAGE.parent
TESTS = REPO / "tests"


def test_nothing_outside_tests_imports_test_code():
    outside = [*MODULES, *sorted((REPO / "benchmarks").glob("*.py"))]
    found = [
        f"{path.relative_to(REPO)} imports {name}"
        for path in outside
        for name in imports_of(path.read_text(), module_name(path) if path.is_relative_to(PACKAGE) else "")
        if name.split(".")[0] == "tests"
    ]
    assert not found, "\n".join(found)


def test_the_helpers_and_fakes_import_no_test_folder():
    shared = sorted((TESTS / "helpers").glob("*.py")) + sorted((TESTS / "fakes").glob("*.py"))
    found = [
        f"{path.relative_to(REPO)} imports {name}"
        for path in shared
        for name in imports_of(path.read_text(), "")
        if name.split(".")[0] == "tests" and name.split(".")[1:2] not in (["helpers"], ["fakes"], [])
    ]
    assert not found, "\n".join(found)
