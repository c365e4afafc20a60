"""What ``ur_ff`` needs of LeRobot's async ``robot_client`` that drives it, checked before it connects.

The client executes one action per ``1 / fps`` s from a queue it fills with chunks from the policy
server and merges overlapping chunks with ``aggregate_fn_name`` (``lerobot.async_inference.configs``).
Its ``fps`` is the rate the robot's reference receives actions at, so it must be the robot's
``action_fps``: the finite difference divides each step by ``1 / action_fps`` (another rate scales
the velocity feedforward by ``fps / action_fps``), the spline takes one control point per knot
(faster points replace each other, slower ones leave the curve padding with the last point). A
client cannot feed ``stream`` mode (a teleoperator's samples).

The aggregate function acts only where chunks overlap. Behind the stock ``policy_server`` they do
not for ``ur_ff``: the server skips an observation whose state is within 1 (norm) of the last one it
inferred unless the client's queue has run empty, and ``ur_ff``'s state is in metres and radians, so
it infers only when the queue is empty. Where chunks do overlap (a server without that filter),
``lerobot-ff bench async-seams`` measured the smallest worst reference velocity jump around chunk
changes with ``average`` (0.5 old + 0.5 new) in both ``finite_difference`` and ``spline`` mode: a
blend splits one chunk change into two steps, entering the overlap (the new chunk's weight) and
leaving it (the old one's), and equal weights halve the larger (docs/async-inference.md);
``position`` mode takes the same poses as ``finite_difference`` without the feedforward. Another function runs with a warning.
"""

from __future__ import annotations

import logging
import math

logger = logging.getLogger(__name__)

# reference mode -> the aggregate function whose chunk seams jumped least (bench async-seams)
RECOMMENDED_AGGREGATE = {
    "position": "average",
    "finite_difference": "average",
    "spline": "average",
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
            "robot_client --aggregate_fn_name=%s with ur_ff in %s mode: where chunks overlap, %s made the "
            "smallest reference jumps at chunk changes (docs/async-inference.md; behind the stock "
            "policy_server they do not overlap for ur_ff); pass --aggregate_fn_name=%s",
            aggregate_fn_name,
            mode,
            recommended,
            recommended,
        )
