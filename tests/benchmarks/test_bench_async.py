"""``lerobot-ff bench async-seams --quick`` (lock-step, the stock client's queue) and ``lerobot-ff
bench async --quick`` (the stock server and client on 127.0.0.1 beside the 500 Hz loop): their tables
hold what the benchmarks claim to measure; no speed is asserted."""

import json

import numpy as np
import pytest

from lerobot_ff.benchmarks.async_grpc import action_periods
from lerobot_ff.benchmarks.async_seams import QUICK_AGGREGATES, SERVERS
from lerobot_ff.benchmarks.seams import MODES
from lerobot_ff.cli import main


def test_quick_async_seams_measures_each_aggregate_function(tmp_path):
    output = tmp_path / "async_seams.json"
    assert main(["bench", "async-seams", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    rows = {(r["mode"], r["engine"]): r for r in report["rows"]}
    engines = {"sync"} | {f"{s}/{a}" for s in SERVERS for a in QUICK_AGGREGATES}
    assert set(rows) == {(m, e) for m in MODES for e in engines}
    for mode in MODES:
        # Behind the stock server's filter the queue is empty at every chunk: the aggregate
        # function never acts, every stock row is the same run.
        stock = [rows[mode, f"stock/{a}"] for a in QUICK_AGGREGATES]
        assert all(r["velocity_jump_seam_max_mps"] == stock[0]["velocity_jump_seam_max_mps"] for r in stock)
        # Overlapping chunks are blended: another aggregate function, other jumps.
        overlap = [rows[mode, f"overlap/{a}"]["velocity_jump_seam_max_mps"] for a in QUICK_AGGREGATES]
        assert len(set(overlap)) == len(overlap)
        for row in rows.values():
            assert row["seams"] >= 1 and row["empty_queue_periods"] > 0
    for engine in engines:
        assert rows["finite_difference", engine]["acceleration_jump_seam_max_mps2"] == 0.0
    assert "spline/overlap/conservative/velocity_jump_seam_ratio_over_sync" in report["metrics"]


def test_a_wait_between_two_actions_holds_empty_periods():
    """bench async-seams-grpc's periods: one per action; a wait of more than 1.5 periods holds empty
    ones of 1 / fps (the real-transport runs are in tests/e2e/test_e2e_async.py)."""
    fps = 15.0
    times = np.array([0.0, 1.0, 2.0, 5.2, 6.6, 8.0]) / fps  # a wait of 3.2 periods, then 1.4 and 1.4
    starts, chunks, empty = action_periods(times, np.array([1, 1, 1, 2, 2, 2]), fps)
    np.testing.assert_allclose(starts * fps, [0, 1, 2, 3, 4, 5.2, 6.6, 8])
    assert chunks.tolist() == [1, 1, 1, -1, -1, 2, 2, 2] and empty == 2


def test_the_checkpoint_option_belongs_to_the_real_transport_bench(tmp_path, capsys):
    assert main(["bench", "seams", "--checkpoint", str(tmp_path), "--output", str(tmp_path / "x.json")]) == 2
    assert "--checkpoint is an option of `bench async-seams-grpc` only" in capsys.readouterr().out


@pytest.mark.slow
def test_quick_async_bench_measures_the_loop_with_and_without_the_client(tmp_path):
    output = tmp_path / "async.json"
    assert main(["bench", "async", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    rows = {(r["loop"], r["client"]) for r in report["rows"]}
    assert rows == {(loop, c) for loop in ("thread", "control_process") for c in ("with", "without")}
    metrics = report["metrics"]
    assert 0.0 < metrics["latency_median_ms"] <= metrics["latency_max_ms"]
    for loop in ("thread", "control_process"):
        for key in ("period_error_p99_ms", "longest_command_gap_ms"):
            assert np.isfinite(metrics[f"{loop}/{key}_ratio_with_over_without"])
