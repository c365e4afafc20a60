"""benchmarks/gpu_pi05.py runs end to end in its --tiny CPU mode: a training step, chunk predictions
with and without RTC guidance, and the stock rtc and ff_rtc rollouts in the real-time simulation."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


def test_gpu_pi05_script_runs_tiny_on_the_cpu(tmp_path):
    output = tmp_path / "gpu_pi05.json"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}  # no tests/ on its path
    args = ["--tiny", "--output", str(output), "--sim-seconds", "6", "--train-steps", "1", "--repeats", "1"]
    proc = subprocess.run(
        [sys.executable, str(REPO / "benchmarks" / "gpu_pi05.py"), *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=500,
    )
    assert proc.returncode == 0, proc.stdout[-4000:]
    report = json.loads(output.read_text())
    assert report["tiny"] is True and 1e5 < report["parameters"] < 1e6
    assert report["training"]["train_step_median_s"] > 0
    assert report["inference"]["predict_chunk_rtc_median_s"] > 0
    stock, ours = report["rollouts"]["rtc"], report["rollouts"]["ff_rtc"]
    assert stock["chunks"] >= 1 and ours["chunks"] >= 2
    assert ours["first_chunk_skip"] == 0 and ours["merges_skipping_other_than_consumed"] == 0
    assert stock["first_chunk_skip"] > 0  # LeRobot 0.6.1 drops the cold first chunk's first actions
    assert ours["acceleration_jump_ticks"] == 0
