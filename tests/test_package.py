"""Packaging contracts: stock LeRobot CLIs discover our types; importing stays light."""

import json
import subprocess
import sys

import pytest

from lerobot_ff.cli import SUBCOMMANDS
from tests.helpers.cli import StartedProcess, start_python

EXPECTED_TYPES = {
    "robots": ["ur_ff"],
    "teleoperators": ["omy_l100", "ff_scripted"],
    "envs": ["ff_cube_in_hole"],
    "processor_steps": ["ff_delta_to_velocity", "ff_bspline", "ff_policy_provenance"],
}

DISCOVERY_SCRIPT = """
import json, sys
from lerobot.utils.import_utils import register_third_party_plugins
assert "lerobot_ff" not in sys.modules
register_third_party_plugins()
from lerobot.robots.config import RobotConfig
from lerobot.teleoperators.config import TeleoperatorConfig
from lerobot.envs.configs import EnvConfig
from lerobot.processor.pipeline import ProcessorStepRegistry
print(json.dumps({
    "robots": sorted(RobotConfig.get_known_choices()),
    "teleoperators": sorted(TeleoperatorConfig.get_known_choices()),
    "envs": sorted(EnvConfig.get_known_choices()),
    "processor_steps": sorted(ProcessorStepRegistry.list()),
    "plugin_loaded": "lerobot_ff" in sys.modules,
}))
"""


def _start_fresh(script: str, *args: str) -> StartedProcess:
    # A fresh interpreter started outside the source tree, as the stock CLIs would run.
    return start_python("-c", script, *args, cwd="/", stderr_apart=True)


def _result(process: StartedProcess) -> str:
    return process.output().strip().splitlines()[-1]


def _run_fresh(script: str, *args: str) -> str:
    return _result(_start_fresh(script, *args))


@pytest.fixture(scope="module")
def registries_seen() -> dict[str, StartedProcess]:
    """The three interpreters that import LeRobot's registries, started together (each is mostly
    LeRobot's import, about 9 s): stock discovery, and ``import lerobot_ff`` before each registry."""
    return {
        "discovery": _start_fresh(DISCOVERY_SCRIPT),
        **{first: _start_fresh(REGISTERED_LATER, first) for first in ("lerobot.robots", "lerobot.processor")},
    }


def test_stock_plugin_discovery_finds_every_type(registries_seen):
    found = json.loads(_result(registries_seen["discovery"]))
    assert found["plugin_loaded"], "register_third_party_plugins() did not import lerobot_ff"
    for kind, names in EXPECTED_TYPES.items():
        for name in names:
            assert name in found[kind], f"{kind}: '{name}' not registered; found {found[kind]}"


def test_import_does_not_load_hardware_sdks_or_mujoco():
    script = (
        "import sys, json, lerobot_ff; "
        "print(json.dumps([m for m in ('rtde_control', 'rtde_receive', 'dynamixel_sdk', 'mujoco') "
        "if m in sys.modules]))"
    )
    assert json.loads(_run_fresh(script)) == []


@pytest.mark.parametrize("command", [[], *([name] for name in SUBCOMMANDS)])
def test_cli_help_explains_each_subcommand(command):
    result = subprocess.run(
        [sys.executable, "-m", "lerobot_ff.cli", *command, "--help"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert "usage: lerobot-ff" in result.stdout
    if not command:
        for name in SUBCOMMANDS:
            assert name in result.stdout
    else:  # its own description, not the top-level one
        assert " ".join(SUBCOMMANDS[command[0]].help.split()[:4]) in " ".join(result.stdout.split())


HEAVY = ("torch", "lerobot.robots", "lerobot.processor", "mujoco", "rerun", "matplotlib")


def test_the_cli_and_every_subcommands_arguments_import_nothing_heavy():
    # The structure that makes --help answer at once (`lerobot-ff bench cli` measures the time).
    script = (
        "import importlib, json, sys; from lerobot_ff.cli import SUBCOMMANDS; "
        "[importlib.import_module(s.arguments) for s in SUBCOMMANDS.values()]; "
        f"print(json.dumps(sorted(m for m in sys.modules if m.startswith({HEAVY!r}))))"
    )
    assert json.loads(_run_fresh(script)) == []


REGISTERED_LATER = """
import importlib, json, sys
import lerobot_ff
loaded = sorted(m for m in sys.modules if m.startswith(("torch", "lerobot.")))
importlib.import_module(sys.argv[1])
from lerobot.robots.config import RobotConfig
from lerobot.teleoperators.config import TeleoperatorConfig
from lerobot.envs.configs import EnvConfig
from lerobot.processor.pipeline import ProcessorStepRegistry
print(json.dumps({
    "loaded_by_import": loaded,
    "robots": sorted(RobotConfig.get_known_choices()),
    "teleoperators": sorted(TeleoperatorConfig.get_known_choices()),
    "envs": sorted(EnvConfig.get_known_choices()),
    "processor_steps": sorted(ProcessorStepRegistry.list()),
}))
"""


# lerobot.processor first: its import runs lerobot.teleoperators' (and so that hook) midway.
@pytest.mark.parametrize("first", ["lerobot.robots", "lerobot.processor"])
def test_import_registers_each_type_once_its_lerobot_registry_is_imported(registries_seen, first):
    found = json.loads(_result(registries_seen[first]))
    assert found["loaded_by_import"] == []
    for kind, names in EXPECTED_TYPES.items():
        assert set(names) <= set(found[kind]), f"{kind}: {found[kind]}"


def test_the_demos_help_shows_its_sizes():
    from lerobot_ff import demo
    from lerobot_ff.commands import demo as arguments

    assert (arguments.FULL_SEEDS, arguments.QUICK_SEEDS) == (demo.FULL.seeds, demo.QUICK.seeds)


def test_the_provenance_hooks_watch_the_modules_they_wrap():
    import lerobot_ff
    from lerobot_ff import policy_provenance

    assert lerobot_ff.PROVENANCE_HOOKS == {
        policy_provenance.TRAIN_UTILS: "install_training_hook",
        policy_provenance.ASYNC_CONFIGS: "install_client_hook",
    }
    for hook in lerobot_ff.PROVENANCE_HOOKS.values():
        assert callable(getattr(policy_provenance, hook))
