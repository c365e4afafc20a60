"""Sweeps: the episode grid and its shards, config checks, the Hydra launcher configs, and the Hydra
app end to end: one job, and a joblib multirun whose merged shards equal it."""

from __future__ import annotations

import itertools
import json
import warnings
from pathlib import Path

import pytest

from lerobot_ff.experiments.sweep import (
    ShardConfig,
    SweepConfig,
    episode_configs,
    register_configs,
    seed_blocks,
    shard_episodes,
)
from tests.helpers.cli import StartedProcess, start_python

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs" / "experiments"
SMALL_SWEEP = ("controllers=[position,finite_difference]", "rates_hz=[15]", "seeds=2")


def test_grid_is_every_condition_times_seeds_times_controllers():
    config = SweepConfig(
        controllers=["position", "spline_acceleration"],
        rates_hz=[5, 60],
        stiffness_n_per_m=[250, 500],
        seeds=3,
        first_seed=10,
    )
    episodes = episode_configs(config)
    assert len(episodes) == 2 * 2 * 2 * 3
    assert {(e.controller, e.rate_hz, e.stiffness_n_per_m, e.seed) for e in episodes} == {
        (c, float(r), float(k), s)
        for c in ("position", "spline_acceleration")
        for r in (5, 60)
        for k in (250, 500)
        for s in (10, 11, 12)
    }
    kept = [e for e in episodes if e.keep_telemetry]
    assert len(kept) == 2 * 2 * 2 and {e.seed for e in kept} == {10}


def test_shards_partition_the_grid_and_keep_its_indices_and_traces():
    grid = {
        "controllers": ["position", "finite_difference"],
        "rates_hz": [5, 15],
        "seeds": 5,
        "first_seed": 3,
    }
    whole = episode_configs(SweepConfig(**grid))
    assert seed_blocks(SweepConfig(**grid, seeds_per_shard=2)) == [3, 5, 7]
    covered = []
    for controller, rate, first_seed in itertools.product(grid["controllers"], grid["rates_hz"], [3, 5, 7]):
        shard = ShardConfig(controller=controller, rate_hz=rate, stiffness_n_per_m=500, first_seed=first_seed)
        config = SweepConfig(**grid, seeds_per_shard=2, shard=shard)
        assert config.is_shard
        pairs = shard_episodes(config)
        assert {e.seed for _, e in pairs} == set(range(first_seed, min(first_seed + 2, 8)))
        assert {(e.controller, e.rate_hz) for _, e in pairs} == {(controller, float(rate))}
        for index, episode in pairs:
            assert whole[index] == episode  # same index, same episode, same keep_telemetry
        covered += [index for index, _ in pairs]
    assert sorted(covered) == list(range(len(whole)))  # every episode in exactly one shard
    assert not SweepConfig(**grid).is_shard and len(shard_episodes(SweepConfig(**grid))) == len(whole)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controllers": ["pd"]}, "controllers must be"),
        ({"rates_hz": []}, "rates_hz and stiffness_n_per_m"),
        ({"seeds": 0}, "seeds must be >= 1"),
        ({"seeds_per_shard": 0}, "seeds_per_shard must be"),
        ({"shard": {"controller": "spline_velocity"}, "controllers": ["position"]}, "shard.controller"),
        ({"shard": {"rate_hz": 30}}, "shard.rate_hz = 30.0 is not one of"),
        ({"shard": {"first_seed": 5}, "seeds": 10, "seeds_per_shard": 4}, "shard.first_seed = 5"),
    ],
)
def test_config_refuses_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SweepConfig(**kwargs)


@pytest.fixture
def compose():
    """Compose a config of configs/experiments as the Hydra app does (launcher configs included)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    register_configs()

    def make(name: str, *overrides: str):
        with warnings.catch_warnings(), initialize_config_dir(config_dir=str(CONFIG_DIR), version_base=None):
            # the launcher configs share their plugin's schema name (see lerobot_ff.experiments.sweep.main)
            warnings.filterwarnings("ignore", message="(?s).*is validated against ConfigStore schema")
            return hydra_compose(name, overrides=list(overrides), return_hydra_config=True)

    return make


def test_multirun_makes_one_job_per_controller_rate_stiffness_and_seed_block(compose):
    from omegaconf import OmegaConf

    cfg = compose("rate_sweep", "controllers=[position,spline_velocity]")
    params = OmegaConf.to_container(cfg.hydra.sweeper.params, resolve=True)
    assert params == {
        "shard.controller": "position,spline_velocity",
        "shard.rate_hz": "5.0,15.0,60.0,500.0",  # the schema made them floats
        "shard.stiffness_n_per_m": "500.0",
        "shard.first_seed": "0,10",  # 20 seeds in blocks of 10
    }


@pytest.mark.parametrize(
    ("choice", "launcher_class"),
    [
        ("joblib", "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"),
        ("submitit_slurm", "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"),
        ("ray", "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"),
    ],
)
def test_launcher_configs_build_their_plugins_launcher(compose, choice, launcher_class):
    """configs/experiments/hydra/launcher/*.yaml pass their plugin's schema and build its launcher
    (nothing is launched: no Slurm, no Ray here). The Ray launcher is the optional extra ``[ray]``
    (it downgrades cloudpickle), so its case runs only where that extra is installed."""
    from hydra.utils import instantiate

    pytest.importorskip(launcher_class.rsplit(".", 2)[0], reason=f"hydra/launcher={choice} not installed")

    cfg = compose("paper_claim", f"hydra/launcher={choice}")
    launcher = instantiate(cfg.hydra.launcher)
    assert f"{type(launcher).__module__}.{type(launcher).__name__}" == launcher_class


def start_app(*args: str, cwd: Path) -> StartedProcess:
    env = {"HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    return start_python(
        "-m", "lerobot_ff.experiments.sweep", *args, cwd=cwd, env=env, timeout_s=480, stderr_apart=True
    )


def finished(process: StartedProcess) -> str:
    """The app's stdout once it exited with 0."""
    return process.output()


@pytest.fixture(scope="module")
def sweep_runs(tmp_path_factory) -> dict:
    """The small sweep in one process and as a joblib multirun of two jobs, started together (each
    process is mostly LeRobot's imports): {"one": (process, run dir), "multirun": (process, sweep dir)}."""
    folder = tmp_path_factory.mktemp("sweep")
    out, sweep_dir = folder / "run", folder / "multirun"
    multirun = ("--multirun", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", *SMALL_SWEEP)
    return {
        "one": (start_app(*SMALL_SWEEP, f"hydra.run.dir={out}", cwd=folder), out),
        "multirun": (start_app(*multirun, f"hydra.sweep.dir={sweep_dir}", cwd=folder), sweep_dir),
    }


@pytest.fixture(scope="module")
def one_job(sweep_runs) -> tuple[Path, str]:
    process, out = sweep_runs["one"]
    return out, finished(process)


@pytest.mark.slow
def test_hydra_app_writes_results_plots_and_rerun(one_job):
    out, stdout = one_job
    assert "finite-difference velocity FF" in stdout
    document = json.loads((out / "results.json").read_text())
    assert [(e["index"], e["controller"], e["seed"]) for e in document["episodes"]] == [
        (0, "position", 0),
        (1, "finite_difference", 0),
        (2, "position", 1),
        (3, "finite_difference", 1),
    ]
    assert all(e["success"] for e in document["episodes"])
    assert document["shard"] is None and document["run"]["output_dir"] == str(out)  # Hydra's run directory
    assert {(t["controller"], t["seed"]) for t in document["traces"]} == {
        ("position", 0),
        ("finite_difference", 0),
    }
    for name in ("completion_times.png", "cumulative_success.png", "tracking_traces.png", "tracking.rrd"):
        assert (out / name).stat().st_size > 0


def without_wall_times(episodes: list[dict]) -> list[dict]:
    return [{key: value for key, value in episode.items() if key != "wall_time_s"} for episode in episodes]


@pytest.mark.slow
def test_joblib_multirun_shards_merge_to_the_one_process_results(one_job, sweep_runs):
    """Two jobs (one per controller) on two joblib processes, merged by `lerobot-ff report DIR`:
    the same episodes, summary and traces as the whole sweep in one process (episodes are seeded)."""
    single = json.loads((one_job[0] / "results.json").read_text())
    process, sweep_dir = sweep_runs["multirun"]
    assert finished(process).count("shard controller=") == 2
    shards = sorted(sweep_dir.glob("*/results.json"))
    assert [json.loads(p.read_text())["shard"]["selection"]["controller"] for p in shards] == [
        "position",
        "finite_difference",
    ]
    from lerobot_ff.cli import main as cli_main

    assert cli_main(["report", str(sweep_dir)]) == 0
    merged = json.loads((sweep_dir / "results.json").read_text())
    assert merged["settings"] == single["settings"]
    assert without_wall_times(merged["episodes"]) == without_wall_times(single["episodes"])
    assert merged["summary"] == single["summary"]
    assert merged["traces"] == single["traces"]
    assert [shard["selection"]["controller"] for shard in merged["run"]["shards"]] == [
        "position",
        "finite_difference",
    ]
    for name in ("completion_times.png", "cumulative_success.png", "tracking_traces.png", "tracking.rrd"):
        assert (sweep_dir / name).stat().st_size > 0
