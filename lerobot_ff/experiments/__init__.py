"""Lock-step experiments on the simulated cube-in-hole task, their statistics, results files and plots.

``run_episode(EpisodeConfig(...))`` runs one episode (``ur_ff`` on MuJoCo + ``ff_scripted``);
``run_sweep(SweepConfig(...))`` (also a Hydra app: ``python -m lerobot_ff.experiments.sweep``,
sharded over Hydra's launchers with ``--multirun``) runs a grid of them and writes results JSON,
PNG plots and a Rerun file; ``lerobot-ff report`` renders a saved results file or merges the
shards of a multirun directory. See docs/EXPERIMENTS.md.
"""

from lerobot_ff.experiments.batch import run_episodes
from lerobot_ff.experiments.episode import CONTROLLERS, EpisodeConfig, EpisodeResult, run_episode

__all__ = [
    "CONTROLLERS",
    "EpisodeConfig",
    "EpisodeResult",
    "SweepConfig",
    "run_episode",
    "run_episodes",
    "run_sweep",
]


def __getattr__(name: str):
    # The sweep module loads on first use, so `python -m lerobot_ff.experiments.sweep` runs it fresh.
    if name in ("SweepConfig", "run_sweep"):
        from lerobot_ff.experiments import sweep

        return getattr(sweep, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
