"""lerobot-ff: velocity and acceleration feedforward for compliant industrial robots in LeRobot.

Importing this package is cheap (it imports no LeRobot registry, no torch) and makes every LeRobot
type it provides register as soon as LeRobot's registry of that kind is imported, or at once where it
already is (:data:`REGISTERED_ON`): the robot ``ur_ff`` with ``lerobot.robots``, the teleoperators
``omy_l100`` and ``ff_scripted`` with ``lerobot.teleoperators``, the env ``ff_cube_in_hole`` with
``lerobot.envs``, the processor steps ``ff_delta_to_velocity``, ``ff_bspline`` and
``ff_policy_provenance`` (read from old checkpoints) with ``lerobot.processor``. Likewise the rollout inference engine
``ff_rtc`` (with ``lerobot.rollout``; :mod:`lerobot_ff.rollout.hook`), the provenance that
``lerobot-train`` checkpoints carry (with ``lerobot.common.train_utils``), the policy guard's view of
the policy a process loads (with ``lerobot.processor``) or the async client names (with
``lerobot.async_inference.configs``; all three :mod:`lerobot_ff.policy_provenance`) the π0.5 preflight (with LeRobot's π0.5;
:mod:`lerobot_ff.preflight`) and the checks of LeRobot's async ``robot_client`` driving ``ur_ff``
(with ``lerobot.async_inference.robot_client``; :mod:`lerobot_ff.async_inference.hook`). Nothing can look a type up before its registry is imported, so this
registers everything a process can use without paying for what it does not (``lerobot-ff --help``
imports no torch). Hardware SDKs and MuJoCo load only when a device connects.
"""

from importlib import import_module

from lerobot_ff.async_inference.hook import install_when_client_loads
from lerobot_ff.compat import when_imported
from lerobot_ff.preflight import install_when_pi05_loads
from lerobot_ff.rollout.hook import install_when_rollout_loads

__version__ = "0.1.0"

# LeRobot's registry package -> our modules whose import registers their types in it.
REGISTERED_ON: dict[str, tuple[str, ...]] = {
    "lerobot.processor": ("lerobot_ff.processors", "lerobot_ff.policy_provenance"),
    "lerobot.robots": ("lerobot_ff.robots.ur_ff",),
    "lerobot.teleoperators": ("lerobot_ff.teleoperators.ff_scripted", "lerobot_ff.teleoperators.omy_l100"),
    "lerobot.envs": ("lerobot_ff.envs.cube_in_hole",),
}
# LeRobot module -> the policy_provenance hook installed once it is imported (the loading hook
# installs with the module itself, which REGISTERED_ON imports with lerobot.processor).
PROVENANCE_HOOKS: dict[str, str] = {
    "lerobot.common.train_utils": "install_training_hook",  # lerobot-train's save_checkpoint
    "lerobot.async_inference.configs": "install_client_hook",  # RobotClientConfig
}


def _importer(modules: tuple[str, ...]):
    return lambda: [import_module(module) for module in modules]


def _provenance_hook(name: str):
    return lambda: getattr(import_module("lerobot_ff.policy_provenance"), name)()


for _registry, _modules in REGISTERED_ON.items():
    when_imported(_registry, _importer(_modules))
for _module, _hook in PROVENANCE_HOOKS.items():
    when_imported(_module, _provenance_hook(_hook))
install_when_rollout_loads()
install_when_pi05_loads()
install_when_client_loads()
