"""``lerobot-ff demo --quick``: every artifact it promises exists and the table is printed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


def lerobot_ff_command() -> list[str]:
    script = Path(sys.executable).parent / "lerobot-ff"  # the console script of the install
    return [str(script)] if script.exists() else [sys.executable, "-m", "lerobot_ff.cli"]


@pytest.mark.slow
def test_quick_demo_writes_every_artifact_and_prints_the_table(tmp_path):
    out = tmp_path / "demo"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    done = subprocess.run(
        [*lerobot_ff_command(), "demo", "--quick", "--output-dir", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    stdout = done.stdout
    for label in (
        "position only (baseline)",
        "finite-difference velocity FF",
        "spline, velocity FF",
        "spline, velocity + acceleration FF",
    ):
        assert label in stdout
    assert "transfer RMS mm" in stdout and "force peak N" in stdout and "success" in stdout
    assert f"Everything is in {out}" in stdout

    experiments = out / "experiments"
    results = json.loads((experiments / "results.json").read_text())
    assert len(results["episodes"]) == 4 * 2  # 4 controllers x 2 seeds (--quick)
    assert {s["controller"] for s in results["summary"]} == {
        "position",
        "finite_difference",
        "spline_velocity",
        "spline_acceleration",
    }
    for name in ("completion_times.png", "cumulative_success.png", "tracking_traces.png"):
        assert (experiments / name).read_bytes()[:4] == b"\x89PNG"
    assert (experiments / "tracking.rrd").stat().st_size > 10_000
    for path in (
        experiments / "results.json",
        experiments / "tracking.rrd",
        out / "dataset",
        out / "dataset_bspline",
    ):
        assert str(path) in stdout  # the demo says where everything is

    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_ff.datasets import read_provenance

    source = LeRobotDataset("lerobot_ff/demo_cube_in_hole", root=out / "dataset")
    assert source.num_episodes == 2 and source.fps == 15
    # exactly the frames asked for (2 episodes of 4 s at 15 fps), whatever the wall clock did
    frames_per_episode = np.bincount(np.asarray(source.hf_dataset["episode_index"]))
    assert frames_per_episode.tolist() == [60, 60] and "frames short" not in stdout
    # one record() call, trials in a row: episode 1 goes on where episode 0 stopped, no reset between
    episodes = np.asarray(source.hf_dataset["episode_index"])
    states = np.stack([source.hf_dataset[i]["observation.state"].numpy() for i in range(source.num_frames)])
    boundary = int(np.argmax(episodes == 1))
    assert np.linalg.norm(states[boundary, :3] - states[boundary - 1, :3]) < 0.05  # m, one frame apart
    assert np.linalg.norm(states[boundary, :3] - states[0, :3]) > 0.1  # m, not back at home
    assert "observation.images.front" in source.features
    logs = sorted((out / "dataset" / "meta" / "ff_telemetry").glob("episode_*.npz"))
    assert [p.name for p in logs] == ["episode_000000.npz", "episode_000001.npz"]
    converted = LeRobotDataset("lerobot_ff/demo_cube_in_hole_bspline", root=out / "dataset_bspline")
    assert converted.num_frames == source.num_frames
    provenance = read_provenance(out / "dataset_bspline")
    assert provenance["action_space"] == "bspline" and provenance["fit_source"] == "telemetry"
    source_actions = np.stack([source.hf_dataset[i]["action"].numpy() for i in range(source.num_frames)])
    spline_actions = np.stack(
        [converted.hf_dataset[i]["action"].numpy() for i in range(converted.num_frames)]
    )
    assert not np.allclose(source_actions[:, :6], spline_actions[:, :6])  # control points, not poses
    np.testing.assert_allclose(source_actions[:, :3], spline_actions[:, :3], atol=0.05)  # but close to them
