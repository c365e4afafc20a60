"""The few places where lerobot_ff wraps LeRobot internals: a version guard and a post-import hook.

Wrappers of LeRobot internals (``--inference.type=ff_rtc``, the π0.5 preflight, the policy
provenance guard, and the tests' tiny π0.5 shrink in tests/helpers) are written against LeRobot
:data:`SUPPORTED_LEROBOT_VERSION`, whose signatures ``tests/rollout/test_rollout_hook.py``,
``tests/policies/test_pi05_preflight.py`` and ``tests/policies/test_tiny_pi05.py`` pin; on any other
version :func:`require_supported_lerobot` refuses with a clear message.

:func:`when_imported` runs an installer once a LeRobot module has been imported: at once if it
already is, otherwise from a one-shot import hook after that module has executed, so that
``import lerobot_ff`` does not import heavy LeRobot modules (its registries, ``lerobot.rollout``,
π0.5) that a given command never uses.
"""

from __future__ import annotations

import importlib.abc
import importlib.metadata
import importlib.util
import logging
import sys
from collections.abc import Callable

logger = logging.getLogger(__name__)

SUPPORTED_LEROBOT_VERSION = "0.6.1"


class UnsupportedLeRobotVersion(RuntimeError):
    """The installed LeRobot is not the version whose internals lerobot_ff wraps."""


def installed_lerobot_version() -> str:
    return importlib.metadata.version("lerobot")


def require_supported_lerobot(what: str, version: str | None = None) -> None:
    """Raise :class:`UnsupportedLeRobotVersion` naming ``what`` unless LeRobot is the supported one."""
    version = installed_lerobot_version() if version is None else version
    if version != SUPPORTED_LEROBOT_VERSION:
        raise UnsupportedLeRobotVersion(
            f"{what} wraps LeRobot {SUPPORTED_LEROBOT_VERSION}'s internals and refuses to run on the "
            f"installed LeRobot {version}: install lerobot=={SUPPORTED_LEROBOT_VERSION}."
        )


class _AfterImport(importlib.abc.MetaPathFinder):
    """Runs the installers registered for a module right after that module has executed."""

    def __init__(self):
        self.pending: dict[str, list[Callable[[], object]]] = {}

    def find_spec(self, fullname, path, target=None):
        installers = self.pending.pop(fullname, None)
        if installers is None:
            return None
        if not self.pending:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)  # the regular finders (this one no longer answers)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        exec_module = spec.loader.exec_module

        def exec_then_install(module):
            exec_module(module)
            for install in installers:
                _run(install, fullname)

        spec.loader.exec_module = exec_then_install
        return spec


_after_import = _AfterImport()


def _run(install: Callable[[], object], module: str) -> None:
    try:
        install()
    except Exception:  # the stock import must not fail because of a plugin
        logger.exception("lerobot_ff: could not install its hook on %s", module)


def when_imported(module: str, install: Callable[[], object]) -> None:
    """Call ``install()`` once ``module`` is imported (now, if it is); its errors are logged."""
    if module in sys.modules:
        _run(install, module)
        return
    _after_import.pending.setdefault(module, []).append(install)
    if _after_import not in sys.meta_path:
        sys.meta_path.insert(0, _after_import)
