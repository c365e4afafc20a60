"""Many episodes in this process, with a progress bar.

Parallel runs are Hydra's business: ``python -m lerobot_ff.experiments.sweep --multirun
hydra/launcher=joblib`` runs a sweep's shards on several processes (or a Slurm or Ray cluster)
and ``lerobot-ff report`` merges them (docs/EXPERIMENTS.md).
"""

from __future__ import annotations

from collections.abc import Sequence

from tqdm import tqdm

from lerobot_ff.experiments.episode import EpisodeConfig, EpisodeResult, run_episode


def run_episodes(
    configs: Sequence[EpisodeConfig], progress: bool = True, desc: str = "Episodes"
) -> list[EpisodeResult]:
    """Run ``configs`` one after the other; the results in the same order."""
    return [
        run_episode(config) for config in tqdm(list(configs), desc=desc, unit="episode", disable=not progress)
    ]
