"""``lerobot-ff bench train-data --quick`` runs end to end: both readers measured on the same batches."""

import json

from lerobot_ff.cli import main


def test_quick_train_data_benchmark_measures_both_readers_on_equal_batches(tmp_path, capsys):
    output = tmp_path / "train_data.json"
    assert main(["bench", "train-data", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["benchmark"] == "train-data" and report["quick"] is True
    metrics = report["metrics"]
    assert metrics["batches_equal"] is True  # the frames from memory are the stock reader's
    assert metrics["stock_ms_per_sample"] > 0 and metrics["memory_ms_per_sample"] > 0
    assert metrics["speedup"] == metrics["stock_ms_per_sample"] / metrics["memory_ms_per_sample"]
    assert set(metrics["passed"]) == {"speedup_min", "batches_equal"}
    assert report["settings"]["samples_per_reader"] == 2 * 5 * 16
    assert [row["reader"] for row in report["rows"]][0].startswith("LeRobot's DatasetReader")
    assert {"cpu_count"} <= set(report["machine"])
    assert "speedup" in capsys.readouterr().out
