"""Sweeps over teleoperation rate, controller, stiffness and seeds: results JSON, plots, Rerun file.

From Python: ``run_sweep(SweepConfig(...))``. From the command line, as a Hydra app::

    python -m lerobot_ff.experiments.sweep seeds=20 rates_hz=[5,15,60,500]
    python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep

One job runs the whole grid and writes ``results.json`` (:mod:`lerobot_ff.experiments.results`),
the PNG plots (:mod:`lerobot_ff.experiments.plots`) and ``tracking.rrd`` (reference vs measured,
one episode per controller and condition) into ``output_dir`` (Hydra's run directory by default).

With ``--multirun`` the same config is split into shards, one Hydra job each: one controller x
rate x stiffness x a block of ``seeds_per_shard`` seeds (the ``shard`` fields, which the config's
``hydra.sweeper.params`` derive from the grid). Each job writes its shard's ``results.json`` (and
``tracking.rrd``) into its job directory; Hydra's launcher decides where jobs run::

    python -m lerobot_ff.experiments.sweep --config-dir configs/experiments --config-name rate_sweep \\
        --multirun hydra/launcher=joblib                      # or submitit_slurm, ray
    lerobot-ff report multirun/<date>/<time>                  # merge, table, plots

Episodes are seeded and deterministic, so the merged shards equal the one-job results.
"""

from __future__ import annotations

import hashlib
import importlib.util
import itertools
import json
import logging
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

from lerobot_ff.experiments.batch import run_episodes
from lerobot_ff.experiments.episode import CONTROLLERS, EpisodeConfig, EpisodeResult
from lerobot_ff.experiments.plots import plot_all
from lerobot_ff.experiments.results import RESULTS_FILE, build_results, write_results
from lerobot_ff.experiments.stats import format_table
from lerobot_ff.machine import machine_info
from lerobot_ff.viz import log_tracking

RERUN_FILE = "tracking.rrd"
QUIET_LOGGERS = ("lerobot_ff.robots", "lerobot_ff.teleoperators", "OpenGL")
LAUNCHER_PLUGINS = {  # hydra/launcher choice -> the plugin module it needs
    "joblib": "hydra_plugins.hydra_joblib_launcher",
    "submitit_slurm": "hydra_plugins.hydra_submitit_launcher",
    "submitit_local": "hydra_plugins.hydra_submitit_launcher",
    "ray": "hydra_plugins.hydra_ray_launcher",
}


@dataclass
class ShardConfig:
    """The part of the sweep's grid one job runs: one value of each field, None for all of them.
    ``first_seed`` starts a block of ``SweepConfig.seeds_per_shard`` seeds. Units: Hz, N/m."""

    controller: str | None = None
    rate_hz: float | None = None
    stiffness_n_per_m: float | None = None
    first_seed: int | None = None


@dataclass
class SweepConfig:
    """Every combination of controller x rate x stiffness, ``seeds`` episodes each (seeds
    ``first_seed ..``). Units: Hz, N/m, kg, s."""

    name: str = "sweep"
    controllers: list[str] = field(default_factory=lambda: list(CONTROLLERS))
    rates_hz: list[float] = field(default_factory=lambda: [5.0, 15.0, 60.0, 500.0])
    stiffness_n_per_m: list[float] = field(default_factory=lambda: [500.0])
    mass_kg: float = 5.0
    seeds: int = 10
    first_seed: int = 0
    timeout_s: float = 20.0
    seeds_per_shard: int | None = None  # multirun: seeds per job (None: all of a condition's seeds)
    shard: ShardConfig = field(default_factory=ShardConfig)  # set per job by --multirun
    traces: bool = True  # keep the first seed's telemetry per controller and condition
    plots: bool = True  # (a shard writes none: `lerobot-ff report` draws them from the merge)
    rerun: bool = True
    output_dir: str = "outputs/sweep"

    def __post_init__(self):
        if isinstance(self.shard, dict):
            self.shard = ShardConfig(**self.shard)
        unknown = [name for name in self.controllers if name not in CONTROLLERS]
        if unknown or not self.controllers:
            raise ValueError(
                f"controllers must be a non-empty list of {list(CONTROLLERS)}, got {self.controllers}"
            )
        if not self.rates_hz or not self.stiffness_n_per_m:
            raise ValueError("rates_hz and stiffness_n_per_m must each list at least one value")
        # floats, whoever made the config (Python or Hydra): the shards' settings compare equal
        self.rates_hz = [float(value) for value in self.rates_hz]
        self.stiffness_n_per_m = [float(value) for value in self.stiffness_n_per_m]
        self.mass_kg, self.timeout_s = float(self.mass_kg), float(self.timeout_s)
        if self.seeds < 1:
            raise ValueError(f"seeds must be >= 1 (episodes per condition), got {self.seeds}")
        if self.seeds_per_shard is not None and self.seeds_per_shard < 1:
            raise ValueError(f"seeds_per_shard must be >= 1 or null, got {self.seeds_per_shard}")
        self._check_shard()

    def _check_shard(self) -> None:
        shard = self.shard
        for name in ("rate_hz", "stiffness_n_per_m"):
            if getattr(shard, name) is not None:
                setattr(shard, name, float(getattr(shard, name)))
        for name, allowed in (
            ("controller", list(self.controllers)),
            ("rate_hz", self.rates_hz),
            ("stiffness_n_per_m", self.stiffness_n_per_m),
            ("first_seed", seed_blocks(self)),
        ):
            value = getattr(shard, name)
            if value is not None and value not in allowed:
                raise ValueError(f"shard.{name} = {value!r} is not one of the sweep's {allowed}")

    @property
    def is_shard(self) -> bool:
        return any(value is not None for value in asdict(self.shard).values())

    def settings(self) -> dict:
        """What defines the whole sweep's results (equal in each of its shards): everything but
        how it is split and where and what this job writes."""
        settings = asdict(self)
        for per_job in ("shard", "seeds_per_shard", "output_dir", "plots", "rerun"):
            settings.pop(per_job)
        return settings


def seed_blocks(config: SweepConfig) -> list[int]:
    """First seed of each block of ``seeds_per_shard`` seeds (one block without it)."""
    step = config.seeds_per_shard or config.seeds
    return list(range(config.first_seed, config.first_seed + config.seeds, step))


def episode_configs(config: SweepConfig) -> list[EpisodeConfig]:
    """The whole sweep's episodes, condition by condition, controllers interleaved per seed."""
    return [
        EpisodeConfig(
            controller=controller,
            rate_hz=float(rate),
            stiffness_n_per_m=float(stiffness),
            mass_kg=float(config.mass_kg),
            seed=seed,
            timeout_s=float(config.timeout_s),
            keep_telemetry=config.traces and seed == config.first_seed,
        )
        for rate, stiffness, seed, controller in itertools.product(
            config.rates_hz,
            config.stiffness_n_per_m,
            range(config.first_seed, config.first_seed + config.seeds),
            config.controllers,
        )
    ]


def shard_episodes(config: SweepConfig) -> list[tuple[int, EpisodeConfig]]:
    """``(index in the whole sweep, episode)`` of the episodes ``config.shard`` selects."""
    shard, block = config.shard, config.seeds_per_shard or config.seeds

    def selected(episode: EpisodeConfig) -> bool:
        return (
            shard.controller in (None, episode.controller)
            and shard.rate_hz in (None, episode.rate_hz)
            and shard.stiffness_n_per_m in (None, episode.stiffness_n_per_m)
            and (shard.first_seed is None or shard.first_seed <= episode.seed < shard.first_seed + block)
        )

    return [(index, episode) for index, episode in enumerate(episode_configs(config)) if selected(episode)]


def run_name(config: EpisodeConfig) -> str:
    """Entity-path-friendly name of an episode's controller and condition."""
    return f"{config.controller}/{config.rate_hz:g}hz_k{config.stiffness_n_per_m:g}_m{config.mass_kg:g}"


def recording_id(settings: dict) -> str:
    """One Rerun recording id per sweep: the shards' ``tracking.rrd`` files open as one recording."""
    return hashlib.sha1(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]


def write_rerun(results: list[EpisodeResult], path: str | Path, recording: str | None = None) -> Path | None:
    """The Rerun recording of every episode that kept its telemetry (None if none did)."""
    kept = [r for r in results if r.telemetry is not None]
    if not kept:
        return None
    return log_tracking(
        path,
        {run_name(r.config): r.telemetry for r in kept},
        phases={run_name(r.config): r.phases for r in kept},
        recording_id=recording,
    )


def run_sweep(config: SweepConfig, progress: bool = True) -> tuple[dict, dict[str, Path]]:
    """Run the sweep (or its shard); returns the results document and the files written."""
    output_dir = Path(config.output_dir)
    indexed = shard_episodes(config)
    started = time.perf_counter()
    results = run_episodes([episode for _, episode in indexed], progress=progress)
    run = {"output_dir": str(output_dir), "wall_time_s": time.perf_counter() - started}
    shard = None
    if config.is_shard:
        selection = {key: value for key, value in asdict(config.shard).items() if value is not None}
        shard = {"selection": selection, "episodes_total": len(episode_configs(config))}
    settings = config.settings()
    pairs = [(index, result) for (index, _), result in zip(indexed, results, strict=True)]
    document = build_results(config.name, settings, pairs, machine_info(), shard, run)
    files = {"results": write_results(document, output_dir / RESULTS_FILE)}
    if config.plots and shard is None:
        files.update({path.stem: path for path in plot_all(document, output_dir)})
    if config.rerun and (rerun := write_rerun(results, output_dir / RERUN_FILE, recording_id(settings))):
        files["rerun"] = rerun
    return document, files


def _sweep_values(values) -> str:
    """A list as a Hydra sweep (``a,b,c``): what ``hydra.sweeper.params`` gives the shard fields."""
    return ",".join(str(value) for value in values)


def _seed_blocks(first_seed, seeds, seeds_per_shard) -> str:
    step = seeds_per_shard or seeds
    return _sweep_values(range(int(first_seed), int(first_seed) + int(seeds), int(step)))


SWEEPER_PARAMS = {
    "shard.controller": "${ff_sweep_values:${controllers}}",
    "shard.rate_hz": "${ff_sweep_values:${rates_hz}}",
    "shard.stiffness_n_per_m": "${ff_sweep_values:${stiffness_n_per_m}}",
    "shard.first_seed": "${ff_seed_blocks:${first_seed},${seeds},${seeds_per_shard}}",
}
"""``--multirun`` makes one job per shard of whatever grid the config and the command line set."""


def register_configs() -> None:
    """The ``sweep`` config (schema :class:`SweepConfig`, the multirun sharding) and its resolvers."""
    # Hydra and OmegaConf here and in job/main, not at the top: 0.6 s and 0.17 s of import
    # (measured with -X importtime after `import lerobot_ff`), and `lerobot-ff report` imports this module.
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    for name, resolver in (("ff_sweep_values", _sweep_values), ("ff_seed_blocks", _seed_blocks)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, resolver)
    store = ConfigStore.instance()
    store.store(name="sweep_schema", node=SweepConfig(output_dir="${hydra:runtime.output_dir}"))
    store.store(
        name="sweep",
        node={"defaults": ["sweep_schema", "_self_"], "hydra": {"sweeper": {"params": SWEEPER_PARAMS}}},
    )


def _check_launcher(argv: list[str]) -> None:
    """A clear message instead of Hydra's import error when a launcher plugin is not installed."""
    for arg in argv:
        if arg.startswith("hydra/launcher="):
            choice = arg.split("=", 1)[1]
            module = LAUNCHER_PLUGINS.get(choice)
            if module and importlib.util.find_spec(module) is None:
                sys.exit(
                    f"hydra/launcher={choice} needs {module.split('.')[-1].replace('_', '-')}: "
                    "pip install 'lerobot_robot_ff[launchers]'"
                )


def job(cfg) -> None:
    """One Hydra job: the whole sweep, or (multirun) one shard of it."""
    from omegaconf import OmegaConf

    for name in QUIET_LOGGERS:  # Hydra logs INFO: one connect/disconnect pair per episode is noise
        logging.getLogger(name).setLevel(logging.WARNING)
    config = SweepConfig(**OmegaConf.to_container(cfg, resolve=True))
    document, files = run_sweep(config, progress=not config.is_shard)
    if config.is_shard:
        selection = " ".join(f"{k}={v}" for k, v in document["shard"]["selection"].items())
        print(f"shard {selection}: {len(document['episodes'])} episodes -> {files['results']}")
        return
    print(format_table(document["summary"]))
    for kind, path in files.items():
        print(f"{kind:>20}: {path}")


def main() -> None:
    """Hydra entry point: config ``sweep``, writing into Hydra's run (or job) directory unless
    ``output_dir`` is given."""
    import hydra

    # The job by its module's name, not as __main__'s (``python -m``): launchers then pickle it by
    # reference. By value, cloudpickle < 3 (hydra-ray-launcher pins it) drops dataclass fields.
    from lerobot_ff.experiments import sweep

    _check_launcher(sys.argv[1:])
    # configs/experiments/hydra/launcher/*.yaml share their plugin's schema name; Hydra checks them
    # against it (a typo fails) and warns that this matching is deprecated.
    warnings.filterwarnings(
        "ignore", message="(?s).*is validated against ConfigStore schema", category=UserWarning
    )
    sweep.register_configs()
    hydra.main(version_base=None, config_name="sweep")(sweep.job)()


if __name__ == "__main__":
    main()
