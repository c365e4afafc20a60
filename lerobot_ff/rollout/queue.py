"""The action queue of ``ff_rtc`` and the prefix it hands to the RTC guidance.

LeRobot 0.6.1's queue (``lerobot.policies.rtc.action_queue.ActionQueue``) and engine have two defects
that this module fixes:

1. the new chunk replaces the queue after skipping ``ceil(latency * fps)`` actions, whatever was
   consumed meanwhile (so the first chunk, computed while the robot waited, loses its first
   actions), and the delay the guidance freezes is the worst latency ever seen (a cold first call
   freezes it for the whole run);
2. a leftover shorter than ``execution_horizon`` is padded with zeros, which de-normalise to a
   mid-workspace pose (or control point) that the guidance then pulls the new chunk towards.

Here a merge skips exactly the actions consumed since the index was read (read with the leftover
under one lock), the delay comes from recent consumed counts without the cold start, the prefix is
padded by holding its last real row, and an empty queue repeats the last executed action.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import torch
from lerobot.policies.rtc.action_queue import ActionQueue
from torch import Tensor

from lerobot_ff.rollout.support import require_ff_rtc_support

require_ff_rtc_support()


@dataclass(frozen=True)
class QueueSnapshot:
    """What one inference starts from, read under one lock.

    ``index``: the queue index of the next action; ``leftover``: the original (normalised) actions
    not executed yet ``(n, action_dim)`` (None before the first chunk); ``last_executed``: the
    original action executed last ``(action_dim,)`` (None before the first one).
    """

    index: int
    leftover: Tensor | None
    last_executed: Tensor | None


@dataclass(frozen=True)
class MergeResult:
    """``consumed``: actions executed between the snapshot and the merge; ``skip``: rows of the new
    chunk dropped (equal to ``consumed`` unless the chunk is shorter)."""

    consumed: int
    skip: int


class FFActionQueue(ActionQueue):
    """The stock queue with consumed-count merges, atomic snapshots and hold-last on empty.

    ``get()`` on an empty queue returns (a copy of) the last executed action, or None if nothing has
    been executed yet; :attr:`held` counts those repeats. :attr:`chunks_merged` counts merges and
    :attr:`chunks_executed` the chunks from which at least one action was executed.
    """

    def __init__(self, cfg):
        super().__init__(cfg)
        self.last_executed: Tensor | None = None  # processed (robot) action
        self.last_executed_original: Tensor | None = None  # the same, as the policy produced it
        self.held = 0
        self.chunks_merged = 0
        self.chunks_executed = 0
        self._current_chunk_executed = False

    def get(self) -> Tensor | None:
        with self.lock:
            if self.queue is not None and self.last_index < len(self.queue):
                self.last_executed = self.queue[self.last_index]
                self.last_executed_original = self.original_queue[self.last_index]
                self.last_index += 1
                if not self._current_chunk_executed:
                    self._current_chunk_executed = True
                    self.chunks_executed += 1
                return self.last_executed.clone()
            if self.last_executed is None:
                return None
            self.held += 1
            return self.last_executed.clone()

    def clear(self) -> None:
        with self.lock:
            self.queue = self.original_queue = None
            self.last_index = 0
            self.last_executed = self.last_executed_original = None
            self._current_chunk_executed = False

    def snapshot(self) -> QueueSnapshot:
        """Index, leftover and last executed action, consistent with each other."""
        with self.lock:
            leftover = None if self.original_queue is None else self.original_queue[self.last_index :].clone()
            last = None if self.last_executed_original is None else self.last_executed_original.clone()
            return QueueSnapshot(self.last_index, leftover, last)

    def merge(
        self,
        original_actions: Tensor,
        processed_actions: Tensor,
        real_delay: int | None = None,
        action_index_before_inference: int | None = None,
    ) -> MergeResult:
        """Replace the queue by the new chunk minus the actions consumed since
        ``action_index_before_inference`` (the stock signature; ``real_delay`` is used only when
        that index is unknown). With RTC disabled the chunk is appended, as in the stock queue."""
        with self.lock:
            if action_index_before_inference is None:
                consumed = max(0, int(real_delay or 0))
            else:
                consumed = max(0, self.last_index - action_index_before_inference)
            self.chunks_merged += 1
            if not self.cfg.enabled:
                self._append_actions_queue(original_actions, processed_actions)
                return MergeResult(consumed, 0)
            skip = min(consumed, len(original_actions), len(processed_actions))
            self.original_queue = original_actions[skip:].clone()
            self.queue = processed_actions[skip:].clone()
            self.last_index = 0
            self._current_chunk_executed = False
            return MergeResult(consumed, skip)


def pad_prefix(prev_actions: Tensor, target_steps: int) -> Tensor:
    """``prev_actions`` ``(n, action_dim)``, n >= 1, truncated or padded to ``target_steps`` rows by
    repeating its last row (the stock ``_normalize_prev_actions_length`` pads with zeros)."""
    if prev_actions.ndim != 2 or len(prev_actions) == 0:
        raise ValueError(f"expected a non-empty (T, A) prefix, got shape {tuple(prev_actions.shape)}")
    if len(prev_actions) >= target_steps:
        return prev_actions[:target_steps]
    hold = prev_actions[-1:].expand(target_steps - len(prev_actions), -1)
    return torch.cat([prev_actions, hold])


def rtc_prefix(snapshot: QueueSnapshot, execution_horizon: int) -> tuple[Tensor | None, int]:
    """The prefix for ``prev_chunk_left_over`` ``(execution_horizon, action_dim)`` and how many of its
    rows are real leftover. An empty leftover holds the last executed action; before the first
    action there is no prefix (None, 0) and the policy plans without guidance."""
    leftover = snapshot.leftover
    if leftover is not None and len(leftover) > 0:
        return pad_prefix(leftover, execution_horizon), min(len(leftover), execution_horizon)
    if snapshot.last_executed is not None:
        return pad_prefix(snapshot.last_executed[None], execution_horizon), 0
    return None, 0


class ConsumedDelayEstimator:
    """Inference delay (actions) from the actions consumed during recent chunk computations.

    The estimate is the largest of the last ``window`` counts; the first ``cold`` computations after
    a reset (model warm-up, allocator, ``torch.compile``) are left out. Without a count yet it is 0.
    """

    def __init__(self, window: int = 10, cold: int = 1):
        if window < 1 or cold < 0:
            raise ValueError(f"window must be >= 1 and cold >= 0, got {window}, {cold}")
        self.cold = int(cold)
        self._recent: deque[int] = deque(maxlen=int(window))
        self._seen = 0

    def reset(self) -> None:
        self._recent.clear()
        self._seen = 0

    def add(self, consumed: int) -> None:
        self._seen += 1
        if self._seen > self.cold:
            self._recent.append(int(consumed))

    def estimate(self) -> int:
        return max(self._recent, default=0)
