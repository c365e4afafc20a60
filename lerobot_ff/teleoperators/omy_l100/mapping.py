"""Pure maps of the OMY-L100 leader: encoder ticks to joint angles, leader to robot frame, pose gaps.

No LeRobot, no Dynamixel: everything here is numpy/scipy and testable on its own.

Frames: a pose is ``[x, y, z, rx, ry, rz]`` (m, rotation vector rad). The calibration is the pose
of the leader base frame in the robot base frame (``base_pose``) plus the rotation from the leader's
handle frame to the robot's tool frame (``tool_rotvec``). The *mapped* pose of the handle is then
``T_base · T_handle · R_tool``: where the robot's TCP would be if it copied the handle 1:1.
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_ff.contracts import check_pose
from lerobot_ff.trajectory.so3 import compose_rotvec, rotation_matrix, rotvec_difference

TWO_PI = 2.0 * math.pi
MIN_STROKE_M = 0.05  # shortest horizontal calibration stroke that gives a usable yaw


def ticks_to_radians(ticks: np.ndarray, resolution: int) -> np.ndarray:
    """Joint angles (rad) from Present_Position ticks; half a turn (resolution/2) is 0 rad.

    ROBOTIS' own stack reads the OMY-L100 the same way (ticks x 0.0015339808 - pi at 4096 ticks per
    turn), with the homing offsets the motors hold: tick 2048 is the URDF's zero."""
    return (np.asarray(ticks, dtype=float) - resolution // 2) * (TWO_PI / resolution)


def radians_to_ticks(angles_rad: np.ndarray, resolution: int) -> np.ndarray:
    """Inverse of :func:`ticks_to_radians`, rounded to whole ticks (int64)."""
    return np.rint(np.asarray(angles_rad, dtype=float) * (resolution / TWO_PI) + resolution // 2).astype(
        np.int64
    )


def homing_offsets_for_pose(raw_ticks: np.ndarray, pose_rad: np.ndarray, resolution: int) -> np.ndarray:
    """Homing offsets (ticks) so that the arm, whose shafts contribute ``raw_ticks`` (Present_Position
    minus the Homing_Offset it holds), reads ``pose_rad`` through :func:`ticks_to_radians`.
    Dynamixel: Present_Position = actual position + Homing_Offset."""
    raw_ticks = np.asarray(raw_ticks, dtype=np.int64)
    pose_rad = np.asarray(pose_rad, dtype=float)
    if raw_ticks.shape != pose_rad.shape:
        raise ValueError(
            f"raw_ticks {raw_ticks.shape} and pose_rad {pose_rad.shape} must have the same shape"
        )
    return radians_to_ticks(pose_rad, resolution) - raw_ticks


def trigger_fraction(ticks: float, open_ticks: float, closed_ticks: float) -> float:
    """Trigger travel in [0, 1] (0 released, 1 fully squeezed), clipped; either direction of travel."""
    if open_ticks == closed_ticks:
        raise ValueError(f"trigger calibration has equal open and closed positions ({open_ticks} ticks)")
    return float(min(1.0, max(0.0, (ticks - open_ticks) / (closed_ticks - open_ticks))))


def frame_calibration(
    handle_pose_a: np.ndarray,
    handle_position_b: np.ndarray,
    robot_pose_a: np.ndarray,
    stroke_direction: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(base_pose (6,), tool_rotvec (3,))`` from two handle measurements (leader base frame).

    ``handle_pose_a``: the handle aligned with the robot TCP at ``robot_pose_a`` (robot base frame).
    ``handle_position_b``: the handle after a straight stroke from A along ``stroke_direction``
    (robot base frame). Both bases are taken as level (z up): the stroke's horizontal direction gives
    the base yaw, point A the base position, and A's orientation the handle-to-tool rotation.
    """
    handle_pose_a = check_pose(handle_pose_a, "handle_pose_a")
    robot_pose_a = check_pose(robot_pose_a, "robot_pose_a")
    stroke_leader = np.asarray(handle_position_b, dtype=float)[:2] - handle_pose_a[:2]
    stroke_robot = np.asarray(stroke_direction, dtype=float)[:2]
    if not (np.all(np.isfinite(stroke_robot)) and np.linalg.norm(stroke_robot) > 0.0):
        raise ValueError(f"stroke_direction must have a horizontal component, got {stroke_direction}")
    if not np.linalg.norm(stroke_leader) >= MIN_STROKE_M:
        raise ValueError(
            f"the handle moved {np.linalg.norm(stroke_leader) * 1e3:.0f} mm horizontally between the two"
            f" calibration poses; move it at least {MIN_STROKE_M * 1e3:.0f} mm along the stroke direction"
        )
    yaw = math.atan2(stroke_robot[1], stroke_robot[0]) - math.atan2(stroke_leader[1], stroke_leader[0])
    yaw = math.remainder(yaw, TWO_PI)
    base_rotvec = np.array([0.0, 0.0, yaw])
    p_base = robot_pose_a[:3] - rotation_matrix(base_rotvec) @ handle_pose_a[:3]
    # R_tool = R_handle^T R_base^T R_robot (the inverse of a rotation vector is its negative)
    tool_rotvec = compose_rotvec(compose_rotvec(-handle_pose_a[3:], -base_rotvec), robot_pose_a[3:])
    return np.concatenate([p_base, base_rotvec]), tool_rotvec


def map_to_robot(handle_pose: np.ndarray, base_pose: np.ndarray, tool_rotvec: np.ndarray) -> np.ndarray:
    """Mapped pose (6,) in the robot base frame of the handle pose (6,) given in the leader base frame."""
    position = base_pose[:3] + rotation_matrix(base_pose[3:]) @ handle_pose[:3]
    rotation = compose_rotvec(compose_rotvec(base_pose[3:], handle_pose[3:]), tool_rotvec)
    return np.concatenate([position, rotation])


def pose_distance(pose_a: np.ndarray, pose_b: np.ndarray) -> tuple[float, float]:
    """(position distance m, rotation angle rad) between two poses."""
    distance = float(np.linalg.norm(pose_a[:3] - pose_b[:3]))
    return distance, float(np.linalg.norm(rotvec_difference(pose_a[3:], pose_b[3:])))


def check_engage(
    mapped_pose: np.ndarray,
    robot_pose: np.ndarray,
    max_distance_m: float | None,
    max_angle_rad: float | None,
) -> None:
    """Raise ``ValueError`` naming the gap when the mapped leader pose is too far from the robot."""
    mapped_pose = check_pose(mapped_pose, "mapped leader pose")
    robot_pose = check_pose(robot_pose, "robot TCP pose")
    distance, angle = pose_distance(mapped_pose, robot_pose)
    problems = []
    if max_distance_m is not None and distance > max_distance_m:
        problems.append(f"position {distance * 1e3:.0f} mm > {max_distance_m * 1e3:.0f} mm")
    if max_angle_rad is not None and angle > max_angle_rad:
        problems.append(f"orientation {math.degrees(angle):.0f} deg > {math.degrees(max_angle_rad):.0f} deg")
    if problems:
        raise ValueError(
            "refusing to engage: the leader's mapped pose is far from the robot TCP ("
            + "; ".join(problems)
            + f"). Mapped pose {np.round(mapped_pose, 3).tolist()}, robot pose {np.round(robot_pose, 3).tolist()}:"
            " move the leader towards the robot's pose and engage again."
        )
