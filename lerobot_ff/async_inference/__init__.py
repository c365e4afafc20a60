"""LeRobot's async inference (``lerobot.async_inference.robot_client`` against a ``policy_server``,
possibly on another machine) driving ``ur_ff``: :mod:`lerobot_ff.async_inference.hook` checks the
client's settings against the robot, refuses malformed chunks and stops the robot when the server
is lost. Importing this package is cheap; ``import lerobot_ff`` installs the hook once the client
module is imported (LeRobot 0.6.1 only).
"""

import contextlib
from pathlib import Path


def robot_client_module(log_dir: str | Path):
    """``lerobot.async_inference.robot_client``, imported with ``log_dir`` as the working directory:
    its logger writes ``logs/robot_client_<time>.log`` into the working directory at import."""
    with contextlib.chdir(log_dir):
        import lerobot.async_inference.robot_client as module
    return module
