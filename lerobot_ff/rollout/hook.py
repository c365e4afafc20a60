"""How ``--inference.type=ff_rtc`` reaches the stock ``lerobot-rollout`` (LeRobot 0.6.1).

``lerobot-rollout`` parses ``RolloutConfig.inference`` through the draccus choice registry
``InferenceEngineConfig`` and builds the engine in ``lerobot.rollout.context.build_rollout_context``
by calling the factory name that module imported, ``create_inference_engine``, which dispatches by
``isinstance`` and raises on unknown types. Two small changes make ``ff_rtc`` work end to end:

1. :class:`lerobot_ff.rollout.config.FFRTCInferenceConfig`, a subclass of the stock
   ``RTCInferenceConfig`` registered as ``ff_rtc``, so ``build_rollout_context``'s RTC set-up
   (``supports_rtc_inference``, ``policy.config.rtc_config``, ``init_rtc_processor``) applies unchanged;
2. ``lerobot.rollout.context.create_inference_engine`` is replaced by a wrapper that builds
   :class:`lerobot_ff.rollout.engine.FFRTCInferenceEngine` for that config and calls the stock
   factory for every other one (``sync``, ``rtc``).

Only that one module attribute changes, and only on LeRobot 0.6.1 (whose signatures
``tests/rollout/test_rollout_hook.py`` pins). Other code calling the stock factory directly would
build the stock RTC engine for an ``ff_rtc`` config: call :func:`create_inference_engine` here.

``lerobot-rollout`` imports ``lerobot.rollout`` before it imports plugins, so ``import lerobot_ff``
installs at once there; elsewhere (``lerobot-train``, ``lerobot-record``) a one-shot import hook
installs when ``lerobot.rollout`` is first imported, so ``import lerobot_ff`` does not pay for it.
"""

from __future__ import annotations

import functools
import logging

from lerobot_ff.compat import UnsupportedLeRobotVersion, when_imported
from lerobot_ff.rollout.support import require_ff_rtc_support

logger = logging.getLogger(__name__)


def create_inference_engine(config, *, stock_factory=None, **kwargs):
    """The stock factory's signature; ``ff_rtc`` configs build :class:`FFRTCInferenceEngine`."""
    from lerobot_ff.rollout.config import FFRTCInferenceConfig

    if isinstance(config, FFRTCInferenceConfig):
        from lerobot_ff.rollout.engine import FFRTCInferenceEngine

        logger.info("Creating inference engine: ff_rtc (lerobot_ff.rollout)")
        return FFRTCInferenceEngine.from_config(config, **kwargs)
    if stock_factory is None:
        from lerobot.rollout.inference.factory import create_inference_engine as stock_factory
    return stock_factory(config, **kwargs)


def _wrap(stock_factory):
    @functools.wraps(stock_factory)
    def wrapper(config, **kwargs):
        return create_inference_engine(config, stock_factory=stock_factory, **kwargs)

    wrapper.lerobot_ff_stock_factory = stock_factory
    return wrapper


def install() -> bool:
    """Register ``ff_rtc`` and wrap ``lerobot.rollout.context.create_inference_engine``; idempotent.

    Returns whether the wrapper is in place. On another LeRobot version the config is still
    registered (parsing it raises :class:`UnsupportedLeRobotVersion` with the reason) but nothing
    of LeRobot's is touched.
    """
    from lerobot_ff.rollout import config  # noqa: F401  (registers ff_rtc)

    try:
        require_ff_rtc_support()
    except UnsupportedLeRobotVersion as exc:
        logger.warning("%s", exc)
        return False
    from lerobot.rollout import context

    if not hasattr(context.create_inference_engine, "lerobot_ff_stock_factory"):
        context.create_inference_engine = _wrap(context.create_inference_engine)
    return True


def install_when_rollout_loads() -> None:
    """:func:`install` as soon as ``lerobot.rollout`` is imported (now, if it is)."""
    when_imported("lerobot.rollout", install)
