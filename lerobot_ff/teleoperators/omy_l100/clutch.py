"""The clutch of the leader: relative teleoperation from the robot's pose at engage (no LeRobot, no bus).

Engaged at a robot TCP pose (the *anchor*), the robot target is the anchor moved by the leader's
mapped motion since engaging (:func:`relative_target`), so engaging never makes the robot jump.
Disengaged, the robot holds a pose: the last target after a disengage, else the robot's own pose.
Poses are ``[x, y, z, rx, ry, rz]`` (m, rotation vector rad) in the robot base frame.
"""

from __future__ import annotations

import threading

import numpy as np

from lerobot_ff.teleoperators.omy_l100.mapping import check_engage
from lerobot_ff.trajectory.so3 import closest_rotvec, compose_rotvec, rotvec_difference


def relative_target(
    mapped_pose: np.ndarray,
    mapped_at_engage: np.ndarray,
    anchor_pose: np.ndarray,
    translation_scale: float,
) -> np.ndarray:
    """Robot target (6,) after engaging: the anchor moved by the leader's motion since engaging.

    Translation: ``p_anchor + s (p - p_engage)``; rotation: ``R R_engage^T R_anchor`` (the leader's
    base-frame rotation since engaging applied to the anchor), so the target's angular velocity equals
    the mapped pose's and its linear velocity is ``s`` times the mapped pose's.
    """
    position = anchor_pose[:3] + translation_scale * (mapped_pose[:3] - mapped_at_engage[:3])
    rotation = compose_rotvec(rotvec_difference(mapped_pose[3:], mapped_at_engage[3:]), anchor_pose[3:])
    return np.concatenate([position, rotation])


class Clutch:
    """Engage, disengage and the robot target of each mapped leader pose.

    Thread-safe: the sampling thread asks for targets while the caller engages and disengages.
    ``max_distance_m`` / ``max_angle_rad`` (None: unchecked) bound how far the mapped leader pose may
    be from the robot when engaging.
    """

    def __init__(self, translation_scale: float, max_distance_m: float | None, max_angle_rad: float | None):
        self.translation_scale = translation_scale
        self.max_distance_m = max_distance_m
        self.max_angle_rad = max_angle_rad
        self._lock = threading.Lock()
        self._anchor: np.ndarray | None = None  # (6,) robot TCP pose at engage; None: not engaged
        self._mapped_at_engage: np.ndarray | None = None  # (6,) mapped leader pose at engage
        self._target: np.ndarray | None = None  # (6,) latest target while engaged
        self._hold: np.ndarray | None = None  # (6,) pose to hold while not engaged

    @property
    def engaged(self) -> bool:
        return self._anchor is not None

    def engage(self, mapped_pose: np.ndarray, robot_pose: np.ndarray) -> None:
        """Engage at the robot TCP pose; ``ValueError`` naming the gap when the mapped leader pose is
        farther from it than the limits."""
        check_engage(mapped_pose, robot_pose, self.max_distance_m, self.max_angle_rad)
        with self._lock:
            self._anchor = np.array(robot_pose, dtype=float)
            self._mapped_at_engage = np.array(mapped_pose, dtype=float)
            self._target = self._anchor.copy()
            self._hold = self._anchor.copy()

    def disengage(self) -> None:
        """Open the clutch: the robot holds the last target."""
        with self._lock:
            if self._target is not None:
                self._hold = self._target
            self._anchor = self._mapped_at_engage = self._target = None

    def target(self, mapped_pose: np.ndarray) -> np.ndarray | None:
        """The robot target (6,) for the mapped leader pose, its rotation vector continuous with the
        previous target's; None while not engaged."""
        with self._lock:
            if self._anchor is None:
                return None
            target = relative_target(
                mapped_pose, self._mapped_at_engage, self._anchor, self.translation_scale
            )
            target[3:] = closest_rotvec(target[3:], self._target[3:])
            self._target = target
            return target.copy()

    def hold(self, robot_pose: np.ndarray, replace: bool = True) -> None:
        """While not engaged, make ``robot_pose`` (6,) the pose to hold; ``replace=False`` only when
        none is known yet (after a disengage the robot keeps holding the last target)."""
        with self._lock:
            if self._anchor is None and (replace or self._hold is None):
                self._hold = np.array(robot_pose, dtype=float)

    def command(self) -> np.ndarray | None:
        """The pose the robot should be at now: the latest target while engaged, else the pose to hold
        (None: no robot pose known yet)."""
        with self._lock:
            pose = self._target if self._anchor is not None else self._hold
            return None if pose is None else pose.copy()
