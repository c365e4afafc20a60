"""benchmarks/gpu_pi05.py runs end to end on the CPU with the tiny π0.5 put in place from the test
side (tests/helpers/tiny_pi05.py's launcher runs the script under the shrink; the script imports
nothing of tests/): a training step, chunk predictions with and without RTC guidance, and the stock
rtc and ff_rtc rollouts in the real-time simulation."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers.tiny_pi05 import (
    IMAGE_SIZE,
    INFERENCE_STEPS,
    TOKENIZER_MAX_LENGTH,
    install_stand_in_tokenizer,
)

REPO = Path(__file__).resolve().parents[2]
TINY = [  # the sizes the tiny checkpoints use, on the CPU in float32
    "--device=cpu",
    "--dtype=float32",
    f"--image-size={IMAGE_SIZE}",
    f"--inference-steps={INFERENCE_STEPS}",
    f"--tokenizer-max-length={TOKENIZER_MAX_LENGTH}",
    "--no-gradient-checkpointing",
    "--batch-size=2",
]

pytestmark = pytest.mark.slow


def run_script(tmp_path: Path, *args: str, hub: Path, shrink: bool = True) -> subprocess.CompletedProcess:
    """The script in a process of its own, under the tiny π0.5 launcher when ``shrink``."""
    env = {
        **os.environ,
        "HF_HUB_OFFLINE": "1",
        "MUJOCO_GL": "egl",
        "HF_HUB_CACHE": str(hub),
        "PYTHONPATH": os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])),
    }
    launcher = [sys.executable, "-m", "tests.helpers.tiny_pi05", "run"] if shrink else [sys.executable]
    return subprocess.run(
        [*launcher, str(REPO / "benchmarks" / "gpu_pi05.py"), *args],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        timeout=500,
    )


def test_gpu_pi05_script_runs_tiny_on_the_cpu(tmp_path):
    output = tmp_path / "gpu_pi05.json"
    hub = tmp_path / "hub"
    install_stand_in_tokenizer(hub)
    args = ["--output", str(output), "--sim-seconds", "6", "--train-steps", "1", "--repeats", "1"]
    proc = run_script(tmp_path, *TINY, *args, hub=hub)
    assert proc.returncode == 0, proc.stdout[-4000:]
    report = json.loads(output.read_text())
    assert 1e5 < report["parameters"] < 1e6  # the shrink was in place: the full size is ~4.1e9
    assert report["image_resolution"] == [IMAGE_SIZE, IMAGE_SIZE]
    assert report["num_inference_steps"] == INFERENCE_STEPS
    assert report["training"]["train_step_median_s"] > 0
    assert report["inference"]["predict_chunk_rtc_median_s"] > 0
    stock, ours = report["rollouts"]["rtc"], report["rollouts"]["ff_rtc"]
    assert stock["chunks"] >= 1 and ours["chunks"] >= 2
    assert ours["first_chunk_skip"] == 0 and ours["merges_skipping_other_than_consumed"] == 0
    assert stock["first_chunk_skip"] > 0  # LeRobot 0.6.1 drops the cold first chunk's first actions
    assert ours["acceleration_jump_ticks"] == 0


def test_gpu_pi05_script_without_the_tokenizer_says_how_to_get_it(tmp_path):
    output = tmp_path / "gpu_pi05.json"
    # the check comes before any model is built: no shrink needed (it would cost a π0.5 import)
    proc = run_script(tmp_path, *TINY, "--output", str(output), hub=tmp_path / "empty_hub", shrink=False)
    assert proc.returncode != 0 and not output.exists()
    assert "google/paligemma-3b-pt-224" in proc.stdout and "hf download" in proc.stdout, proc.stdout[-2000:]
