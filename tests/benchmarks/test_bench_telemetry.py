"""``lerobot-ff bench telemetry --quick`` runs end to end and writes the documented JSON report."""

import json

import pytest

pytest.importorskip("mujoco")

from lerobot_ff.cli import main  # noqa: E402

METRICS = (
    "add_frame_median_us_lerobot",
    "add_frame_median_us_hooked",
    "add_frame_ratio",
    "save_episode_mean_ms_lerobot",
    "save_episode_mean_ms_hooked",
    "save_episode_ratio",
    "telemetry_kib_per_episode_s",
    "dataset_kib_per_episode_s",
    "identity_bytes_per_frame",
)


def test_quick_telemetry_benchmark_writes_costs_and_table(tmp_path, capsys):
    output = tmp_path / "telemetry.json"
    assert main(["bench", "telemetry", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["benchmark"] == "telemetry" and report["quick"] is True
    metrics = report["metrics"]
    assert set(METRICS) <= set(metrics)
    assert all(metrics[key] > 0 for key in METRICS)
    assert report["runs"]["lerobot"]["episodes"] == report["runs"]["hooked"]["episodes"] == 1
    # 500 Hz x (t, seven 6-vectors, flags, gripper) in float64/int64: 360 B per tick
    assert metrics["telemetry_kib_per_episode_s"] == pytest.approx(500 * 360 / 1024, rel=0.05)
    # frame_t (float64) + frame_action and frame_state (7 x float32 each)
    assert metrics["identity_bytes_per_frame"] == 8 + 2 * 7 * 4
    table = capsys.readouterr().out
    assert "add_frame" in table and "ratio" in table and "KiB per episode second" in table
