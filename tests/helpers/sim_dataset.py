"""One small dataset recorded in simulation, for the tests that read a recorded one (``lerobot-ff view``,
the analysis notebook, multi-process training): LeRobot's ``record()`` with ``ur_ff`` (MuJoCo,
lock-step) and ``ff_scripted``, configured as ``lerobot-ff demo`` records (two 3 s episodes of
exactly 45 frames at 15 fps, a 64 x 48 front camera, the 500 Hz telemetry in
``meta/ff_telemetry``), and its spline conversion. A few seconds; ``tests/conftest.py`` records it once per session (``sim_dataset``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

EPISODES = 2
EPISODE_S = 3.0
CAMERA_SIZE = (64, 48)  # px (width, height)


@dataclass(frozen=True)
class SimDataset:
    root: Path  # recorded: pose actions, meta/ff_telemetry
    repo_id: str
    bspline_root: Path  # its `lerobot-ff convert`
    bspline_repo_id: str
    episodes: int
    fps: int


def record_sim_dataset(folder: Path) -> SimDataset:
    from lerobot_ff.datasets.convert import convert_dataset
    from lerobot_ff.demo import RATE_HZ, REPO_ID, DemoSize, recording_config
    from lerobot_ff.experiments.recording import record_exactly

    size = DemoSize(seeds=1, episodes=EPISODES, episode_time_s=EPISODE_S, camera_size=CAMERA_SIZE)
    root, bspline_root = folder / "dataset", folder / "dataset_bspline"
    record_exactly(recording_config(root, size))
    provenance = convert_dataset(repo_id=REPO_ID, root=root, output_root=bspline_root)
    return SimDataset(root, REPO_ID, bspline_root, provenance["repo_id"], EPISODES, int(RATE_HZ))
