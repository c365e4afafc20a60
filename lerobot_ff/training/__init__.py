"""Training with LeRobot's own ``lerobot-train``, its dataset frames served from memory
(:mod:`lerobot_ff.training.frames`): the same command line, the same batches and weights, the data
of a sample 37x cheaper on the policy study's state-only dataset (``lerobot-ff bench train-data``).

    python -m lerobot_ff.training --dataset.repo_id=... --policy.type=act ...   # lerobot-train's arguments
"""

from lerobot_ff.training.frames import FramesInMemory, frames_in_memory

__all__ = ["FramesInMemory", "frames_in_memory"]
