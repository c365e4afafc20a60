"""The paper's policy study (its Table II and cumulative-success figure) in simulation, one command.

    python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study
    python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study_quick

Stages, each with a progress bar; the first two are cached under ``cache_dir`` by a hash of the
settings that define them (a re-run with the same settings skips them):

1. **Demonstrations** (:mod:`lerobot_ff.experiments.policy_demos`): the scripted operator through
   LeRobot's ``record()``, the same scene seeds (screened: the operator succeeds with both
   controllers) recorded twice, with the position-only controller (the baseline's data) and with
   finite-difference velocity feedforward (the paper's "finite difference" teleoperation), each
   with its 500 Hz telemetry, ``ur_ff`` on lock-step MuJoCo with ``sim_environment_state``. The
   cube's pose is split into ``observation.environment_state``
   (:func:`~lerobot_ff.datasets.environment_state.split_environment_state`); the feedforward
   dataset is converted to the spline action space (``lerobot-ff convert``'s
   :func:`~lerobot_ff.datasets.convert.convert_dataset`). The two recordings run in parallel
   processes (``record()`` paces itself by the wall clock, so each is real time).
2. **Training**: stock ``lerobot-train`` (``python -m lerobot.scripts.lerobot_train``), one run
   per dataset (position, feedforward, spline), the same policy type, hyperparameters and seed.
3. **Rollouts** in lock-step simulation: the checkpoint loaded by LeRobot's ``make_policy``, its
   saved pre/post-processors, ``predict_action`` (``select_action``) each frame, the
   observation built by ``build_dataset_frame`` from the training dataset's features. One list of
   scene seeds (disjoint from the demonstrations') for every row, ``timeout_s`` cutoff. Rows
   (:data:`ROWS`): baseline, finite difference, spline (velocity FF), spline (velocity +
   acceleration FF) and the ablation (the feedforward-trained policy rolled out position-only).

Per trial (units in the names): ``success``, ``completion_time_s``, ``insertion_force_peak_n``,
``transfer_rms_error_m`` and the reference's velocity jumps at chunk seams
(``seam_velocity_jump_mean_mps``, beside ``interior_velocity_jump_mean_mps`` at the other frames).
With a policy there is no operator phase: the *transfer phase* of a rollout is the frames during
which the cube is lifted (its centre more than ``LIFT_M`` above where it lay at the reset) and
not yet in the hole region (the task monitor's ``cube_in_hole_region``), the error of a control
tick |x_d - x| (TCP position, m). The velocity jump at frame k is |xd_d(after) - xd_d(before)|
(linear, m/s) across the first control tick of frame k's action; seams are the frames where the
policy starts a new chunk (every ``n_action_steps`` frames, frame 0 excluded).

The results file (:mod:`lerobot_ff.experiments.results` layout) holds one record per trial with
``controller`` = the row; the ablation's records carry ``welch_alternative: "greater"`` so that
:func:`~lerobot_ff.experiments.stats.summarise` tests it for an increase. ``table_ii.md`` puts
the paper's Table II beside ours; ``lerobot-ff report results.json`` redraws table and plots.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import shutil
import subprocess
import sys
import time
import types
import typing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field, is_dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from lerobot_ff.experiments.episode import (
    BASELINE,
    CONTROLLERS,
    episode_end,
    label,
    send_and_check,
    tracking_rms_m,
)
from lerobot_ff.experiments.failures import failures_table, summarise_failures, trial_fields
from lerobot_ff.experiments.results import RESULTS_FILE

EXPERIMENT = "policy_study"
LIFT_M = 0.02  # m: the cube counts as lifted this far above its resting height
DATASETS = ("position", "finite_difference", "spline")  # the three trainings' data
RECORDED = ("position", "finite_difference")  # controllers of the two recordings (spline: converted)
TABLE_FILE = "table_ii.md"
CACHE_MARK = "ff_stage.json"  # written last into a finished stage's folder: its settings


@dataclass(frozen=True)
class Row:
    """One row of Table II: how the robot tracks (a key of :data:`CONTROLLERS`) and whose policy."""

    controller: str
    dataset: str  # one of DATASETS: the training data of the policy
    welch_alternative: str = "less"  # tested against the baseline for a decrease, or "greater"
    mismatched: bool = False  # the paper's ablation: ur_ff's policy guard is overridden on purpose


ROWS: dict[str, Row] = {
    "position": Row("position", "position"),
    "finite_difference": Row("finite_difference", "finite_difference"),
    "spline_velocity": Row("spline_velocity", "spline"),
    "spline_acceleration": Row("spline_acceleration", "spline"),
    "ablation": Row("position", "finite_difference", "greater", mismatched=True),
}

PAPER_TABLE_II = {  # pi0.5 on the real cell, 20 s cutoff: mean s, variance s^2, N, t, one-tailed p
    "position": (7.35, 1.99, 71, None, None),
    "finite_difference": (6.05, 1.71, 70, -5.70, "< 0.001"),
    "spline_velocity": (7.45, 4.75, 94, 0.32, "0.626"),
    "ablation": (10.01, 6.10, 49, 7.47, "< 0.001"),
}
PAPER_SPLINE_SUCCESS_BY_20_S = 0.792
STUDY_EPISODE_KEYS = (
    "controller",
    "rate_hz",
    "stiffness_n_per_m",
    "mass_kg",
    "seed",
    "success",
    "completion_time_s",
    "transfer_rms_error_m",
    "insertion_force_peak_n",
    "seam_velocity_jump_mean_mps",
)


@dataclass
class PolicyStudyConfig:
    """The whole study. Units: Hz, N/m, kg, s. ``policy`` holds ``--policy.<key>=<value>``
    overrides of lerobot-train for ``policy_type`` (any LeRobot policy type), ``train`` its other
    ``--<key>=<value>`` options (an optimizer and LR schedule instead of the policy's preset, say)."""

    name: str = EXPERIMENT
    # demonstrations
    demonstrations: int = 50
    demo_first_seed: int = 1000  # candidate scene seeds demo_first_seed ..
    demo_candidates: int = 200
    tail_s: float = 1.0  # recorded after the slower controller's completion
    max_demo_s: float | None = None  # cut every demonstration to this (smoke runs only)
    demo_timeout_s: float = 20.0  # the screening's cutoff
    rate_hz: float = 15.0  # action rate = dataset fps = spline knot rate
    stiffness_n_per_m: float = 500.0
    mass_kg: float = 5.0
    operator: dict = field(default_factory=dict)  # other FfScriptedConfig fields of the demonstrations
    # training (lerobot-train)
    policy_type: str = "act"
    policy: dict = field(default_factory=dict)
    train: dict = field(default_factory=dict)
    steps: int = 3000
    batch_size: int = 32
    train_seed: int = 1000
    torch_threads: int = 2
    # rollouts
    rows: list[str] = field(default_factory=lambda: list(ROWS))
    trials: int = 50
    first_seed: int = 0  # rollout scene seeds first_seed .. first_seed + trials - 1
    timeout_s: float = 20.0
    workers: int = 2  # processes for the recordings and the rollouts
    build_missing: bool = True  # record and train what the cache lacks (the probe preset: refuse to)
    # where
    cache_dir: str = "outputs/policy_study/cache"
    output_dir: str = "outputs/policy_study/run"
    progress: bool = True

    def __post_init__(self):
        unknown = [row for row in self.rows if row not in ROWS]
        if unknown or not self.rows:
            raise ValueError(f"rows must be a non-empty list of {list(ROWS)}, got {self.rows}")
        if BASELINE not in self.rows:
            raise ValueError(f"rows must include the baseline {BASELINE!r}: every test is against it")
        for name in ("demonstrations", "trials", "steps", "batch_size", "workers", "torch_threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        demo_seeds = range(self.demo_first_seed, self.demo_first_seed + self.demo_candidates)
        if set(demo_seeds) & set(range(self.first_seed, self.first_seed + self.trials)):
            raise ValueError(
                f"rollout seeds {self.first_seed}..{self.first_seed + self.trials - 1} overlap the "
                f"demonstrations' candidate seeds {demo_seeds.start}..{demo_seeds.stop - 1}: keep them held out"
            )
        if round(self.rate_hz) != self.rate_hz:
            raise ValueError(f"rate_hz is a dataset's fps, an integer; got {self.rate_hz}")
        self.rate_hz, self.timeout_s = float(self.rate_hz), float(self.timeout_s)
        self.stiffness_n_per_m, self.mass_kg = float(self.stiffness_n_per_m), float(self.mass_kg)
        self.policy, self.train, self.operator = dict(self.policy), dict(self.train), dict(self.operator)
        from lerobot_ff.teleoperators.ff_scripted import FfScriptedConfig

        clash = {"rate_hz", "action_space", "seed", "id"} & set(self.operator)
        if clash:
            raise ValueError(f"operator must not set {sorted(clash)}: the study sets them")
        FfScriptedConfig(**self.operator)  # a bad operator option fails here, not after the screening
        owned = {"steps", "batch_size", "seed", "output_dir", "dataset.root", "dataset.repo_id", "job_name"}
        clash = owned & set(flat_options(self.train))
        if clash:
            raise ValueError(f"train must not set {sorted(clash)}: the study sets them")

    def demo_settings(self) -> dict:
        keys = ("demonstrations", "demo_first_seed", "demo_candidates", "tail_s", "max_demo_s")
        keys += ("demo_timeout_s", "rate_hz", "stiffness_n_per_m", "mass_kg")
        settings = {key: getattr(self, key) for key in keys}
        if self.operator:  # only when set: earlier recordings keep their key
            settings["operator"] = dict(self.operator)
        settings["episode_frames"] = "exact"  # not the wall clock's few more (frames_limit)
        return settings

    def train_settings(self, dataset: str) -> dict:
        keys = ("policy_type", "policy", "steps", "batch_size", "train_seed")
        settings = {
            "demos": self.demo_settings(),
            "dataset": dataset,
            **{key: getattr(self, key) for key in keys},
        }
        if self.train:  # absent when empty: checkpoints trained before the option keep their key
            settings["train"] = self.train
        return settings

    def settings(self) -> dict:
        """What defines the results: everything but where they go, the parallelism and the bars."""
        settings = asdict(self)
        for key in ("cache_dir", "output_dir", "progress", "workers", "torch_threads", "build_missing"):
            settings.pop(key)
        return settings


def stage_key(settings: dict) -> str:
    return hashlib.sha1(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:12]


def cached(folder: Path, settings: dict) -> bool:
    """Whether ``folder`` holds a finished stage made with ``settings``."""
    mark = folder / CACHE_MARK
    return mark.exists() and json.loads(mark.read_text()) == settings


def mark_done(folder: Path, settings: dict) -> None:
    (folder / CACHE_MARK).write_text(json.dumps(settings, indent=1, sort_keys=True))


def refuse_to_build(config: PolicyStudyConfig, stage: str, folder: Path) -> None:
    """Raise unless ``config.build_missing``: the stage's cache ``folder`` lacks what it needs."""
    if not config.build_missing:
        raise FileNotFoundError(
            f"no cached {stage} with these settings in {folder} (build_missing=false: the probe runs on "
            "cached checkpoints only); build them with the same settings and build_missing=true"
        )


# --- stage 1: demonstrations ------------------------------------------------------------------------


def repo_id(dataset: str) -> str:
    return f"local/{EXPERIMENT}_{dataset}"


def demonstrations(config: PolicyStudyConfig, log_dir: Path) -> tuple[dict[str, Path], bool]:
    """The three training datasets (``DATASETS`` -> root), recorded unless cached; and whether
    they came from the cache."""
    from lerobot_ff.datasets.convert import convert_dataset
    from lerobot_ff.datasets.environment_state import split_environment_state
    from lerobot_ff.experiments.policy_demos import screen_seeds

    settings = config.demo_settings()
    folder = Path(config.cache_dir) / "datasets" / stage_key(settings)
    roots = {name: folder / name for name in DATASETS}
    if cached(folder, settings):
        return roots, True
    refuse_to_build(config, "demonstrations", folder)
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    demos = screen_seeds(
        range(config.demo_first_seed, config.demo_first_seed + config.demo_candidates),
        RECORDED,
        config.demonstrations,
        config.rate_hz,
        config.stiffness_n_per_m,
        config.mass_kg,
        config.demo_timeout_s,
        config.tail_s,
        config.max_demo_s,
        progress=config.progress,
        operator=config.operator,
    )
    jobs = [
        dict(
            root=folder / f"{name}_raw",
            repo_id=repo_id(name),
            controller=name,
            demonstrations=demos,
            rate_hz=config.rate_hz,
            stiffness_n_per_m=config.stiffness_n_per_m,
            mass_kg=config.mass_kg,
            log=log_dir / f"record_{name}.log",
            progress=config.progress,
            bar_position=position,
            operator=config.operator,
        )
        for position, name in enumerate(RECORDED)
    ]
    recorded = _map(_record, jobs, min(config.workers, len(jobs)))
    (folder / "demonstrations.json").write_text(
        json.dumps(dict(zip(RECORDED, recorded, strict=True)), indent=1)
    )
    for name in RECORDED:
        split_environment_state(folder / f"{name}_raw", roots[name])
        shutil.rmtree(folder / f"{name}_raw")
    convert_dataset(
        repo_id(RECORDED[1]), roots[RECORDED[1]], roots["spline"], output_repo_id=repo_id("spline")
    )
    mark_done(folder, settings)
    return roots, False


def _record(job: dict) -> Path:
    from lerobot_ff.experiments.policy_demos import record_demonstrations

    return record_demonstrations(**job)


def _map(function, jobs: list, workers: int) -> list:
    """``function`` over ``jobs``: in this process with one worker, else in fresh (spawned) processes."""
    if workers <= 1:
        return [function(job) for job in jobs]
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
        return list(pool.map(function, jobs))


# --- stage 2: training ------------------------------------------------------------------------------


def train_command(config: PolicyStudyConfig, dataset: str, root: Path, output_dir: Path) -> list[str]:
    """Stock lerobot-train's command line for one of the three trainings (CPU, no eval, one checkpoint)."""
    import lerobot.policies  # noqa: F401  (registers the policy types)
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.configs.train import TrainPipelineConfig

    command = [
        sys.executable,
        "-m",
        "lerobot.scripts.lerobot_train",
        f"--dataset.repo_id={repo_id(dataset)}",
        f"--dataset.root={root}",
        f"--policy.type={config.policy_type}",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--output_dir={output_dir}",
        f"--job_name={EXPERIMENT}_{dataset}",
        f"--steps={config.steps}",
        f"--batch_size={config.batch_size}",
        f"--seed={config.train_seed}",
        f"--save_freq={config.steps}",
        f"--log_freq={max(1, config.steps // 10)}",
        "--num_workers=0",
        "--wandb.enable=false",
    ]
    policy_class = PreTrainedConfig.get_choice_class(config.policy_type)
    for options in (
        flat_options(config.policy, "policy.", policy_class),
        flat_options(config.train, config_class=TrainPipelineConfig),
    ):
        command += [f"--{key}={_cli(value)}" for key, value in sorted(options.items())]
    return command


def flat_options(options: dict, prefix: str = "", config_class: type | None = None) -> dict:
    """Nested options ``{"optimizer": {"lr": 1e-4}}`` as lerobot-train's dotted ``{"optimizer.lr": 1e-4}``.

    With ``config_class`` (the dataclass the options set), a dict is dotted only where its field
    is itself a config (a dataclass); a mapping field such as a policy's ``normalization_mapping``
    stays whole (draccus takes it as one JSON value). Without it every dict is dotted."""
    hints = typing.get_type_hints(config_class) if config_class is not None else {}
    flat = {}
    for key, value in options.items():
        nested = _config_type(hints[key]) if key in hints else None
        if isinstance(value, dict) and (config_class is None or nested is not None):
            flat.update(flat_options(value, f"{prefix}{key}.", nested))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _config_type(hint) -> type | None:
    """The dataclass a field holds (``X`` or ``X | None``), or None for any other type."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        members = [member for member in typing.get_args(hint) if member is not type(None)]
        hint = members[0] if len(members) == 1 else None
    return hint if isinstance(hint, type) and is_dataclass(hint) else None


def _cli(value) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    return str(value)


def trainings(
    config: PolicyStudyConfig, roots: dict[str, Path], log_dir: Path
) -> tuple[dict[str, Path], list]:
    """``dataset -> pretrained_model`` folder of the three policies, trained unless cached (up to
    ``workers`` lerobot-train processes at a time, ``torch_threads`` threads each); and the
    datasets trained in this run."""
    from tqdm import tqdm

    needed = sorted({ROWS[row].dataset for row in config.rows}, key=DATASETS.index)
    models, pending = {}, []
    threads = str(config.torch_threads)
    env = {**os.environ, "OMP_NUM_THREADS": threads, "MKL_NUM_THREADS": threads, "HF_HUB_OFFLINE": "1"}
    for dataset in needed:
        settings = config.train_settings(dataset)
        folder = Path(config.cache_dir) / "train" / f"{dataset}_{stage_key(settings)}"
        models[dataset] = folder / "run" / "checkpoints" / "last" / "pretrained_model"
        if not cached(folder, settings):
            refuse_to_build(config, f"{dataset} policy", folder)
            pending.append((dataset, folder, settings))
    trained = [dataset for dataset, _, _ in pending]
    bar = tqdm(
        total=len(pending), desc="Training (lerobot-train)", unit="policy", disable=not config.progress
    )
    running: list[tuple[subprocess.Popen, str, Path, dict, Path]] = []
    with bar:
        while pending or running:
            while pending and len(running) < config.workers:
                dataset, folder, settings = pending.pop(0)
                if folder.exists():
                    shutil.rmtree(folder)
                folder.mkdir(parents=True)
                log = log_dir / f"train_{dataset}.log"
                with log.open("w") as out:
                    process = subprocess.Popen(
                        train_command(config, dataset, roots[dataset], folder / "run"),
                        stdout=out,
                        stderr=subprocess.STDOUT,
                        env=env,
                    )
                running.append((process, dataset, folder, settings, log))
            process, dataset, folder, settings, log = running.pop(0)
            if process.wait() != 0:
                for other, *_ in running:
                    other.kill()
                raise RuntimeError(f"lerobot-train of the {dataset} policy failed; see {log}")
            mark_done(folder, settings)
            bar.update()
    return models, trained


# --- stage 3: rollouts ------------------------------------------------------------------------------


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


def rollout(job: RolloutJob) -> list[dict]:
    """The trials of ``job`` (one row, some seeds): one trial record each (module doc)."""
    import torch
    from lerobot.common.control_utils import predict_action
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.datasets import LeRobotDatasetMetadata
    from lerobot.policies import make_policy, make_pre_post_processors
    from lerobot.policies.utils import make_robot_action
    from lerobot.utils.feature_utils import build_dataset_frame

    from lerobot_ff.contracts import ENVIRONMENT_STATE_KEYS
    from lerobot_ff.envs.cube_in_hole import TASK_DESCRIPTION
    from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig

    for name in ("lerobot_ff.robots", "lerobot_ff.teleoperators"):
        logging.getLogger(name).setLevel(logging.WARNING)
    torch.set_num_threads(job.torch_threads)
    row = ROWS[job.row]
    controller = CONTROLLERS[row.controller]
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
    cube_z = ENVIRONMENT_STATE_KEYS[2]
    records = []
    for seed in job.seeds:
        robot = UrFf(
            UrFfConfig(
                backend="mujoco",
                reference_mode=controller.reference_mode,
                acceleration_feedforward=controller.acceleration_feedforward,
                action_fps=job.rate_hz,
                stiffness_translation=job.stiffness_n_per_m,
                mass_translation=job.mass_kg,
                sim_seed=int(seed),
                sim_environment_state=True,
                allow_mismatched_policy=row.mismatched,
                id=EXPERIMENT,
            )
        )
        robot.connect()
        error, transfer, frames = None, [], 0
        try:
            policy.reset()
            preprocessor.reset()
            postprocessor.reset()
            t0 = robot.now()
            robot.start_episode(0, t0)
            wall = time.perf_counter()
            rest_z = None
            for frames in range(1, math.ceil(job.timeout_s * job.rate_hz) + 1):  # noqa: B007
                observation = robot.get_observation()
                rest_z = observation[cube_z] if rest_z is None else rest_z
                start = robot.now() - t0
                if (
                    observation[cube_z] > rest_z + LIFT_M
                    and not robot.driver.task_state()["cube_in_hole_region"]
                ):
                    transfer.append((start, start + 1.0 / job.rate_hz))
                frame = build_dataset_frame(meta.features, observation, prefix="observation")
                action = predict_action(
                    frame,
                    policy,
                    torch.device("cpu"),
                    preprocessor,
                    postprocessor,
                    False,
                    TASK_DESCRIPTION,
                    robot.name,
                )
                over, error = send_and_check(robot, make_robot_action(action, meta.features))
                if over:
                    break
            wall = time.perf_counter() - wall
            task, sim_time, telemetry = episode_end(robot, t0)
            outcome = robot.driver.trial_outcome(force_stopped=error is not None)
        finally:
            robot.disconnect()
        seam, interior = velocity_jumps(telemetry, frames, job.rate_hz, period)
        rms = tracking_rms_m(telemetry, transfer)
        completion = task["completion_time_s"]
        records.append(
            {
                "controller": job.row,
                "rollout_controller": row.controller,
                "trained_on": row.dataset,
                "welch_alternative": row.welch_alternative,
                "rate_hz": job.rate_hz,
                "stiffness_n_per_m": job.stiffness_n_per_m,
                "mass_kg": job.mass_kg,
                "seed": int(seed),
                "timeout_s": job.timeout_s,
                "success": bool(task["success"]),
                "completion_time_s": None if completion is None else float(completion),
                "transfer_rms_error_m": None if math.isnan(rms) else rms,
                "transfer_duration_s": float(sum(end - begin for begin, end in transfer)),
                "insertion_force_peak_n": float(task["insertion_force_peak_n"]),
                "seam_velocity_jump_mean_mps": seam,
                "interior_velocity_jump_mean_mps": interior,
                "chunk_period_frames": period,
                "sim_time_s": float(sim_time),
                "wall_time_s": float(wall),
                "error": error,
                **trial_fields(outcome),
            }
        )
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


# --- the report -------------------------------------------------------------------------------------


def _fmt(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def table_ii(summaries: list[dict]) -> str:
    """Markdown: the paper's Table II columns (completion time mean and variance of successful
    trials, N, Welch t, one-tailed p, significance at 0.05) for ours beside the paper's, plus
    success rate, insertion force peak and transfer RMS."""
    lines = [
        "| row | mean s | variance s² | N | t | p (one-tailed) | p < 0.05 | success | force peak N "
        "(mean / max) | transfer RMS mm | seam jump mm/s | paper: mean, var, N, t, p |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        p = s["welch_p_vs_baseline"]
        direction = "increase" if s.get("welch_alternative") == "greater" else "decrease"
        significant = "–" if p is None else ("yes" if p < 0.05 else "no") + f" ({direction})"
        paper = PAPER_TABLE_II.get(s["controller"])
        paper_text = (
            "–"
            if paper is None
            else f"{paper[0]:.2f}, {paper[1]:.2f}, {paper[2]}, {_fmt(paper[3], '.2f')}, {paper[4] or '–'}"
        )
        seam = s.get("seam_jump_mean_mps")
        rms = s["transfer_rms_mean_m"]
        lines.append(
            f"| {label(s['controller'])} | {_fmt(s['completion_mean_s'], '.2f')} | "
            f"{_fmt(s['completion_var_s2'], '.2f')} | {s['successes']} | {_fmt(s['welch_t_vs_baseline'], '.2f')} | "
            f"{_fmt(p, '.3g')} | {significant} | {s['success_rate']:.0%} ({s['successes']}/{s['episodes']}) | "
            f"{s['force_peak_mean_n']:.1f} / {s['force_peak_max_n']:.1f} | "
            f"{'–' if rms is None else f'{rms * 1e3:.1f}'} | {'–' if seam is None else f'{seam * 1e3:.1f}'} | "
            f"{paper_text} |"
        )
    lines.append(
        f"\nN: successful trials (completion times are theirs). Paper: π0.5 on the real cell; its spline "
        f"policy reached {PAPER_SPLINE_SUCCESS_BY_20_S:.1%} success by 20 s."
    )
    failures = failures_table(summaries)
    if failures is not None:
        lines.append(f"\n{failures}")
    return "\n".join(lines)


def summarise_study(records: list[dict]) -> list[dict]:
    """:func:`~lerobot_ff.experiments.stats.summarise` plus the mean seam jump per row (m/s)."""
    from lerobot_ff.experiments.stats import group_key, summarise

    summaries = summarise(records)
    for summary in summaries:
        key = tuple(summary[k] for k in ("controller", "rate_hz", "stiffness_n_per_m", "mass_kg"))
        jumps = [r["seam_velocity_jump_mean_mps"] for r in records if group_key(r) == key]
        jumps = [j for j in jumps if j is not None]
        summary["seam_jump_mean_mps"] = float(np.mean(jumps)) if jumps else None
        summary["failures"] = summarise_failures([r for r in records if group_key(r) == key])
    return summaries


def is_study(document: dict) -> bool:
    return str(document.get("experiment", "")).startswith(EXPERIMENT)


def write_report(document: dict, output_dir: Path, plots: bool = True) -> dict[str, Path]:
    """``table_ii.md`` and (``plots``) the plots (cumulative success, completion times, seam
    jumps, success by placement) of a study's results document into ``output_dir``; the files by name."""
    from lerobot_ff.experiments.plots import plot_all

    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    table = output_dir / TABLE_FILE
    table.write_text(table_ii(document["summary"]) + "\n")
    files = {"table": table}
    if plots:
        files.update({path.stem: path for path in plot_all(document, output_dir)})
    return files


def run_study(config: PolicyStudyConfig) -> tuple[dict, dict[str, Path]]:
    """The three stages; returns the results document and the files written."""
    from lerobot_ff.benchmarks.report import machine_info
    from lerobot_ff.experiments.results import results_document, write_results

    output_dir = Path(config.output_dir)
    log_dir = output_dir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    timings = {}
    started = time.perf_counter()
    roots, from_cache = demonstrations(config, log_dir)
    timings["demonstrations_s"] = time.perf_counter() - started
    stage = time.perf_counter()
    models, trained = trainings(config, roots, log_dir)
    timings["training_s"] = time.perf_counter() - stage
    stage = time.perf_counter()
    journal = output_dir / "rollouts.jsonl"
    journal.unlink(missing_ok=True)
    records = rollouts(config, rollout_jobs(config, models, roots), journal)
    timings["rollouts_s"] = time.perf_counter() - stage
    timings["wall_time_s"] = time.perf_counter() - started
    episodes = [{"index": index, **record} for index, record in enumerate(records)]
    run = {
        "output_dir": str(output_dir),
        **timings,
        "datasets_from_cache": from_cache,
        "policies_trained": trained,
        "datasets": {name: str(root) for name, root in roots.items()},
        "policies": {name: str(path) for name, path in models.items()},
        "workers": config.workers,
        "load_average": list(os.getloadavg()),
    }
    document = results_document(
        config.name, config.settings(), episodes, summarise_study(episodes), (), machine_info(), None, run
    )
    files = {"results": write_results(document, output_dir / RESULTS_FILE)}
    files.update(write_report(document, output_dir))
    return document, files


# --- the Hydra app ----------------------------------------------------------------------------------


def register_configs() -> None:
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(
        name="policy_study_schema", node=PolicyStudyConfig(output_dir="${hydra:runtime.output_dir}")
    )


def job(cfg) -> None:
    from omegaconf import OmegaConf

    for name in ("lerobot_ff.robots", "lerobot_ff.teleoperators", "OpenGL"):
        logging.getLogger(name).setLevel(logging.WARNING)
    config = PolicyStudyConfig(**OmegaConf.to_container(cfg, resolve=True))
    document, files = run_study(config)
    print(table_ii(document["summary"]))
    run = document["run"]
    print(
        f"\nwall time {run['wall_time_s']:.0f} s (demonstrations {run['demonstrations_s']:.0f} s, "
        f"training {run['training_s']:.0f} s, rollouts {run['rollouts_s']:.0f} s)"
    )
    for kind, path in files.items():
        print(f"{kind:>20}: {path}")


def main() -> None:
    """Hydra entry point (config ``policy_study`` in configs/experiments)."""
    import hydra

    from lerobot_ff.experiments import policy_study

    policy_study.register_configs()
    hydra.main(version_base=None, config_name="policy_study")(policy_study.job)()


if __name__ == "__main__":
    main()


__all__: Sequence[str] = ("PolicyStudyConfig", "ROWS", "run_study", "table_ii", "summarise_study")
