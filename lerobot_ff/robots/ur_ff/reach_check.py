"""``ur_ff``'s workspace check at connect (``workspace_reach_check``): can the arm follow the
commands everywhere in the box? See :mod:`lerobot_ff.control.reach`."""

from __future__ import annotations

import logging

import numpy as np

from lerobot_ff.control.reach import ReachReport, check_box
from lerobot_ff.control.safety import SafetyLimits

logger = logging.getLogger(__name__)

_warned: set[tuple] = set()  # the boxes already warned about in this process
_reports: dict[tuple, ReachReport] = {}  # checks of drivers whose every instance has the same kinematics


class WorkspaceReachError(ValueError):
    """The workspace box has points the arm cannot reach or follow (``workspace_reach_check="error"``)."""


def check_workspace_reach(driver, limits: SafetyLimits, rotvec: np.ndarray, mode: str) -> None:
    """Sample the box with the tool at ``rotvec`` (rad) through the driver's ``solve_pose``; ``mode``
    "warn" logs what is wrong (once per process and box), "error" raises
    :class:`WorkspaceReachError`, "off" does nothing. A driver without ``solve_pose`` is skipped."""
    solve = getattr(driver, "solve_pose", None)
    if mode == "off" or solve is None:
        return
    joint_speed_limit = getattr(driver, "joint_speed_limit_radps", None)
    key = (
        type(driver).__name__,
        tuple(np.round(getattr(driver, "tcp_offset", ()), 6)),
        tuple(limits.workspace_min_m),
        tuple(limits.workspace_max_m),
        tuple(np.round(rotvec, 3)),
        limits.max_linear_speed_mps,
    )
    # A simulated arm is the same model every time: the same box and tool give the same answer, so it
    # is computed once per process (0.4 s for a box mostly out of reach). A real controller is asked
    # at every connect (its TCP or calibration may have changed on the pendant).
    if key not in _reports or not getattr(driver, "same_kinematics_every_instance", False):
        _reports[key] = check_box(
            solve,
            limits.workspace_min_m,
            limits.workspace_max_m,
            rotvec,
            limits.max_linear_speed_mps,
            joint_speed_limit,
        )
    report = _reports[key]
    if report.ok:
        return
    message = (
        f"workspace box {tuple(limits.workspace_min_m)}..{tuple(limits.workspace_max_m)} m with the tool at "
        f"rotation vector {np.round(rotvec, 3).tolist()} rad: {report.describe()}. Near such points the arm "
        "cannot follow the commands and may leave the box (the safety layer's braking assumes it follows); "
        "shrink workspace_min_m / workspace_max_m to what the arm reaches, or lower max_linear_speed_mps"
    )
    if mode == "error":
        raise WorkspaceReachError(message + " (workspace_reach_check='error')")
    if key not in _warned:
        _warned.add(key)
        logger.warning("%s (workspace_reach_check='warn': logged once per process and box)", message)
