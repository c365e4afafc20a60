"""The queue and prefix logic of ff_rtc against LeRobot 0.6.1's, on the CPU without a policy.

Tests marked ``xfail(strict=True)`` for the stock classes pin 0.6.1's two defects: they fail on the
stock queue / latency tracker / prefix padding and pass on ff_rtc's. Chunk rows carry their own
index (row ``k`` of chunk ``c`` is ``[c, k, ...]``) so every assertion can name the row it got.
"""

from __future__ import annotations

import math
import threading

import pytest
import torch
from lerobot.policies.rtc import ActionQueue, LatencyTracker, RTCConfig
from lerobot.rollout.inference.rtc import _normalize_prev_actions_length

from lerobot_ff.rollout.queue import (
    ConsumedDelayEstimator,
    FFActionQueue,
    QueueSnapshot,
    pad_prefix,
    rtc_prefix,
)

CHUNK = 50  # actions per chunk (pi05's chunk_size)
DIM = 7  # ur_ff's action keys
FPS = 15.0  # Hz


def chunk(number: int, rows: int = CHUNK) -> torch.Tensor:
    """Chunk ``number``: row k is [number, k, 0, ...]."""
    values = torch.zeros(rows, DIM)
    values[:, 0] = number
    values[:, 1] = torch.arange(rows, dtype=torch.float32)
    return values


def merge_chunk(queue, number: int, real_delay: int, index_before: int) -> None:
    """Merge chunk ``number`` (its processed copy is offset so the two can be told apart)."""
    original = chunk(number)
    queue.merge(original, original + 100.0, real_delay, index_before)


def row_of(action: torch.Tensor) -> tuple[int, int]:
    """(chunk number, row) of a processed action."""
    return int(action[0] - 100.0), int(action[1] - 100.0)


def stock(reason: str):
    return pytest.mark.xfail(strict=True, reason=f"LeRobot 0.6.1: {reason}")


QUEUES = [
    pytest.param(ActionQueue, id="stock", marks=stock("merge skips real_delay, not what was consumed")),
    pytest.param(FFActionQueue, id="ff_rtc"),
]


@pytest.mark.parametrize("queue_class", QUEUES)
def test_the_first_chunk_starts_at_its_first_action(queue_class):
    """The robot waited for the first chunk: nothing was consumed, so nothing may be skipped, however
    long the cold first call took (2 s here, ceil(2 s * 15 Hz) = 30 actions)."""
    queue = queue_class(RTCConfig(execution_horizon=10))
    merge_chunk(queue, 0, real_delay=math.ceil(2.0 * FPS), index_before=queue.get_action_index())
    assert row_of(queue.get()) == (0, 0)
    assert queue.qsize() == CHUNK - 1


@pytest.mark.parametrize("queue_class", QUEUES)
@pytest.mark.parametrize("consumed, real_delay", [(3, 5), (6, 2)])
def test_a_merge_skips_exactly_the_actions_consumed_meanwhile(queue_class, consumed, real_delay):
    """Chunk 1 was computed from the queue at row 20 of chunk 0; ``consumed`` actions ran meanwhile,
    while the latency suggested ``real_delay``. The next action must be chunk 1's row ``consumed``:
    its rows before that stand for the actions already executed."""
    queue = queue_class(RTCConfig(execution_horizon=10))
    merge_chunk(queue, 0, real_delay=0, index_before=0)
    for _ in range(20):
        queue.get()
    index_before = queue.get_action_index()
    executed = [row_of(queue.get()) for _ in range(consumed)]
    assert executed == [(0, 20 + k) for k in range(consumed)]
    merge_chunk(queue, 1, real_delay=real_delay, index_before=index_before)
    assert row_of(queue.get()) == (1, consumed)


DELAY_MODELS = [
    pytest.param("stock", id="stock", marks=stock("the delay is the worst latency ever seen, never decays")),
    pytest.param("ff_rtc", id="ff_rtc"),
]


def delays_after(model: str, calls: list[tuple[float, int]]) -> int:
    """The inference delay (actions) each engine would hand the guidance after ``calls`` of
    (latency s, actions consumed meanwhile)."""
    if model == "stock":  # rollout/inference/rtc.py: ceil(latency_tracker.max() / (1 / fps))
        tracker = LatencyTracker()
        for latency, _ in calls:
            tracker.add(latency)
        return math.ceil(tracker.max() / (1.0 / FPS))
    estimator = ConsumedDelayEstimator(window=10)
    for _, consumed in calls:
        estimator.add(consumed)
    return estimator.estimate()


@pytest.mark.parametrize("model", DELAY_MODELS)
def test_a_cold_first_call_does_not_freeze_the_delay(model):
    """A 2 s cold start (while the robot waited: nothing consumed), then 20 calls of 0.1-0.13 s
    during which 2 actions ran (at 15 Hz): the delay is 2 actions, not ceil(2 s * 15 Hz) = 30."""
    calls = [(2.0, 0)] + [(0.1 + 0.03 * (k % 2), 2) for k in range(20)]
    assert delays_after(model, calls) == 2


def test_the_delay_follows_recent_chunks_and_forgets_old_ones():
    estimator = ConsumedDelayEstimator(window=4)
    assert estimator.estimate() == 0  # no warm measurement yet
    estimator.add(40)  # the cold call is left out
    assert estimator.estimate() == 0
    for consumed in (2, 3, 2):
        estimator.add(consumed)
    assert estimator.estimate() == 3
    estimator.add(7)  # a slow call: the largest recent count wins
    assert estimator.estimate() == 7
    for _ in range(4):
        estimator.add(2)
    assert estimator.estimate() == 2  # out of the window
    estimator.reset()
    estimator.add(9)
    assert estimator.estimate() == 0  # cold again after a reset


PADDINGS = [
    pytest.param(
        _normalize_prev_actions_length, id="stock", marks=stock("a short leftover is padded with zeros")
    ),
    pytest.param(pad_prefix, id="ff_rtc"),
]


@pytest.mark.parametrize("pad", PADDINGS)
def test_a_short_leftover_is_padded_by_holding_its_last_row(pad):
    """4 actions left, execution horizon 10: the 6 missing rows repeat the last real one. (Zeros are
    the normalised mid-range: a mid-workspace pose or control point that the guidance pulls to.)"""
    leftover = chunk(0)[46:]
    prefix = pad(leftover, 10)
    assert prefix.shape == (10, DIM)
    assert torch.equal(prefix[:4], leftover)
    assert torch.equal(prefix[4:], leftover[-1].expand(6, DIM))


@pytest.mark.parametrize("pad", [_normalize_prev_actions_length, pad_prefix], ids=["stock", "ff_rtc"])
def test_a_long_leftover_is_cut_to_the_execution_horizon(pad):
    leftover = chunk(0)[10:]
    assert torch.equal(pad(leftover, 10), leftover[:10])


def test_the_prefix_of_an_empty_queue_holds_the_last_executed_action():
    last = chunk(0)[49]
    prefix, real_rows = rtc_prefix(QueueSnapshot(50, chunk(0)[50:], last), execution_horizon=10)
    assert real_rows == 0 and torch.equal(prefix, last.expand(10, DIM))
    assert rtc_prefix(QueueSnapshot(0, None, None), execution_horizon=10) == (None, 0)  # plan freely
    prefix, real_rows = rtc_prefix(QueueSnapshot(47, chunk(0)[47:], chunk(0)[46]), execution_horizon=10)
    assert real_rows == 3 and torch.equal(prefix[2:], chunk(0)[49].expand(8, DIM))
    with pytest.raises(ValueError, match="non-empty"):
        pad_prefix(torch.zeros(0, DIM), 10)


def test_an_empty_queue_repeats_the_last_executed_action():
    queue = FFActionQueue(RTCConfig())
    assert queue.get() is None  # nothing executed yet: nothing to repeat, nothing invented
    queue.merge(chunk(0)[:2], chunk(0)[:2] + 100.0, 0, 0)
    assert [row_of(queue.get()) for _ in range(4)] == [(0, 0), (0, 1), (0, 1), (0, 1)]
    assert queue.held == 2 and queue.qsize() == 0 and queue.empty()
    snapshot = queue.snapshot()
    assert snapshot.index == 2 and len(snapshot.leftover) == 0
    assert torch.equal(snapshot.last_executed, chunk(0)[1])  # the original (normalised) row
    merge_chunk(queue, 1, real_delay=9, index_before=snapshot.index)  # held actions are not consumed ones
    assert row_of(queue.get()) == (1, 0)
    queue.clear()
    assert queue.get() is None and queue.snapshot() == QueueSnapshot(0, None, None)


def test_chunks_merged_and_executed_are_counted():
    queue = FFActionQueue(RTCConfig())
    merge_chunk(queue, 0, 0, 0)
    merge_chunk(queue, 1, 0, 0)  # replaced before any of its actions ran
    queue.get()
    queue.get()
    merge_chunk(queue, 2, 0, queue.get_action_index())
    queue.get()
    assert (queue.chunks_merged, queue.chunks_executed) == (3, 2)


def test_a_snapshot_is_one_consistent_reading_while_actions_are_consumed():
    """The robot's thread pops actions while the inference thread reads the queue: the leftover of
    every snapshot starts at the row its index names (0.6.1 reads them under two locks). Each
    snapshot is checked as it is taken and only its three numbers are kept: a snapshot holds a copy
    of the leftover, and a starved consumer lets the reader take thousands."""
    rows = 5_000
    queue = FFActionQueue(RTCConfig())
    queue.merge(chunk(0, rows=rows), chunk(0, rows=rows) + 100.0, 0, 0)
    done = threading.Event()

    def consume():
        while queue.qsize() > 0:
            queue.get()
        done.set()

    consumer = threading.Thread(target=consume)
    consumer.start()
    readings = []  # (index, first leftover row's own index, leftover length)
    while not done.is_set():
        snapshot = queue.snapshot()
        if len(snapshot.leftover):
            readings.append((snapshot.index, int(snapshot.leftover[0, 1]), len(snapshot.leftover)))
    consumer.join()
    assert readings, "the consumer finished before any snapshot"
    inconsistent = [r for r in readings if r[1] != r[0] or r[2] != rows - r[0]]
    assert not inconsistent, f"{len(inconsistent)} of {len(readings)} snapshots, first: {inconsistent[:3]}"


def test_with_rtc_disabled_chunks_are_appended_as_in_the_stock_queue():
    for queue_class in (ActionQueue, FFActionQueue):
        queue = queue_class(RTCConfig(enabled=False))
        merge_chunk(queue, 0, 0, 0)
        for _ in range(45):
            queue.get()
        merge_chunk(queue, 1, 3, 45)
        assert queue.qsize() == 55, queue_class.__name__
        assert row_of(queue.get()) == (0, 45)
