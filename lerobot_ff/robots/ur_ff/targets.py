"""What a validated ``ur_ff`` action or stream sample does to the reference.

- a position outside the workspace box is clipped onto it, a gripper value outside [0, 1] too;
- an all-zero pose (0.6.1's RTC queue zero-pads its prefix; the base origin is unreachable) is
  "no new target": the previous accepted action is repeated (before any, the measured pose is
  held); an all-zero stream sample is dropped;
- after a pause longer than ``stale_timeout_s`` (or before the first target) the reference
  restarts at rest where it is;
- spline mode: a point that arrives before the curve has used the newest one replaces it, with a
  warning once per burst (until the reference restarts).

Notes are logged on the robot's logger, where its user looks for them.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS
from lerobot_ff.control.safety import SafetyLimits


class ReferenceTargets:
    """Turns one robot's accepted actions into reference updates; keeps its last accepted action."""

    def __init__(self, limits: SafetyLimits, action_fps: float, logger: logging.Logger, name: str):
        self.limits = limits
        self.action_fps = action_fps  # Hz, the knots of spline mode
        self.logger = logger
        self.name = name  # the robot's, in the notes
        self._coalescing = False  # spline mode: points replaced since the reference last restarted
        self._zero_stream_noted = False  # an all-zero stream sample was noted once
        self.reset()

    def reset(self) -> None:
        """Forget the last accepted action (a new connection)."""
        self.last_pose: np.ndarray | None = None  # last accepted pose target / control point
        self.last_gripper: float | None = None

    def act(self, loop, now: Callable[[], float], pose: np.ndarray | None, gripper: float | None) -> dict:
        """Offer ``pose`` (6,) (None: stream mode, gripper only) and set ``gripper``; the accepted
        action. ``now``: the driver clock (s)."""
        if pose is not None and not np.any(pose):
            # 0.6.1's RTC queue zero-pads its prefix: no new target. Repeat the previous action; before
            # the first one hold the measured pose (the base origin would be taken as a real target).
            if self.last_pose is not None:
                pose, gripper = self.last_pose, self.last_gripper
            else:
                self.logger.info(
                    "%s: an all-zero pose before any action: holding the measured pose", self.name
                )
                pose, gripper = loop.snapshot().tcp_pose, None
        accepted = {}
        if pose is not None:
            pose = self._offer(loop, now(), self.clip(pose))
            accepted = dict(zip(POSE_KEYS, pose.tolist(), strict=True))
            self.last_pose = pose
        if gripper is not None:
            gripper = min(max(gripper, 0.0), 1.0)
            loop.set_gripper(gripper)
            accepted[GRIPPER_KEY] = gripper
            self.last_gripper = gripper
        return accepted

    def feed(self, loop, t: float, pose: np.ndarray, gripper: float | None) -> None:
        """Stream mode: one device sample at time ``t`` (s)."""
        if np.any(pose):
            loop.update_reference(t, self.clip(pose))
        elif not self._zero_stream_noted:
            # As in act: the base origin is no target. The sample is dropped, so a stream of zeros
            # goes stale and the robot comes to rest where it is.
            self._zero_stream_noted = True
            self.logger.info(
                "%s: an all-zero stream pose is no sample: dropped (the stream goes stale)", self.name
            )
        if gripper is not None:
            loop.set_gripper(gripper)

    def clip(self, pose: np.ndarray) -> np.ndarray:
        """``pose`` with its position clipped onto the workspace box (a copy)."""
        pose = pose.copy()
        np.clip(pose[:3], self.limits.workspace_min_m, self.limits.workspace_max_m, out=pose[:3])
        return pose

    def _offer(self, loop, t: float, pose: np.ndarray) -> np.ndarray:
        """Offer one target / control point; restart the reference at its current pose after a pause.
        Returns what the reference follows (spline mode: the point stored)."""
        last = loop.snapshot().reference_update_time
        timeout = self.limits.stale_timeout_s
        if last is None or (timeout is not None and t - last > timeout):
            loop.reset_reference(t)
            self._coalescing = False
        accepted = loop.offer_reference(t, pose)
        if accepted.restarted:
            self._coalescing = False
        if accepted.replaced and not self._coalescing:
            self.logger.warning(
                "spline mode: control points arrive faster than action_fps = %g Hz: each knot takes the "
                "latest (lerobot-rollout returning home sends 50 Hz; a policy should send one per knot)",
                self.action_fps,
            )
        self._coalescing = self._coalescing or accepted.replaced
        return accepted.pose
