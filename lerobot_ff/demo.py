"""``lerobot-ff demo``: the whole story in simulation, on the CPU, in a few minutes.

1. Experiments: the scripted operator at 15 Hz does the cube-in-hole task with each controller
   (position-only baseline, finite-difference velocity feedforward, spline with velocity
   feedforward, spline with velocity and acceleration feedforward) at the same stiffness,
   ``--seeds`` episodes each, in lock-step. Prints the table (success rate, completion time, transfer-
   phase RMS tracking error, insertion force peak, Welch's t-test against the baseline); writes
   ``results.json``, PNG plots and a Rerun recording of reference vs measured trajectories.
2. Recording: a small LeRobot dataset through LeRobot's own ``lerobot-record`` entry point
   (``lerobot.scripts.lerobot_record.record``, one call for all episodes, as ``lerobot-record
   --dataset.num_episodes=N`` records) with robot ``ur_ff`` (MuJoCo backend) and teleoperator
   ``ff_scripted`` doing trials in a row, the robot's control-rate telemetry saved into the dataset.
3. Conversion of that dataset to the spline action space (``lerobot-ff convert``).

Everything goes under ``--output-dir`` (default ``outputs/demo/<timestamp>``).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from tqdm import tqdm

from lerobot_ff.contracts import TELEMETRY_DIR
from lerobot_ff.datasets.convert import convert_dataset
from lerobot_ff.envs.sim_robot import sim_robot_config
from lerobot_ff.experiments.recording import episode_frames, record_config, record_exactly
from lerobot_ff.experiments.report import report
from lerobot_ff.experiments.stats import format_table
from lerobot_ff.experiments.sweep import SweepConfig, run_sweep
from lerobot_ff.teleoperators.ff_scripted import FfScriptedConfig

RATE_HZ = 15.0  # operator's reference update rate = action rate = dataset fps
STIFFNESS_N_PER_M = 500.0
MASS_KG = 5.0
REPO_ID = "lerobot_ff/demo_cube_in_hole"


@dataclass(frozen=True)
class DemoSize:
    """How much the demo does: seeds per controller, recorded episodes of ``episode_time_s`` s, and
    the recording's camera (width, height) px."""

    seeds: int
    episodes: int
    episode_time_s: float
    camera_size: tuple[int, int]


FULL = DemoSize(seeds=20, episodes=3, episode_time_s=8.0, camera_size=(160, 120))
QUICK = DemoSize(seeds=2, episodes=2, episode_time_s=4.0, camera_size=(64, 48))


def run(args: argparse.Namespace) -> int:
    size = QUICK if args.quick else FULL
    seeds = size.seeds if args.seeds is None else args.seeds
    if seeds < 1 or args.workers < 1:
        print(f"lerobot-ff demo: --seeds and --workers must be >= 1, got {seeds} and {args.workers}")
        return 2
    if args.workers > 1 and importlib.util.find_spec("hydra_plugins.hydra_joblib_launcher") is None:
        print(
            "lerobot-ff demo: --workers needs hydra-joblib-launcher: pip install 'lerobot_robot_ff[launchers]'"
        )
        return 2
    output_dir = args.output_dir or Path("outputs/demo") / datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    if output_dir.exists() and any(output_dir.iterdir()):
        print(f"lerobot-ff demo: {output_dir} exists and is not empty; choose another --output-dir")
        return 2
    started = time.perf_counter()
    files = run_demo(output_dir, seeds, size, args.workers)
    print(f"\nDone in {time.perf_counter() - started:.0f} s. Everything is in {output_dir}:")
    for kind, path in files.items():
        print(f"  {kind:<22} {path}")
    print(f"Open the Rerun recording with: rerun {files['rerun']}")
    return 0


def run_demo(output_dir: Path, seeds: int, size: DemoSize, workers: int) -> dict[str, Path]:
    """The three steps of the module doc; returns every artifact's path by name."""
    print(
        f"[1/3] Experiments: scripted operator at {RATE_HZ:g} Hz, K = {STIFFNESS_N_PER_M:g} N/m, "
        f"{seeds} seeds per controller, lock-step MuJoCo"
    )
    sweep = SweepConfig(
        name="demo",
        rates_hz=[RATE_HZ],
        stiffness_n_per_m=[STIFFNESS_N_PER_M],
        mass_kg=MASS_KG,
        seeds=seeds,
        output_dir=str(output_dir / "experiments"),
    )
    document, files = run_sweep(sweep) if workers == 1 else run_sweep_on_joblib(sweep, workers)
    print(format_table(document["summary"]))

    dataset_root = output_dir / "dataset"
    print(
        f"\n[2/3] Recording {size.episodes} episodes of {size.episode_time_s:g} s with lerobot-record's record() "
        f"in one call (robot ur_ff mujoco, teleop ff_scripted, {RATE_HZ:g} fps, trials in a row)"
    )
    log = output_dir / "record.log"
    print(f"      (LeRobot's and the video encoder's log: {log})")
    dataset = record_dataset(dataset_root, size, log)
    telemetry = sorted((dataset_root / TELEMETRY_DIR).glob("episode_*.npz"))
    print(
        f"      {dataset.num_episodes} episodes, {dataset.num_frames} frames, {len(telemetry)} telemetry logs"
    )
    asked = size.episodes * round(size.episode_time_s * RATE_HZ)
    if dataset.num_frames < asked:
        print(
            f"      {asked - dataset.num_frames} frames short of {asked}: this CPU did not keep up with real time"
        )

    converted_root = output_dir / "dataset_bspline"
    print("\n[3/3] Converting the dataset to the spline action space")
    provenance = convert(dataset_root, converted_root)
    worst = max(max(episode["rms"]) for episode in provenance["episodes"].values())
    print(f"      fit on {provenance['fit_source']}, largest per-dimension RMS residual {worst:.2g}")
    return {
        **{name: Path(path) for name, path in files.items()},
        "record_log": log,
        "dataset": dataset_root,
        "telemetry": dataset_root / TELEMETRY_DIR,
        "dataset_bspline": converted_root,
    }


def run_sweep_on_joblib(sweep, workers: int) -> tuple[dict, dict[str, Path]]:
    """``sweep`` as the Hydra app's multirun on the joblib launcher, ``workers`` jobs at a time (a
    shard per controller and block of seeds, at least ``workers`` shards), merged by ``report``."""
    blocks = math.ceil(workers / len(sweep.controllers))
    command = [
        sys.executable,
        "-m",
        "lerobot_ff.experiments.sweep",
        "--multirun",
        "hydra/launcher=joblib",
        f"hydra.launcher.n_jobs={workers}",
        f"hydra.sweep.dir={sweep.output_dir}",
        f"name={sweep.name}",
        f"rates_hz={sweep.rates_hz}",
        f"stiffness_n_per_m={sweep.stiffness_n_per_m}",
        f"mass_kg={sweep.mass_kg}",
        f"seeds={sweep.seeds}",
        f"seeds_per_shard={math.ceil(sweep.seeds / blocks)}",
    ]
    subprocess.run(command, check=True)
    document, files = report(Path(sweep.output_dir))
    return document, files


def record_dataset(root: Path, size: DemoSize, log: Path):
    """Record with LeRobot's ``record`` (what ``lerobot-record`` runs), frames counted on a progress
    bar; what LeRobot and the video encoder print goes to the file ``log``.

    One ``record`` call records every episode, back to back on one simulation that is never reset
    (no reset time: the scene resets itself). The operator inserts the cube, the cone drops it at a
    random place beside the fixture, and the operator picks it from there and inserts it again,
    every 7-9 s with finite-difference feedforward: each 8 s episode holds one insertion.
    Lock-step (each ``send_action`` advances one frame of simulation) makes the dataset
    reproducible and leaves the simulation still while LeRobot saves an episode; each episode has
    exactly its ``episode_time_s * fps`` frames (:func:`~lerobot_ff.experiments.recording.record_exactly`)."""
    config = recording_config(root, size)
    frames = size.episodes * episode_frames(config)
    with tqdm(total=frames, desc="Recording", unit="frame", file=sys.stdout) as bar:
        return record_exactly(config, log=log, robot_observation_processor=_counting_pipeline(bar))


def recording_config(root: Path, size: DemoSize):
    """lerobot-record's configuration (:func:`~lerobot_ff.experiments.recording.record_config`):
    ``size.episodes`` episodes in a row, seed 0, the front camera."""
    robot = sim_robot_config(
        reference_mode="finite_difference",
        action_fps=RATE_HZ,
        stiffness_translation=STIFFNESS_N_PER_M,
        mass_translation=MASS_KG,
        sim_cameras={"front": size.camera_size},
        sim_seed=0,
        telemetry_dir=str(root / TELEMETRY_DIR),
        id="demo",
    )
    teleop = FfScriptedConfig(rate_hz=RATE_HZ, seed=0, id="demo")
    return record_config(
        root, REPO_ID, robot, teleop, episodes=size.episodes, episode_time_s=size.episode_time_s
    )


def _counting_pipeline(bar):
    """LeRobot's default (identity) observation pipeline, plus a step that ticks ``bar`` per frame."""
    # LeRobot's processor pipeline loads here, not at the top: 7.9 s of import (measured with -X
    # importtime after `import lerobot_ff`), and `lerobot-ff` imports this module for every command.
    from lerobot.processor import IdentityProcessorStep, RobotProcessorPipeline
    from lerobot.processor.converters import observation_to_transition, transition_to_observation

    class CountFrames(IdentityProcessorStep):
        def __call__(self, transition):
            bar.update()
            return transition

    return RobotProcessorPipeline(
        steps=[CountFrames()], to_transition=observation_to_transition, to_output=transition_to_observation
    )


def convert(root: Path, output_root: Path) -> dict:
    return convert_dataset(repo_id=REPO_ID, root=root, output_root=output_root)
