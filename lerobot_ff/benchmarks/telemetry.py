"""``lerobot-ff bench telemetry``: what the per-episode 500 Hz log costs a recording, in time and size.

A real ``LeRobotDataset`` is recorded as lerobot-record records it (observation, action,
``add_frame``; ``save_episode``), by the ``ur_ff`` robot on MuJoCo in lock-step, driven by the
``ff_scripted`` operator at 15 Hz, with one 320 x 240 camera (the settings of
``configs/lerobot/sim_record.yaml``). Episodes alternate between LeRobot's own ``add_frame`` /
``save_episode`` (the baseline: the methods the dataset hooks wrap, called unwrapped, so the robot
hears of nothing) and the hooked ones (the robot keeps each frame's identity and writes the
episode's log at ``save_episode``), after one untimed episode of each. Reported: the median ``add_frame`` time and mean
``save_episode`` time of both and their ratios, and the bytes per episode second of the logs
(``meta/ff_telemetry``) beside those of the rest of the dataset (data, videos, metadata).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from lerobot_ff.benchmarks.report import machine_info, write_report

FPS = 15
CAMERA_SIZE = (320, 240)  # px, width x height
TASK = "insert the cube"


def _folder_bytes(folder: Path) -> int:
    return sum(path.stat().st_size for path in folder.rglob("*") if path.is_file())


WARMUP_EPISODES = 2  # one of each kind first, not timed (the first episode pays LeRobot's cold start)


def record(root: Path, episodes: int, episode_s: float) -> dict:
    """Record ``WARMUP_EPISODES`` + ``episodes`` of ``episode_s`` s, baseline and hooked alternately;
    the timings (s) of all but the warm-up."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.utils.feature_utils import build_dataset_frame, hw_to_dataset_features

    from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
    from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig

    robot = UrFf(
        UrFfConfig(
            backend="mujoco",
            reference_mode="finite_difference",
            interpolation="linear",
            action_fps=FPS,
            sim_cameras={"front": CAMERA_SIZE},
            sim_seed=0,
            id="bench",
        )
    )
    teleop = FfScripted(FfScriptedConfig(rate_hz=FPS, id="bench"))
    teleop.connect()
    robot.connect()  # installs the dataset hooks
    timings = {name: {"add_frame_s": [], "save_episode_s": [], "frames": 0} for name in ("lerobot", "hooked")}
    try:
        features = {
            **hw_to_dataset_features(robot.action_features, "action"),
            **hw_to_dataset_features(robot.observation_features, "observation"),
        }
        dataset = LeRobotDataset.create(
            "bench/telemetry", fps=FPS, features=features, root=root, robot_type=robot.name
        )
        for episode in range(WARMUP_EPISODES + episodes):
            name = "lerobot" if episode % 2 == 0 else "hooked"
            timed = episode >= WARMUP_EPISODES
            add_frame, save_episode = LeRobotDataset.add_frame, LeRobotDataset.save_episode
            if name == "lerobot":
                add_frame, save_episode = add_frame.__wrapped__, save_episode.__wrapped__
            for _ in range(round(episode_s * FPS)):
                observation = robot.get_observation()
                action = robot.send_action(teleop.get_action())
                frame = {
                    **build_dataset_frame(dataset.features, observation, prefix="observation"),
                    **build_dataset_frame(dataset.features, action, prefix="action"),
                    "task": TASK,
                }
                start = time.perf_counter()
                add_frame(dataset, frame)
                if timed:
                    timings[name]["add_frame_s"].append(time.perf_counter() - start)
                    timings[name]["frames"] += 1
            start = time.perf_counter()
            save_episode(dataset)
            if timed:
                timings[name]["save_episode_s"].append(time.perf_counter() - start)
        dataset.finalize()
    finally:
        robot.disconnect()
        teleop.disconnect()
    return timings


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
    from lerobot_ff.contracts import TELEMETRY_DIR, TELEMETRY_FRAME_FIELDS

    episodes, episode_s = (2, 2.0) if quick else (8, 10.0)
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder) / "dataset"
        timings = record(root, episodes, episode_s)
        logs = sorted((root / TELEMETRY_DIR).glob("*.npz"))
        log_bytes = sum(path.stat().st_size for path in logs)
        with np.load(logs[0]) as log:
            identity_bytes = sum(log[name].nbytes for name in TELEMETRY_FRAME_FIELDS if name in log.files)
            identity_frames = len(log["frame_t"])
        dataset_bytes = _folder_bytes(root) - _folder_bytes(root / TELEMETRY_DIR)
    logged_s = len(logs) * episode_s  # the hooked episodes, warm-up included
    summary = {
        name: {
            "add_frame_median_us": float(np.median(t["add_frame_s"]) * 1e6),
            "save_episode_mean_ms": float(np.mean(t["save_episode_s"]) * 1e3),
            "episodes": len(t["save_episode_s"]),
        }
        for name, t in timings.items()
    }
    lerobot, hooked = summary["lerobot"], summary["hooked"]
    metrics = {
        "add_frame_median_us_lerobot": lerobot["add_frame_median_us"],
        "add_frame_median_us_hooked": hooked["add_frame_median_us"],
        "add_frame_ratio": hooked["add_frame_median_us"] / lerobot["add_frame_median_us"],
        "save_episode_mean_ms_lerobot": lerobot["save_episode_mean_ms"],
        "save_episode_mean_ms_hooked": hooked["save_episode_mean_ms"],
        "save_episode_ratio": hooked["save_episode_mean_ms"] / lerobot["save_episode_mean_ms"],
        "telemetry_kib_per_episode_s": log_bytes / logged_s / 1024,
        "dataset_kib_per_episode_s": dataset_bytes / ((WARMUP_EPISODES + episodes) * episode_s) / 1024,
        "identity_bytes_per_frame": identity_bytes / identity_frames,
    }
    report = {
        "benchmark": "telemetry",
        "quick": quick,
        "settings": {
            "fps": FPS,
            "control_rate_hz": 500.0,
            "camera_size": list(CAMERA_SIZE),
            "episodes": episodes,
            "episode_s": episode_s,
            "simulation": "lock-step MuJoCo, ff_scripted operator, finite_difference linear",
        },
        "baseline": "LeRobot's own add_frame / save_episode (the unwrapped methods), alternate episodes",
        "machine": machine_info(),
        "runs": summary,
        "metrics": metrics,
    }
    print(f"{'':>10} {'add_frame us':>13} {'save_episode ms':>16}")
    for name, run in summary.items():
        print(f"{name:>10} {run['add_frame_median_us']:>13.1f} {run['save_episode_mean_ms']:>16.1f}")
    print(f"{'ratio':>10} {metrics['add_frame_ratio']:>13.2f} {metrics['save_episode_ratio']:>16.2f}")
    print(
        f"telemetry {metrics['telemetry_kib_per_episode_s']:.0f} KiB per episode second beside "
        f"{metrics['dataset_kib_per_episode_s']:.0f} KiB of the dataset itself; the episode identity "
        f"{metrics['identity_bytes_per_frame']:.0f} B per frame"
    )
    write_report(report, output)
    return 0
