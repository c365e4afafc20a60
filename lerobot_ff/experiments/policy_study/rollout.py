"""Stage 3 of the policy study: rollouts of the trained policies in lock-step simulation.

A job (:class:`RolloutJob`) is one row and a block of scene seeds. Per job the checkpoint is loaded
once (:func:`load_policy`: LeRobot's ``make_policy`` and its saved pre/post-processors); per seed a
fresh ``ur_ff`` on MuJoCo (:func:`study_robot`) runs one trial (:func:`run_trial`: ``predict_action``
each frame on the observation ``build_dataset_frame`` makes from the training dataset's features,
until success, a safety stop or ``timeout_s``), which :func:`trial_record` turns into the results
file's record. :func:`rollouts` runs the jobs, in worker processes when there are several.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from lerobot_ff.envs.cube_in_hole import TASK_DESCRIPTION
from lerobot_ff.experiments.episode import (
    controller_robot_config,
    episode_end,
    send_and_check,
    tracking_rms_m,
)
from lerobot_ff.experiments.failures import trial_fields
from lerobot_ff.experiments.policy_study.config import EXPERIMENT, ROWS, PolicyStudyConfig
from lerobot_ff.robots.ur_ff import UrFf
from lerobot_ff.sim.placement import LIFT_M  # m: the cube counts as lifted this far above its rest


@dataclass(frozen=True)
class RolloutJob:
    row: str
    model: str  # pretrained_model folder
    dataset_root: str  # the training dataset (its features name the observation and action entries)
    seeds: tuple[int, ...]
    rate_hz: float
    stiffness_n_per_m: float
    mass_kg: float
    timeout_s: float
    torch_threads: int
    observation: dict = field(
        default_factory=dict
    )  # ur_ff's observation options (PolicyStudyConfig.observation)


def velocity_jumps(telemetry: dict[str, np.ndarray], frames: int, rate_hz: float, period: int):
    """(mean jump at seams, mean jump at the other frames), m/s: |xd_d| change (linear) across the
    first control tick of each frame's action, seams every ``period`` frames (frame 0 left out);
    None where there is no such frame."""
    t = telemetry["t"]
    velocity = telemetry["xd_d"][:, :3]
    seams, interior = [], []
    for k in range(1, frames):
        i = int(np.searchsorted(t, k / rate_hz - 1e-9))
        if i < 1 or i >= len(t):
            continue
        jump = float(np.linalg.norm(velocity[i] - velocity[i - 1]))
        (seams if k % period == 0 else interior).append(jump)
    return (float(np.mean(seams)) if seams else None, float(np.mean(interior)) if interior else None)


@dataclass
class StudyPolicy:
    """A checkpoint as the rollouts run it: the policy, its saved processors and the training
    dataset's features (which name the observation and action entries)."""

    policy: object
    preprocessor: object
    postprocessor: object
    features: dict
    chunk_period_frames: int  # the policy starts a new chunk every this many frames (n_action_steps)

    def reset(self) -> None:
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    def act(self, observation: dict, robot_name: str) -> dict:
        """The robot action for one frame's observation (``predict_action`` on the CPU)."""
        import torch
        from lerobot.common.control_utils import predict_action
        from lerobot.policies.utils import make_robot_action
        from lerobot.utils.feature_utils import build_dataset_frame

        frame = build_dataset_frame(self.features, observation, prefix="observation")
        action = predict_action(
            frame,
            self.policy,
            torch.device("cpu"),
            self.preprocessor,
            self.postprocessor,
            False,
            TASK_DESCRIPTION,
            robot_name,
        )
        return make_robot_action(action, self.features)


def load_policy(job: RolloutJob) -> StudyPolicy:
    """The job's checkpoint through LeRobot's ``make_policy`` and ``make_pre_post_processors``, on the CPU."""
    # torch and LeRobot's policies load here, in the rollout workers, not when the study starts
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.policies import make_policy, make_pre_post_processors

    meta = LeRobotDatasetMetadata(Path(job.dataset_root).name, root=job.dataset_root)
    policy_config = PreTrainedConfig.from_pretrained(job.model)
    policy_config.pretrained_path = job.model
    policy_config.device = "cpu"
    policy = make_policy(policy_config, ds_meta=meta)
    policy.eval()
    preprocessor, postprocessor = make_pre_post_processors(
        policy_config,
        pretrained_path=job.model,
        preprocessor_overrides={"device_processor": {"device": "cpu"}},
    )
    period = int(getattr(policy_config, "n_action_steps", 1) or 1)
    return StudyPolicy(policy, preprocessor, postprocessor, meta.features, period)


def study_robot(job: RolloutJob, seed: int) -> UrFf:
    """The row's ``ur_ff`` (MuJoCo, lock-step, the cube's pose in the observation) on scene ``seed``."""
    row = ROWS[job.row]
    return UrFf(
        controller_robot_config(
            row.controller,
            job.rate_hz,
            job.stiffness_n_per_m,
            job.mass_kg,
            seed,
            sim_environment_state=True,
            allow_mismatched_policy=row.mismatched,
            id=EXPERIMENT,
            **job.observation,
        )
    )


@dataclass
class Trial:
    """What one rollout measured: frames sent, the transfer phase's intervals (s since the start),
    why the control loop stopped (if it did), and the task monitor's state, times, telemetry and
    placement probe (``MujocoDriver.trial_outcome``) at the end."""

    frames: int
    transfer: list[tuple[float, float]]
    error: str | None
    wall_time_s: float
    task: dict
    sim_time_s: float
    telemetry: dict[str, np.ndarray]
    outcome: dict


def run_trial(robot: UrFf, policy: StudyPolicy, job: RolloutJob) -> Trial:
    """One trial on a connected ``robot``: the policy acts each frame until the cube is through the
    hole, a safety stop, or ``job.timeout_s``. A frame is in the transfer phase when the cube is
    lifted (more than ``LIFT_M`` above where it lay at the start) and not yet in the hole region."""
    policy.reset()
    t0 = robot.now()
    robot.start_episode(0, t0)
    wall = time.perf_counter()
    error, transfer, frames, rest_z = None, [], 0, None
    for frames in range(1, math.ceil(job.timeout_s * job.rate_hz) + 1):  # noqa: B007
        observation = robot.get_observation()
        cube_z = robot.driver.cube_pose()[2]  # m, base frame, as observed (nothing stepped since)
        rest_z = cube_z if rest_z is None else rest_z
        start = robot.now() - t0
        if cube_z > rest_z + LIFT_M and not robot.driver.task_state()["cube_in_hole_region"]:
            transfer.append((start, start + 1.0 / job.rate_hz))
        over, error = send_and_check(robot, policy.act(observation, robot.name))
        if over:
            break
    wall = time.perf_counter() - wall
    task, sim_time, telemetry = episode_end(robot, t0)
    outcome = robot.driver.trial_outcome(force_stopped=error is not None)
    return Trial(frames, transfer, error, wall, task, sim_time, telemetry, outcome)


def trial_record(job: RolloutJob, seed: int, trial: Trial, period: int) -> dict:
    """The results file's record of a trial (the package doc's metrics); ``period``: frames per chunk."""
    row = ROWS[job.row]
    seam, interior = velocity_jumps(trial.telemetry, trial.frames, job.rate_hz, period)
    rms = tracking_rms_m(trial.telemetry, trial.transfer)
    completion = trial.task["completion_time_s"]
    return {
        "controller": job.row,
        "rollout_controller": row.controller,
        "trained_on": row.dataset,
        "welch_alternative": row.welch_alternative,
        "rate_hz": job.rate_hz,
        "stiffness_n_per_m": job.stiffness_n_per_m,
        "mass_kg": job.mass_kg,
        "seed": int(seed),
        "timeout_s": job.timeout_s,
        "success": bool(trial.task["success"]),
        "completion_time_s": None if completion is None else float(completion),
        "transfer_rms_error_m": None if math.isnan(rms) else rms,
        "transfer_duration_s": float(sum(end - begin for begin, end in trial.transfer)),
        "insertion_force_peak_n": float(trial.task["insertion_force_peak_n"]),
        "seam_velocity_jump_mean_mps": seam,
        "interior_velocity_jump_mean_mps": interior,
        "chunk_period_frames": period,
        "sim_time_s": float(trial.sim_time_s),
        "wall_time_s": float(trial.wall_time_s),
        "error": trial.error,
        **trial_fields(trial.outcome),
    }


def rollout(job: RolloutJob) -> list[dict]:
    """The trials of ``job`` (one row, some seeds): one trial record each."""
    import torch

    for name in ("lerobot_ff.robots", "lerobot_ff.teleoperators"):
        logging.getLogger(name).setLevel(logging.WARNING)
    torch.set_num_threads(job.torch_threads)
    policy = load_policy(job)
    records = []
    for seed in job.seeds:
        robot = study_robot(job, seed)
        robot.connect()
        try:
            trial = run_trial(robot, policy, job)
        finally:
            robot.disconnect()
        records.append(trial_record(job, seed, trial, policy.chunk_period_frames))
    return records


def rollout_jobs(
    config: PolicyStudyConfig, models: dict[str, Path], roots: dict[str, Path]
) -> list[RolloutJob]:
    """The rollouts split into blocks of seeds (about four blocks per worker and row)."""
    seeds = list(range(config.first_seed, config.first_seed + config.trials))
    block = max(1, math.ceil(config.trials / (4 * config.workers))) if config.workers > 1 else config.trials
    return [
        RolloutJob(
            row=row,
            model=str(models[ROWS[row].dataset]),
            dataset_root=str(roots[ROWS[row].dataset]),
            seeds=tuple(seeds[i : i + block]),
            rate_hz=config.rate_hz,
            stiffness_n_per_m=config.stiffness_n_per_m,
            mass_kg=config.mass_kg,
            timeout_s=config.timeout_s,
            torch_threads=1 if config.workers > 1 else config.torch_threads,
            observation=config.observation(),
        )
        for row in config.rows
        for i in range(0, len(seeds), block)
    ]


def rollouts(config: PolicyStudyConfig, jobs: list[RolloutJob], journal: Path | None = None) -> list[dict]:
    """Every job's trial records, in job order, a bar over the trials; each finished job's records
    are also appended to ``journal`` (JSON lines) as they come, so a run stopped early leaves them."""
    from concurrent.futures import as_completed

    from tqdm import tqdm

    def keep(records: list[dict]) -> None:
        if journal is not None:
            with journal.open("a") as out:
                out.writelines(json.dumps(record) + "\n" for record in records)

    total = sum(len(job.seeds) for job in jobs)
    bar = tqdm(total=total, desc="Rollouts", unit="trial", disable=not config.progress, file=sys.stdout)
    with bar:
        if config.workers <= 1:
            results = []
            for job in jobs:
                results.append(rollout(job))
                keep(results[-1])
                bar.update(len(job.seeds))
        else:
            with ProcessPoolExecutor(max_workers=config.workers, mp_context=get_context("spawn")) as pool:
                futures = {pool.submit(rollout, job): number for number, job in enumerate(jobs)}
                for future in as_completed(futures):
                    keep(future.result())
                    bar.update(len(jobs[futures[future]].seeds))
                results = [future.result() for future in sorted(futures, key=futures.get)]
    return [record for records in results for record in records]
