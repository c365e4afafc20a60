"""The version guard of ``--inference.type=ff_rtc``, below its config, queue, engine and hook.

Every module of the rollout package that wraps LeRobot 0.6.1 internals calls
:func:`require_ff_rtc_support` (at import, or when a config is built); this module imports nothing
of the package, so the guard sits under all of them and none imports another back.
"""

from __future__ import annotations

from lerobot_ff.compat import UnsupportedLeRobotVersion, require_supported_lerobot

WHAT = "lerobot_ff.rollout (--inference.type=ff_rtc)"


def require_ff_rtc_support() -> None:
    """:func:`lerobot_ff.compat.require_supported_lerobot` for ff_rtc (the stock ``rtc`` still works)."""
    try:
        require_supported_lerobot(WHAT)
    except UnsupportedLeRobotVersion as exc:
        raise UnsupportedLeRobotVersion(f"{exc} Or use the stock --inference.type=rtc.") from None
