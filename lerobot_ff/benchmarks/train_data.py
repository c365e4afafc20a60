"""``lerobot-ff bench train-data``: what a training sample's data costs, LeRobot's reader against the
frames served from memory (``python -m lerobot_ff.training``, :mod:`lerobot_ff.training.frames`).

A state-only ``LeRobotDataset`` of the policy study's shape is written with LeRobot's own
``create`` / ``add_frame`` / ``save_episode`` (episodes of the study's length at 15 fps: a 7-D pose
state, the cube's 6-D pose, 7-D pose actions; seeded random walks) and read as ``lerobot-train``
reads it for the study's ACT (its 20-frame action chunk as delta timestamps): through a
``DataLoader`` of batch 16, shuffled, in the main process (``--num_workers=0``), collated as
lerobot-train collates. Blocks of batches alternate between the stock reader and the frames from
memory; per sample the CPU time (``time.process_time``) of each, their ratio, and the one-time
conversion of the table. Every item of the measured batches of the two readers is compared: the
report says whether all were equal.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from lerobot_ff.benchmarks.report import write_benchmark

FPS = 15
CHUNK = 20  # the study's ACT chunk_size: frames of actions per sample
BATCH = 16  # the study's batch_size
EPISODE_FRAMES = 207  # the committed study's mean episode (10,349 frames in 50 episodes)
TARGETS = {"speedup_min": 10.0}


def write_dataset(root: Path, episodes: int, seed: int = 0) -> Path:
    """A state-only v3.0 dataset of ``episodes`` x :data:`EPISODE_FRAMES` frames (random walks, m and rad)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    pose = ["x.pos", "y.pos", "z.pos", "rx.pos", "ry.pos", "rz.pos", "gripper.pos"]
    features = {
        "observation.state": {"dtype": "float32", "shape": (7,), "names": pose},
        "observation.environment_state": {"dtype": "float32", "shape": (6,), "names": None},
        "action": {"dtype": "float32", "shape": (7,), "names": pose},
    }
    dataset = LeRobotDataset.create(
        "bench/train_data", fps=FPS, features=features, root=root, use_videos=False
    )
    rng = np.random.default_rng(seed)
    for _ in range(episodes):
        state = np.cumsum(rng.normal(0, 1e-3, (EPISODE_FRAMES, 7)), axis=0).astype(np.float32)
        cube = np.cumsum(rng.normal(0, 1e-3, (EPISODE_FRAMES, 6)), axis=0).astype(np.float32)
        for k in range(EPISODE_FRAMES):
            dataset.add_frame(
                {
                    "observation.state": state[k],
                    "observation.environment_state": cube[k],
                    "action": state[min(k + 1, EPISODE_FRAMES - 1)],
                    "task": "insert the cube",
                }
            )
        dataset.save_episode()
    dataset.finalize()
    return root


def _batches(dataset, count: int, seed: int) -> tuple[float, list]:
    """CPU seconds of ``count`` shuffled batches of :data:`BATCH` through a DataLoader, and the batches."""
    import torch

    loader = torch.utils.data.DataLoader(
        dataset, batch_size=BATCH, shuffle=True, num_workers=0, generator=torch.Generator().manual_seed(seed)
    )
    batches, start = [], time.process_time()
    for batch in loader:
        batches.append(batch)
        if len(batches) == count:
            break
    return time.process_time() - start, batches


def _equal(a: dict, b: dict) -> bool:
    import torch

    if list(a) != list(b):
        return False
    return all(torch.equal(a[k], b[k]) if isinstance(a[k], torch.Tensor) else a[k] == b[k] for k in a)


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
    import torch
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_ff.training import frames_in_memory

    torch.set_num_threads(1)
    episodes, blocks, per_block = (4, 2, 5) if quick else (50, 5, 40)
    with tempfile.TemporaryDirectory() as folder:
        root = write_dataset(Path(folder) / "dataset", episodes)
        dataset = LeRobotDataset(
            "bench/train_data", root=root, delta_timestamps={"action": [k / FPS for k in range(CHUNK)]}
        )
        dataset[0]  # loads the table: neither reader pays it
        start = time.process_time()
        with frames_in_memory():
            dataset[0]  # converts it
        conversion_s = time.process_time() - start
        seconds = {"stock": 0.0, "memory": 0.0}
        samples, equal = 0, True
        for block in range(blocks):
            stock_s, stock = _batches(dataset, per_block, seed=block)
            with frames_in_memory():
                memory_s, memory = _batches(dataset, per_block, seed=block)
            seconds["stock"] += stock_s
            seconds["memory"] += memory_s
            samples += sum(len(batch["index"]) for batch in stock)
            equal &= len(stock) == len(memory) and all(map(_equal, stock, memory))
        frames = len(dataset)
    per_sample_ms = {name: 1e3 * s / samples for name, s in seconds.items()}
    metrics = {
        "stock_ms_per_sample": per_sample_ms["stock"],
        "memory_ms_per_sample": per_sample_ms["memory"],
        "speedup": per_sample_ms["stock"] / per_sample_ms["memory"],
        "conversion_s": conversion_s,
        "batches_equal": bool(equal),
    }
    metrics["passed"] = {"speedup_min": metrics["speedup"] >= TARGETS["speedup_min"], "batches_equal": equal}
    rows = [
        {
            "reader": "LeRobot's DatasetReader (stock)",
            "ms_per_sample": per_sample_ms["stock"],
            "x_stock": 1.0,
        },
        {
            "reader": "frames from memory",
            "ms_per_sample": per_sample_ms["memory"],
            "x_stock": per_sample_ms["memory"] / per_sample_ms["stock"],
        },
    ]
    settings = {
        "frames": frames,
        "episodes": episodes,
        "fps": FPS,
        "chunk": CHUNK,
        "batch_size": BATCH,
        "blocks": blocks,
        "batches_per_block": per_block,
        "samples_per_reader": samples,
        "baseline": "LeRobot 0.6.1's DatasetReader.get_item, alternating blocks of the same shuffled batches",
        "targets": TARGETS,
    }
    print(f"{'reader':<34} {'CPU ms/sample':>14} {'x stock':>8}")
    for row in rows:
        print(f"{row['reader']:<34} {row['ms_per_sample']:>14.3f} {row['x_stock']:>8.3f}")
    print(
        f"speedup {metrics['speedup']:.0f}x (target >= {TARGETS['speedup_min']:.0f}x); conversion "
        f"{conversion_s:.2f} CPU s for {frames} frames; batches equal: {equal}"
    )
    write_benchmark("train-data", quick, settings, rows, metrics, output)
    return 0 if equal else 1  # the speed target is reported, a difference in the batches is an error
