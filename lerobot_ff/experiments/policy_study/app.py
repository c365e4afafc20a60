"""The policy study's three stages in one run (:func:`run_study`), and its Hydra app::

    python -m lerobot_ff.experiments.policy_study --config-dir configs/experiments --config-name policy_study

The app's task function is this module's :func:`job`, handed to Hydra by module name (never as
``__main__``'s) so that the launchers can import it in their workers.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

from lerobot_ff.experiments.policy_study.config import PolicyStudyConfig
from lerobot_ff.experiments.policy_study.demonstrations import demonstrations
from lerobot_ff.experiments.policy_study.rollout import rollout_jobs, rollouts
from lerobot_ff.experiments.policy_study.table import summarise_study, table_ii, write_report
from lerobot_ff.experiments.policy_study.training import trainings
from lerobot_ff.experiments.results import RESULTS_FILE, results_document, write_results
from lerobot_ff.machine import machine_info


def run_study(config: PolicyStudyConfig) -> tuple[dict, dict[str, Path]]:
    """The three stages; returns the results document and the files written."""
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
        "train_workers": config.train_workers,
        "load_average": list(os.getloadavg()),
    }
    document = results_document(
        config.name, config.settings(), episodes, summarise_study(episodes), (), machine_info(), None, run
    )
    files = {"results": write_results(document, output_dir / RESULTS_FILE)}
    files.update(write_report(document, output_dir))
    return document, files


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

    register_configs()
    hydra.main(version_base=None, config_name="policy_study")(job)()
