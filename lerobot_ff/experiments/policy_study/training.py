"""Stage 2 of the policy study: stock ``lerobot-train``, one run per dataset (position, feedforward,
spline), the same policy type, hyperparameters and seed, up to ``workers`` runs at a time."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from lerobot_ff.experiments.policy_study.config import (
    DATASETS,
    EXPERIMENT,
    ROWS,
    TRAIN_READERS,
    PolicyStudyConfig,
    cached,
    flat_options,
    mark_done,
    refuse_to_build,
    repo_id,
    stage_key,
)


def train_command(config: PolicyStudyConfig, dataset: str, root: Path, output_dir: Path) -> list[str]:
    """Stock lerobot-train's command line for one of the three trainings (CPU, no eval, one checkpoint);
    with ``train_reader="memory"`` the same arguments to ``python -m lerobot_ff.training`` (its frames
    from memory: the same weights)."""
    import lerobot.policies  # noqa: F401  (registers the policy types)
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.configs.train import TrainPipelineConfig

    command = [
        sys.executable,
        "-m",
        TRAIN_READERS[config.train_reader],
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
    ``train_workers`` lerobot-train processes at a time, ``torch_threads`` threads each); and the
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
            while pending and len(running) < config.train_workers:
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
