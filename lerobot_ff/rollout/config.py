"""``--inference.type=ff_rtc``: the stock RTC settings plus the delay estimate's window."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.rollout.inference.factory import InferenceEngineConfig, RTCInferenceConfig

from lerobot_ff.rollout.support import require_ff_rtc_support


@InferenceEngineConfig.register_subclass("ff_rtc")
@dataclass
class FFRTCInferenceConfig(RTCInferenceConfig):
    """Real-Time Chunking with :class:`lerobot_ff.rollout.engine.FFRTCInferenceEngine`.

    Same fields as ``--inference.type=rtc`` (``rtc.execution_horizon``, ``rtc.max_guidance_weight``,
    ``rtc.prefix_attention_schedule``, ``queue_threshold``; a subclass, so lerobot-rollout's RTC
    set-up applies unchanged), plus ``delay_window``: the inference delay handed to the guidance is
    the largest number of actions consumed during one of the last ``delay_window`` chunk
    computations (the first, cold one excluded).
    """

    delay_window: int = 10

    def __post_init__(self):
        require_ff_rtc_support()
        if self.delay_window < 1:
            raise ValueError(f"delay_window must be >= 1 (chunks), got {self.delay_window}")
        if self.queue_threshold < 1:
            raise ValueError(f"queue_threshold must be >= 1 (actions), got {self.queue_threshold}")
        if self.rtc.execution_horizon < 1:
            raise ValueError(
                f"rtc.execution_horizon must be >= 1 (actions), got {self.rtc.execution_horizon}"
            )
