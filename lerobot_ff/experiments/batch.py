"""Many episodes with a progress bar, in this process or in a few worker processes of this machine.

Sweeps across processes or machines are Hydra's business: ``python -m lerobot_ff.experiments.sweep
--multirun hydra/launcher=joblib`` runs a sweep's shards on several processes (or a Slurm or Ray
cluster) and ``lerobot-ff report`` merges them (docs/EXPERIMENTS.md). ``workers`` here is for one
batch whose episodes outweigh a worker's start (spawned, it imports LeRobot: about 4 CPU s).
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from tqdm import tqdm

from lerobot_ff.experiments.episode import EpisodeConfig, EpisodeResult, run_episode


def run_episodes(
    configs: Sequence[EpisodeConfig], progress: bool = True, desc: str = "Episodes", workers: int = 1
) -> list[EpisodeResult]:
    """Run ``configs``, one after the other or on ``workers`` spawned processes (every episode is
    seeded by its config, so the results are the same); the results in the same order."""
    configs = list(configs)
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    with contextlib.ExitStack() as stack:
        bar = stack.enter_context(tqdm(total=len(configs), desc=desc, unit="episode", disable=not progress))
        if workers == 1:
            done = map(run_episode, configs)
        else:  # spawn, not fork: the caller may hold threads (a gRPC client, a control loop) mid-state
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
            done = stack.enter_context(pool).map(run_episode, configs)
        results = []
        for result in done:
            results.append(result)
            bar.update()
        return results
