"""The LeRobot 0.6.1 internals that ``--inference.type=ff_rtc`` wraps, pinned, and its version refusal.

``lerobot_ff.rollout`` subclasses ``RTCInferenceConfig``, ``RTCInferenceEngine`` and ``ActionQueue``
and replaces ``lerobot.rollout.context.create_inference_engine``. If a LeRobot release changes any
signature or attribute used there, these tests fail before a rollout does.
"""

from __future__ import annotations

import dataclasses
import inspect

import draccus
import pytest
from lerobot.policies.rtc import RTCConfig
from lerobot.policies.rtc.action_queue import ActionQueue
from lerobot.processor import PolicyProcessorPipeline
from lerobot.rollout import context
from lerobot.rollout.inference import factory
from lerobot.rollout.inference import rtc as stock_rtc

from lerobot_ff import compat
from lerobot_ff.rollout import hook, support
from lerobot_ff.rollout.config import FFRTCInferenceConfig
from lerobot_ff.rollout.engine import FFRTCInferenceEngine


def parameters(function) -> list[str]:
    return [name for name in inspect.signature(function).parameters if name != "self"]


def test_the_factory_and_engine_signatures_are_the_ones_wrapped():
    assert parameters(hook._wrap(lambda config, **kw: None).lerobot_ff_stock_factory) == ["config", "kw"]
    stock = getattr(
        context.create_inference_engine, "lerobot_ff_stock_factory", factory.create_inference_engine
    )
    assert stock is factory.create_inference_engine
    assert parameters(factory.create_inference_engine) == [
        "config",
        "policy",
        "preprocessor",
        "postprocessor",
        "robot_wrapper",
        "hw_features",
        "dataset_features",
        "ordered_action_keys",
        "task",
        "fps",
        "device",
        "use_torch_compile",
        "compile_warmup_inferences",
        "shutdown_event",
    ]
    assert parameters(stock_rtc.RTCInferenceEngine.__init__) == [
        "policy",
        "preprocessor",
        "postprocessor",
        "robot_wrapper",
        "rtc_config",
        "hw_features",
        "task",
        "fps",
        "device",
        "use_torch_compile",
        "compile_warmup_inferences",
        "rtc_queue_threshold",
        "shutdown_event",
    ]
    assert parameters(ActionQueue.merge) == [
        "original_actions",
        "processed_actions",
        "real_delay",
        "action_index_before_inference",
    ]


def test_the_stock_internals_used_by_the_engine_exist():
    for name in ("_RTC_IDLE_SLEEP_S", "_RTC_MAX_CONSECUTIVE_ERRORS", "_RTC_ERROR_RETRY_DELAY_S", "Thread"):
        assert hasattr(stock_rtc, name), name
    for name in ("_rtc_loop", "reset", "stop", "get_action", "notify_observation"):
        assert callable(getattr(stock_rtc.RTCInferenceEngine, name)), name
    queue = ActionQueue(RTCConfig())
    for name in ("lock", "queue", "original_queue", "last_index", "cfg", "_append_actions_queue"):
        assert hasattr(queue, name), name
    assert {f.name for f in dataclasses.fields(factory.RTCInferenceConfig)} == {"rtc", "queue_threshold"}
    assert {"execution_horizon", "max_guidance_weight", "prefix_attention_schedule", "enabled"} <= {
        f.name for f in dataclasses.fields(RTCConfig)
    }


def test_ff_rtc_parses_as_an_inference_choice_with_the_stock_rtc_fields():
    config = draccus.decode(
        factory.InferenceEngineConfig,
        {"type": "ff_rtc", "queue_threshold": 12, "delay_window": 4, "rtc": {"execution_horizon": 8}},
    )
    assert isinstance(config, FFRTCInferenceConfig) and isinstance(config, factory.RTCInferenceConfig)
    assert (config.queue_threshold, config.delay_window, config.rtc.execution_horizon) == (12, 4, 8)
    with pytest.raises(ValueError, match="delay_window"):
        FFRTCInferenceConfig(delay_window=0)


def engine_kwargs() -> dict:
    pipeline = PolicyProcessorPipeline(steps=[])
    return dict(
        policy=None,
        preprocessor=pipeline,
        postprocessor=pipeline,
        robot_wrapper=None,
        hw_features={},
        dataset_features={},
        ordered_action_keys=[],
        task="t",
        fps=15.0,
        device="cpu",
    )


def test_the_wrapped_context_factory_builds_ff_rtc_and_leaves_rtc_stock():
    assert hook.install() and hook.install()  # idempotent
    wrapped = context.create_inference_engine
    assert wrapped.lerobot_ff_stock_factory is factory.create_inference_engine
    engine = wrapped(FFRTCInferenceConfig(delay_window=3, queue_threshold=7), **engine_kwargs())
    assert isinstance(engine, FFRTCInferenceEngine) and engine._rtc_queue_threshold == 7
    stock = wrapped(factory.RTCInferenceConfig(), **engine_kwargs())
    assert type(stock) is stock_rtc.RTCInferenceEngine


def test_another_lerobot_version_is_refused_with_a_clear_message(monkeypatch):
    monkeypatch.setattr(compat, "installed_lerobot_version", lambda: "0.7.0")
    with pytest.raises(compat.UnsupportedLeRobotVersion, match=r"0\.6\.1.*0\.7\.0.*--inference.type=rtc"):
        support.require_ff_rtc_support()
    with pytest.raises(compat.UnsupportedLeRobotVersion, match="lerobot==0.6.1"):
        FFRTCInferenceConfig()
    stock = hook._wrap(factory.create_inference_engine)
    monkeypatch.setattr(context, "create_inference_engine", stock.lerobot_ff_stock_factory)
    assert hook.install() is False  # nothing of LeRobot's is touched
    assert context.create_inference_engine is factory.create_inference_engine


def test_when_imported_installs_after_the_module_has_executed(tmp_path, monkeypatch):
    (tmp_path / "ff_probe_module.py").write_text("VALUE = 41\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    seen = []
    import sys

    compat.when_imported("ff_probe_module", lambda: seen.append(sys.modules["ff_probe_module"].VALUE + 1))
    assert seen == []
    import ff_probe_module  # noqa: F401

    assert seen == [42]
    monkeypatch.delitem(sys.modules, "ff_probe_module")
    compat.when_imported("ff_probe_module", lambda: 1 / 0)  # an installer's error is logged, not raised
    import ff_probe_module  # noqa: F401, F811
