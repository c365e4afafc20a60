"""Stage 1 of the policy study, the demonstrations (:mod:`lerobot_ff.experiments.policy_demos`):
the two recordings in parallel processes, the cube's pose split into
``observation.environment_state`` and the feedforward dataset converted to the spline action space."""

from __future__ import annotations

import json
import shutil
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from lerobot_ff.experiments.policy_study.config import (
    DATASETS,
    RECORDED,
    PolicyStudyConfig,
    cached,
    mark_done,
    refuse_to_build,
    repo_id,
    stage_key,
)


def demonstrations(config: PolicyStudyConfig, log_dir: Path) -> tuple[dict[str, Path], bool]:
    """The three training datasets (``DATASETS`` -> root), recorded unless cached; and whether
    they came from the cache."""
    from lerobot_ff.datasets.convert import convert_dataset
    from lerobot_ff.datasets.environment_state import STATE_FEATURE, split_environment_state
    from lerobot_ff.datasets.stats_floor import REFERENCE_STD_FLOOR, WRENCH_STD_FLOOR, floor_std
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
            observation=config.observation(),
        )
        for position, name in enumerate(RECORDED)
    ]
    recorded = _map(_record, jobs, min(config.workers, len(jobs)))
    (folder / "demonstrations.json").write_text(
        json.dumps(dict(zip(RECORDED, recorded, strict=True)), indent=1)
    )
    floors = {
        **(WRENCH_STD_FLOOR if config.observe_wrench else {}),
        **(REFERENCE_STD_FLOOR if config.observe_reference else {}),
    }
    floored = {}
    for name in RECORDED:
        split_environment_state(folder / f"{name}_raw", roots[name], config.environment_keys())
        shutil.rmtree(folder / f"{name}_raw")
        if floors:  # entries constant in every frame would be 1e8 gains at rollout (stats_floor)
            floored[name] = floor_std(roots[name], STATE_FEATURE, floors)
    if floored:
        (folder / "stats_floor.json").write_text(json.dumps(floored, indent=1))
    # With DART noise the log holds the executed (perturbed) reference, not the operator's action
    # that the dataset records: the spline labels are then fitted on the actions themselves.
    dart = float((config.operator or {}).get("dart_noise_m", 0.0)) > 0.0
    convert_dataset(
        repo_id(RECORDED[1]),
        roots[RECORDED[1]],
        roots["spline"],
        output_repo_id=repo_id("spline"),
        fit_on="actions" if dart else "telemetry",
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
