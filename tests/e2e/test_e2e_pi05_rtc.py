"""π0.5 with Real-Time Chunking end to end, through the stock CLIs: ``lerobot-train`` fine-tunes the
tiny π0.5 (tests/helpers/tiny_pi05.py, as ``policy.pretrained_path``) for a few steps on the session's
small simulation recording converted to splines, with configs/lerobot/train_pi05_spline.yaml; then
``lerobot-rollout`` runs it with sim_rollout_pi05_rtc_spline.yaml in real-time simulation for a few
seconds, once with ``--inference.type=ff_rtc`` and once with the stock ``rtc``.

The spline reference in the telemetry must stay C2 across the chunk seams: its jerk, piecewise
constant between knots, is at every control tick within the range of the ticks beside it (a jump
of the acceleration would show as one tick's jerk hundreds of times its neighbours').
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from lerobot_ff.benchmarks.seams import jerk_outliers
from tests.helpers.cli import CONFIGS, run_cli
from tests.helpers.tiny_pi05 import (
    IMAGE_SIZE,
    INFERENCE_STEPS,
    TOKENIZER_MAX_LENGTH,
    make_tiny_pi05_checkpoint,
)

pytestmark = pytest.mark.slow

TRAIN_STEPS = 2
ROLLOUT_S = 6.0
QUEUE_THRESHOLD = 40  # actions: a chunk every ~10 executed actions, so a few seconds see several seams
TINY_CONFIG = (  # the tiny checkpoint's settings, which the YAML's policy.type=pi05 would reset
    f"--policy.image_resolution=[{IMAGE_SIZE}, {IMAGE_SIZE}]",
    f"--policy.num_inference_steps={INFERENCE_STEPS}",
    f"--policy.tokenizer_max_length={TOKENIZER_MAX_LENGTH}",
)


@pytest.fixture(scope="module")
def trained(sim_dataset, tmp_path_factory):
    """(fine-tuned pretrained_model dir, hub cache, work dir)."""
    from tests.helpers.sim_dataset import CAMERA_SIZE

    work = tmp_path_factory.mktemp("pi05_rtc")
    base = make_tiny_pi05_checkpoint(work, cameras={"front": CAMERA_SIZE})
    hub = work / "hub"
    output = work / "train"
    run_cli(
        "lerobot-train",
        f"--config_path={CONFIGS / 'train_pi05_spline.yaml'}",
        f"--dataset.repo_id={sim_dataset.bspline_repo_id}",
        f"--dataset.root={sim_dataset.bspline_root}",
        f"--policy.pretrained_path={base}",
        "--policy.device=cpu",
        "--policy.dtype=float32",
        "--policy.gradient_checkpointing=false",
        *TINY_CONFIG,
        f"--steps={TRAIN_STEPS}",
        "--batch_size=2",
        "--num_workers=0",
        f"--save_freq={TRAIN_STEPS}",
        "--log_freq=1",
        f"--output_dir={output}",
        cwd=work,
        tiny_pi05_hub=hub,
    )
    model = output / "checkpoints" / "last" / "pretrained_model"
    assert (model / "model.safetensors").is_file()
    return model, hub, work


@pytest.mark.parametrize("engine", ["ff_rtc", "rtc"])
def test_rollout_of_the_fine_tuned_pi05_keeps_the_spline_reference_c2_across_seams(trained, engine):
    model, hub, work = trained
    telemetry = work / f"telemetry_{engine}"
    output = run_cli(
        "lerobot-rollout",
        f"--config_path={CONFIGS / 'sim_rollout_pi05_rtc_spline.yaml'}",
        f"--policy.path={model}",
        f"--inference.type={engine}",
        f"--inference.queue_threshold={QUEUE_THRESHOLD}",
        "--device=cpu",
        f"--duration={ROLLOUT_S}",
        "--robot.sim_cameras={front: [64, 48]}",
        "--robot.sim_seed=0",
        f"--robot.telemetry_dir={telemetry}",
        "--robot.workspace_min_m=[-0.9, -0.9, 0.25]",  # a barely trained policy: stay above the fixture
        "--return_to_initial_position=false",
        cwd=work,
        timeout_s=400.0,
        tiny_pi05_hub=hub,
    )
    assert "Rollout finished" in output
    if engine == "ff_rtc":
        summary = re.search(
            r"ff_rtc: (\d+) chunks merged, (\d+) executed; first skip (\d+); "
            r"skip = consumed for every chunk: (\w+)",
            output,
        )
        assert summary, output[-3000:]
        merged, executed, first_skip, skips_match = summary.groups()
        assert int(executed) >= 3, summary.group(0)  # at least two seams executed
        assert (first_skip, skips_match) == ("0", "True")
    (log,) = telemetry.glob("*.npz")
    data = np.load(log)
    t, x_d, xdd_d = data["t"], data["x_d"], data["xdd_d"]
    moved = np.linalg.norm(x_d[:, :3] - x_d[0, :3], axis=1).max()
    assert moved > 1e-3, moved  # m: the policy moved the reference
    jumped = xdd_d[:, :3].copy()
    jumped[len(t) // 2 :] += 0.01  # m/s^2: the check sees a jump of this size
    assert jerk_outliers(t, jumped)[0] > 0
    outliers, ratio = jerk_outliers(t, xdd_d[:, :3])
    assert outliers == 0, (
        f"{outliers} ticks with an acceleration jump (worst {ratio:.1f}x the neighbours' range)"
    )


def test_training_without_the_base_weights_stops_with_what_is_missing(sim_dataset, tmp_path):
    """train_pi05_pose.yaml fine-tunes lerobot/pi05_base: with an empty hub cache offline, stock
    lerobot-train stops at the preflight instead of training a randomly initialised pi0.5."""
    with pytest.raises(AssertionError) as failure:
        run_cli(
            "lerobot-train",
            f"--config_path={CONFIGS / 'train_pi05_pose.yaml'}",
            f"--dataset.repo_id={sim_dataset.repo_id}",
            f"--dataset.root={sim_dataset.root}",
            "--policy.device=cpu",
            "--policy.dtype=float32",
            *TINY_CONFIG,
            "--steps=1",
            "--num_workers=0",
            f"--output_dir={tmp_path / 'train'}",
            cwd=tmp_path,
            tiny_pi05_hub=tmp_path / "empty_hub",  # the shrink too: nothing full-size is ever built
        )
    message = str(failure.value)
    assert "Pi05PreflightError" in message and "lerobot/pi05_base/model.safetensors not found" in message
    assert "hf download lerobot/pi05_base" in message
    assert not (tmp_path / "train" / "checkpoints").exists()
