"""What ``ur_ff`` needs of LeRobot's async ``robot_client`` that drives it, checked before it connects.

The client executes one action per ``1 / fps`` s from a queue it fills with chunks from the policy
server and merges overlapping chunks with ``aggregate_fn_name`` (``lerobot.async_inference.configs``).
Its ``fps`` is the rate the robot's reference receives actions at, so it must be the robot's
``action_fps``: the finite difference divides each step by ``1 / action_fps`` (another rate scales
the velocity feedforward by ``fps / action_fps``), the spline takes one control point per knot
(faster points replace each other, slower ones leave the curve padding with the last point). A
client cannot feed ``stream`` mode (a teleoperator's samples). Which aggregate function keeps each
mode's reference smoothest is measured in ``lerobot-ff bench async-seams`` (docs/async-inference.md);
another one runs with a warning.
"""

from __future__ import annotations

import logging
import math

logger = logging.getLogger(__name__)

# reference mode -> the aggregate function whose chunk seams jumped least (bench async-seams)
RECOMMENDED_AGGREGATE = {
    "position": "latest_only",
    "finite_difference": "latest_only",
    "spline": "weighted_average",
}


class AsyncClientSettingsError(ValueError):
    """The async client's settings would break the robot's reference."""


def check_async_client(robot_config, client_fps: float, aggregate_fn_name: str) -> None:
    """Refuse a client rate other than ``action_fps`` or ``stream`` mode; warn about an aggregate
    function other than the mode's recommended one (:data:`RECOMMENDED_AGGREGATE`)."""
    mode = robot_config.reference_mode
    if mode == "stream":
        raise AsyncClientSettingsError(
            "ur_ff in reference_mode 'stream' follows a teleoperator's samples; a policy's actions need "
            "'position', 'finite_difference' or 'spline' (--robot.reference_mode)"
        )
    if not math.isclose(client_fps, robot_config.action_fps, rel_tol=1e-9):
        raise AsyncClientSettingsError(
            f"robot_client --fps={client_fps:g} sends an action every {1 / client_fps:.4f} s but ur_ff's "
            f"--robot.action_fps={robot_config.action_fps:g} ({mode} mode) reads one every "
            f"{1 / robot_config.action_fps:.4f} s: pass the same rate to both (the policy's training fps)"
        )
    recommended = RECOMMENDED_AGGREGATE[mode]
    if aggregate_fn_name != recommended:
        logger.warning(
            "robot_client --aggregate_fn_name=%s with ur_ff in %s mode: %s made the smallest reference "
            "jumps at chunk changes (docs/async-inference.md); pass --aggregate_fn_name=%s",
            aggregate_fn_name,
            mode,
            recommended,
            recommended,
        )
