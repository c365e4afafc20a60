"""LeRobot's async inference in tests: the stock ``policy_server`` as a subprocess on 127.0.0.1 and
the stock ``RobotClient`` in this process (both from ``lerobot_ff.async_inference``, which the
benchmarks share)."""

from __future__ import annotations

from lerobot_ff.async_inference import robot_client_module  # noqa: F401  (the tests import it from here)
from lerobot_ff.async_inference.local_client import ClientRun  # noqa: F401
from lerobot_ff.async_inference.local_server import LocalPolicyServer, free_port  # noqa: F401
