"""The policy study's configuration, its rows and the cache of its stages.

A stage's folder is named by a hash of the settings that define it (:func:`stage_key`) and marked
finished (:func:`mark_done`) last, so a re-run with the same settings skips it (:func:`cached`).
"""

from __future__ import annotations

import hashlib
import json
import types
import typing
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from pathlib import Path

from lerobot_ff.contracts import ENVIRONMENT_STATE_KEYS, HOLE_FRAME_STATE_KEYS
from lerobot_ff.envs.sim_robot import sim_robot_config
from lerobot_ff.experiments.episode import BASELINE
from lerobot_ff.robots.ur_ff import UrFfConfig

EXPERIMENT = "policy_study"
DATASETS = ("position", "finite_difference", "spline")  # the three trainings' data
RECORDED = ("position", "finite_difference")  # controllers of the two recordings (spline: converted)
CACHE_MARK = "ff_stage.json"  # written last into a finished stage's folder: its settings


# train_reader -> the module lerobot-train runs as: stock, or with the dataset's frames from memory
TRAIN_READERS = {"stock": "lerobot.scripts.lerobot_train", "memory": "lerobot_ff.training"}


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


OBSERVATION_OPTIONS = ("observe_wrench", "observe_reference", "sim_environment_frame")
OBSERVATION_DEFAULTS = {
    option.name: option.default for option in fields(UrFfConfig) if option.name in OBSERVATION_OPTIONS
}
"""The study's ur_ff observation options and their defaults (UrFfConfig's: today's observation)."""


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
    # what the policy sees beside the TCP pose, the gripper and the cube (ur_ff's options, in the
    # demonstrations and the rollouts): the conditioned wrench (fx.N .. tz.Nm) and the reference pose
    # (x_d.pos .. rz_d.pos) in observation.state, the cube's pose in the "base" or "hole" frame
    observe_wrench: bool = False
    observe_reference: bool = False
    sim_environment_frame: str = "base"
    # training (lerobot-train)
    policy_type: str = "act"
    policy: dict = field(default_factory=dict)
    train: dict = field(default_factory=dict)
    steps: int = 3000
    batch_size: int = 32
    train_seed: int = 1000
    torch_threads: int = 2
    # how lerobot-train reads the dataset: "stock", or "memory" (python -m lerobot_ff.training: the
    # frames from memory, the same batches and weights; out of the cache keys and the results)
    train_reader: str = "memory"
    # rollouts
    rows: list[str] = field(default_factory=lambda: list(ROWS))
    trials: int = 50
    first_seed: int = 0  # rollout scene seeds first_seed .. first_seed + trials - 1
    timeout_s: float = 20.0
    workers: int = 2  # processes for the recordings and the rollouts
    # lerobot-train processes at a time (None: ``workers``). Apart because a training is a process
    # anyway while a recording or rollout worker is spawned and imports LeRobot: with a few tiny
    # jobs (the quick preset) parallel trainings pay and parallel rollouts cost.
    train_workers: int | None = None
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
        if self.train_workers is None:
            self.train_workers = self.workers
        for name in (
            "demonstrations",
            "trials",
            "steps",
            "batch_size",
            "workers",
            "train_workers",
            "torch_threads",
        ):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        demo_seeds = range(self.demo_first_seed, self.demo_first_seed + self.demo_candidates)
        if set(demo_seeds) & set(range(self.first_seed, self.first_seed + self.trials)):
            raise ValueError(
                f"rollout seeds {self.first_seed}..{self.first_seed + self.trials - 1} overlap the "
                f"demonstrations' candidate seeds {demo_seeds.start}..{demo_seeds.stop - 1}: keep them held out"
            )
        if self.train_reader not in TRAIN_READERS:
            raise ValueError(
                f"train_reader must be one of {sorted(TRAIN_READERS)}, got {self.train_reader!r}"
            )
        if round(self.rate_hz) != self.rate_hz:
            raise ValueError(f"rate_hz is a dataset's fps, an integer; got {self.rate_hz}")
        self.rate_hz, self.timeout_s = float(self.rate_hz), float(self.timeout_s)
        self.stiffness_n_per_m, self.mass_kg = float(self.stiffness_n_per_m), float(self.mass_kg)
        self.policy, self.train, self.operator = dict(self.policy), dict(self.train), dict(self.operator)
        sim_robot_config(sim_environment_state=True, **self.observation())  # a bad option fails here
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
        if self.observation():  # likewise
            settings["observation"] = self.observation()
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
        for key in (
            "cache_dir",
            "output_dir",
            "progress",
            "workers",
            "train_workers",
            "torch_threads",
            "train_reader",
            "build_missing",
            *OBSERVATION_DEFAULTS,
        ):
            settings.pop(key)
        if self.observation():  # absent by default: the committed results keep their settings
            settings["observation"] = self.observation()
        return settings

    def observation(self) -> dict:
        """The ``UrFfConfig`` observation options that differ from ur_ff's defaults (none by default)."""
        return {
            key: getattr(self, key)
            for key, default in OBSERVATION_DEFAULTS.items()
            if getattr(self, key) != default
        }

    def environment_keys(self) -> tuple[str, ...]:
        """The observation entries of the cube's pose, which the datasets hold as the environment state."""
        return HOLE_FRAME_STATE_KEYS if self.sim_environment_frame == "hole" else ENVIRONMENT_STATE_KEYS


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


def repo_id(dataset: str) -> str:
    return f"local/{EXPERIMENT}_{dataset}"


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
