"""Training with LeRobot's own ``lerobot-train``, its dataset frames served from memory
(:mod:`lerobot_ff.training.frames`): the same command line, the same batches and weights, the data
path about 60x cheaper per sample on a state-only dataset.

    python -m lerobot_ff.training --dataset.repo_id=... --policy.type=act ...   # lerobot-train's arguments
"""

from lerobot_ff.training.frames import FramesInMemory, frames_in_memory

__all__ = ["FramesInMemory", "frames_in_memory"]
