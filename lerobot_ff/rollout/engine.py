"""``FFRTCInferenceEngine``: LeRobot 0.6.1's RTC engine with the queue of :mod:`lerobot_ff.rollout.queue`.

The background thread, its pause/resume/stop life cycle, the observation hand-over and the
``torch.compile`` warm-up are the stock ``RTCInferenceEngine``'s (this is a subclass); what changes is
one chunk computation (:meth:`FFRTCInferenceEngine.produce_chunk`):

- the queue index, the leftover and the last executed action are read under one lock;
- the prefix is the leftover padded by holding its last row (an empty queue: the last executed
  action), never zeros;
- the inference delay handed to the guidance is the largest number of actions consumed during one
  of the last ``delay_window`` computations, the cold first one excluded;
- the merge skips exactly the actions consumed while the chunk was computed (0 for the first one).

Each computation is recorded as a :class:`ChunkRecord` in :attr:`FFRTCInferenceEngine.chunk_log`;
``stop()`` logs a one-line summary. Relative-action policies are refused (use ``rtc``).
"""

from __future__ import annotations

import logging
import time
import traceback
from collections import deque
from dataclasses import dataclass

import torch
from lerobot.policies.utils import prepare_observation_for_inference
from lerobot.rollout.inference import rtc as stock_rtc
from lerobot.utils.feature_utils import build_dataset_frame

from lerobot_ff.rollout.queue import ConsumedDelayEstimator, FFActionQueue, rtc_prefix
from lerobot_ff.rollout.support import require_ff_rtc_support

require_ff_rtc_support()

logger = logging.getLogger(__name__)

CHUNK_LOG_LENGTH = 10_000  # chunk records kept (about 3 h at one chunk a second)


@dataclass(frozen=True)
class ChunkRecord:
    """One chunk computation. Counts are actions (policy steps); ``latency_s`` in seconds."""

    number: int  # 0 for the first chunk after start / reset
    index_before: int  # queue index when the computation read the queue
    consumed: int  # actions executed while it ran
    skip: int  # rows of the new chunk dropped (= consumed)
    inference_delay: int  # handed to the guidance
    prefix_rows: int  # rows of prev_chunk_left_over (0: no prefix, no guidance)
    prefix_real_rows: int  # of which leftover rows; the rest hold the last real one
    latency_s: float


class FFRTCInferenceEngine(stock_rtc.RTCInferenceEngine):
    """RTC inference for ``--inference.type=ff_rtc`` (constructor: the stock engine's plus ``delay_window``)."""

    def __init__(self, *args, delay_window: int = 10, **kwargs):
        super().__init__(*args, **kwargs)
        if self._relative_step is not None:
            raise ValueError(
                "ff_rtc does not re-anchor relative actions: train without relative-action steps "
                "(use_relative_actions=false, as lerobot_ff's configs do) or use --inference.type=rtc"
            )
        warmup = max(1, self._compile_warmup_inferences) if self._use_torch_compile else 1
        self._delay = ConsumedDelayEstimator(window=delay_window, cold=warmup)
        self.chunk_log: deque[ChunkRecord] = deque(maxlen=CHUNK_LOG_LENGTH)
        self._chunks_since_reset = 0

    @classmethod
    def from_config(cls, config, **factory_kwargs) -> FFRTCInferenceEngine:
        """Build from an ``FFRTCInferenceConfig`` and the stock factory's keyword arguments."""
        factory_kwargs.pop("dataset_features", None)  # the sync engine's; RTC reads hw_features
        factory_kwargs.pop("ordered_action_keys", None)
        return cls(
            rtc_config=config.rtc,
            rtc_queue_threshold=config.queue_threshold,
            delay_window=config.delay_window,
            **factory_kwargs,
        )

    # --- life cycle (the stock thread, our queue) ----------------------------------------------

    def start(self) -> None:
        self._action_queue = FFActionQueue(self._rtc_config)
        self._obs_holder = {"obs": None, "robot_type": self._robot.robot_type}
        self._shutdown_event.clear()
        self._rtc_thread = stock_rtc.Thread(target=self._rtc_loop, daemon=True, name="FFRTCInference")
        self._rtc_thread.start()
        logger.info("ff_rtc inference thread started")

    def reset(self) -> None:
        super().reset()
        self._delay.reset()
        self._chunks_since_reset = 0

    def stop(self) -> None:
        logger.info("%s", self.summary())
        super().stop()

    def summary(self) -> str:
        """One line: chunks merged and executed, first skip, skip = consumed, delays, held actions."""
        records = list(self.chunk_log)
        queue = self._action_queue
        executed = 0 if queue is None else queue.chunks_executed
        held = 0 if queue is None else queue.held
        if not records:
            return "ff_rtc: no chunk computed"
        skips_match = all(r.skip == r.consumed for r in records)
        return (
            f"ff_rtc: {len(records)} chunks merged, {executed} executed; first skip {records[0].skip}; "
            f"skip = consumed for every chunk: {skips_match}; delays {min(r.inference_delay for r in records)}"
            f"..{max(r.inference_delay for r in records)}; {held} actions held on an empty queue; "
            f"latency {1e3 * min(r.latency_s for r in records):.0f}..{1e3 * max(r.latency_s for r in records):.0f} ms"
        )

    # --- one chunk -------------------------------------------------------------------------------

    def produce_chunk(self, queue: FFActionQueue, obs: dict) -> ChunkRecord:
        """Compute one chunk from observation ``obs`` and merge it into ``queue``."""
        started = time.perf_counter()
        snapshot = queue.snapshot()
        prefix, real_rows = rtc_prefix(snapshot, self._rtc_config.execution_horizon)
        delay = self._delay.estimate()

        batch = build_dataset_frame(self._hw_features, obs, prefix="observation")
        batch = prepare_observation_for_inference(
            batch, torch.device(self._device), self._task, self._robot.robot_type
        )
        batch["task"] = [self._task]
        actions = self._policy.predict_action_chunk(
            self._preprocessor(batch), inference_delay=delay, prev_chunk_left_over=prefix
        )
        original = actions.squeeze(0).clone()
        processed = self._postprocessor(actions).squeeze(0)
        merged = queue.merge(original, processed, action_index_before_inference=snapshot.index)
        self._delay.add(merged.consumed)

        record = ChunkRecord(
            number=self._chunks_since_reset,
            index_before=snapshot.index,
            consumed=merged.consumed,
            skip=merged.skip,
            inference_delay=delay,
            prefix_rows=0 if prefix is None else len(prefix),
            prefix_real_rows=real_rows,
            latency_s=time.perf_counter() - started,
        )
        self._chunks_since_reset += 1
        self.chunk_log.append(record)
        logger.debug("ff_rtc %s, queue %d", record, queue.qsize())
        return record

    # --- the background thread (the stock loop around produce_chunk) -------------------------------

    def _rtc_loop(self) -> None:
        try:
            warmup_required = max(1, self._compile_warmup_inferences) if self._use_torch_compile else 0
            inferences = 0
            consecutive_errors = 0
            while not self._shutdown_event.is_set():
                queue = self._action_queue
                with self._obs_lock:
                    obs = self._obs_holder.get("obs")
                if (
                    not self._policy_active.is_set()
                    or queue is None
                    or obs is None
                    or queue.qsize() > self._rtc_queue_threshold
                ):
                    time.sleep(stock_rtc._RTC_IDLE_SLEEP_S)
                    continue
                try:
                    self.produce_chunk(queue, obs)
                except Exception as exc:
                    consecutive_errors += 1
                    logger.error(
                        "ff_rtc inference error (%d/%d): %s",
                        consecutive_errors,
                        stock_rtc._RTC_MAX_CONSECUTIVE_ERRORS,
                        exc,
                    )
                    logger.debug(traceback.format_exc())
                    if consecutive_errors >= stock_rtc._RTC_MAX_CONSECUTIVE_ERRORS:
                        raise
                    time.sleep(stock_rtc._RTC_ERROR_RETRY_DELAY_S)
                    continue
                consecutive_errors = 0
                inferences += 1
                if (
                    warmup_required
                    and inferences >= warmup_required
                    and not self._compile_warmup_done.is_set()
                ):
                    self._compile_warmup_done.set()
                    logger.info("Compile warmup complete (%d inferences)", inferences)
        except Exception as exc:
            logger.error("Fatal error in the ff_rtc thread: %s", exc)
            logger.error(traceback.format_exc())
            self._rtc_error.set()
            self._compile_warmup_done.set()  # unblock warm-up waiters
            if self._global_shutdown_event is not None:
                self._global_shutdown_event.set()
