"""The ff_rtc engine through the stock ``lerobot-rollout`` (its ``main()``, in this process) with the
tiny π0.5 of tests/helpers on ``ur_ff`` in the real-time MuJoCo simulation.

Every action the robot executes is traced back to the row of the chunk it came from (processed
chunks are recorded at each merge; an executed action equals exactly one of their rows), so the
skips are checked against what the robot actually executed, not against the engine's own count.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
import torch

from lerobot_ff.rollout.engine import FFRTCInferenceEngine
from lerobot_ff.rollout.queue import FFActionQueue
from tests.helpers.cli import CONFIGS
from tests.helpers.tiny_pi05 import shrunk_pi05, use_hub_cache

pytestmark = pytest.mark.slow

DURATION_S = 5.0
QUEUE_THRESHOLD = 40  # actions: a chunk every ~10 executed actions, several chunks in a few seconds
EXECUTION_HORIZON = 20  # actions


class Trace:
    """Merged (processed) chunks, in order, and every action the queue handed out."""

    def __init__(self):
        self.chunks: list[torch.Tensor] = []
        self.executed: list[torch.Tensor] = []
        self.prefixes: list[torch.Tensor | None] = []

    def row_of(self, action: torch.Tensor) -> tuple[int, int]:
        hits = [
            (c, k)
            for c, chunk in enumerate(self.chunks)
            for k in range(len(chunk))
            if torch.equal(chunk[k], action)
        ]
        assert len(hits) == 1, f"an executed action matches {len(hits)} chunk rows"
        return hits[0]


@pytest.fixture
def traced(monkeypatch):
    trace, engines = Trace(), []
    stock_get, stock_merge, stock_start = FFActionQueue.get, FFActionQueue.merge, FFRTCInferenceEngine.start

    def get(self):
        action = stock_get(self)
        if action is not None:
            trace.executed.append(action.clone())
        return action

    def merge(self, original, processed, *args, **kwargs):
        full = processed.clone()
        result = stock_merge(self, original, processed, *args, **kwargs)
        trace.chunks.append(full)
        return result

    def start(self):
        engines.append(self)
        stock_predict = self._policy.predict_action_chunk

        def predict(batch, **kwargs):
            prefix = kwargs.get("prev_chunk_left_over")
            trace.prefixes.append(None if prefix is None else prefix.clone())
            return stock_predict(batch, **kwargs)

        self._policy.predict_action_chunk = predict
        stock_start(self)

    monkeypatch.setattr(FFActionQueue, "get", get)
    monkeypatch.setattr(FFActionQueue, "merge", merge)
    monkeypatch.setattr(FFRTCInferenceEngine, "start", start)
    return trace, engines


def run_rollout(args: list[str], monkeypatch) -> None:
    from lerobot.scripts import lerobot_rollout

    monkeypatch.setattr(sys, "argv", ["lerobot-rollout", *args])
    lerobot_rollout.main()


def test_ff_rtc_drives_the_simulation_skipping_exactly_what_the_robot_executed(
    tiny_pi05, traced, tmp_path, monkeypatch
):
    checkpoint, hub = tiny_pi05
    trace, engines = traced
    with use_hub_cache(hub), shrunk_pi05():
        run_rollout(
            [
                f"--config_path={CONFIGS / 'sim_rollout_pi05_rtc_spline.yaml'}",
                f"--policy.path={checkpoint}",
                "--device=cpu",
                f"--duration={DURATION_S}",
                f"--inference.queue_threshold={QUEUE_THRESHOLD}",
                f"--inference.rtc.execution_horizon={EXECUTION_HORIZON}",
                "--robot.sim_cameras={front: [96, 72], wrist: [96, 72]}",
                "--robot.sim_seed=0",
                f"--robot.telemetry_dir={tmp_path / 'telemetry'}",
                "--robot.workspace_min_m=[-0.9, -0.9, 0.25]",  # an untrained policy: stay above the fixture
                "--return_to_initial_position=false",
            ],
            monkeypatch,
        )
    (engine,) = engines
    records = list(engine.chunk_log)
    assert len(records) >= 3, engine.summary()
    assert len(trace.chunks) == len(records)

    # Where each chunk started and how many of its actions the robot executed, from the trace.
    rows = [trace.row_of(action) for action in trace.executed]
    held = sum(1 for a, b in zip(rows, rows[1:], strict=False) if a == b)
    assert held == engine._action_queue.held
    first_row: dict[int, int] = {}
    executed_from: dict[int, list[int]] = {}
    for c, k in dict.fromkeys(rows):  # held repeats dropped
        first_row.setdefault(c, k)
        executed_from.setdefault(c, []).append(k)
    for c, ks in executed_from.items():  # consecutive rows: nothing skipped inside a chunk
        assert ks == list(range(ks[0], ks[0] + len(ks))), c

    assert records[0].skip == 0 and first_row[0] == 0  # the robot waited for chunk 0: nothing skipped
    for c in range(1, len(records)):
        record = records[c]
        # rows of chunk c-1 executed after the snapshot of chunk c's computation:
        queue_position_of_first = first_row.get(c - 1, 0) - records[c - 1].skip
        executed_after = sum(
            1 for k in executed_from.get(c - 1, []) if k - records[c - 1].skip >= record.index_before
        )
        assert queue_position_of_first == 0
        assert record.skip == record.consumed == executed_after, (c, record)
        if c in first_row:
            assert first_row[c] == record.skip, (c, record)

    # The prefix handed to the guidance: real leftover, held last row at most, never zeros.
    assert trace.prefixes[0] is None  # before the first action: no guidance
    for prefix, record in zip(trace.prefixes[1:], records[1:], strict=True):
        assert prefix is not None and prefix.shape[0] == EXECUTION_HORIZON
        flat = prefix.reshape(EXECUTION_HORIZON, -1)
        assert not (flat == 0).all(dim=1).any(), record
        real = record.prefix_real_rows
        assert real >= 1 and torch.equal(flat[real:], flat[real - 1 : real].expand(len(flat) - real, -1))

    x_d = np.load(next((tmp_path / "telemetry").glob("*.npz")))["x_d"]
    assert np.isfinite(x_d).all()
