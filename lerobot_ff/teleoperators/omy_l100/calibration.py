"""Calibration of the OMY-L100: where the leader stands relative to the robot, and its trigger.

The joint zero is the motors' own, as ROBOTIS ships and drives the arm: their stack writes no
homing offsets and reads tick 2048 as the URDF's zero (:func:`~.mapping.ticks_to_radians`). So the
procedure by default only maps the leader into the robot's base frame (align the handle with the
robot TCP, then a straight stroke) and measures the trigger's travel; nothing is written to the
motors and the file's ``motors`` section stays empty. With ``calibrate_zero`` (an arm whose zero
is off) a first step sets the zero by hand: the arm held in ``calibration_pose_deg``, the homing
offsets that make it read so are written (where they differ) and stored; each connect then checks
that the motors still hold them and writes them back if not.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import draccus
import numpy as np
from lerobot.motors import MotorCalibration

from lerobot_ff.teleoperators.omy_l100.bus import (
    ARM_JOINTS,
    JOINT_RANGES_DEG,
    RESOLUTION,
    TRIGGER,
    read_joints,
    write_if_changed,
)
from lerobot_ff.teleoperators.omy_l100.config_omy_l100 import OmyL100Config
from lerobot_ff.teleoperators.omy_l100.kinematics import handle_pose
from lerobot_ff.teleoperators.omy_l100.mapping import frame_calibration, homing_offsets_for_pose

MIN_TRIGGER_TRAVEL_TICKS = 100
RANGE_MARGIN_DEG = 10.0  # a joint this far outside its mechanical range means a wrong zero


@dataclasses.dataclass
class OmyL100Calibration:
    """What ``lerobot-calibrate --teleop.type=omy_l100`` stores (JSON, LeRobot's calibration dir)."""

    motors: dict[str, MotorCalibration]  # what the motors must hold; empty: their factory zero
    base_pose: list[float]  # (6,) leader base frame in the robot base frame (m, rotvec rad)
    tool_rotvec: list[float]  # (3,) rotation from the handle frame to the robot tool frame (rad)
    trigger_ticks: list[int] | None = None  # (released, squeezed) Present_Position of the trigger


def load_calibration(fpath: Path) -> OmyL100Calibration:
    with open(fpath) as f, draccus.config_type("json"):
        stored = draccus.load(OmyL100Calibration, f)
    if stored.trigger_ticks is None:  # an older file: its zero step homed the released trigger to 2048
        trigger = stored.motors[TRIGGER]
        squeezed = max(trigger.range_min, trigger.range_max, key=lambda ticks: abs(ticks - RESOLUTION // 2))
        stored.trigger_ticks = [RESOLUTION // 2, squeezed]
    return stored


def save_calibration(fpath: Path, stored: OmyL100Calibration) -> None:
    with open(fpath, "w") as f, draccus.config_type("json"):
        draccus.dump(stored, f, indent=4)


def run_calibration(bus: Any, config: OmyL100Config) -> OmyL100Calibration:
    """The interactive procedure, on a passive arm (torque off, drive modes set)."""
    steps = 4 if config.calibrate_zero else 3
    step = iter(range(1, steps + 1))

    def ask(instruction: str) -> None:
        input(f"[{next(step)}/{steps}] {instruction} and press ENTER...")

    motors: dict[str, MotorCalibration] = {}
    if config.calibrate_zero:
        pose_deg = _checked_pose_deg(config.calibration_pose_deg)
        ask(f"Hold the leader in its calibration pose {pose_deg.tolist()} deg (joint1..6)")
        motors = set_zero_by_hand(bus, np.deg2rad(pose_deg))
    robot_pose = np.asarray(config.calibration_robot_pose, dtype=float)
    ask(
        f"Align the handle with the robot TCP at {robot_pose.tolist()} (robot base frame: position and tool"
        " orientation), trigger released,"
    )
    pose_a = handle_pose(read_joints(bus))
    released = int(bus.read("Present_Position", TRIGGER, normalize=False))
    ask(
        f"Move the handle straight along the robot's {list(config.calibration_stroke_direction)} direction"
        " by about 20 cm, keep it there"
    )
    pose_b = handle_pose(read_joints(bus))
    base_pose, tool_rotvec = frame_calibration(
        pose_a, pose_b[:3], robot_pose, config.calibration_stroke_direction
    )
    ask("Squeeze the trigger fully, hold it")
    squeezed = int(bus.read("Present_Position", TRIGGER, normalize=False))
    if abs(squeezed - released) < MIN_TRIGGER_TRAVEL_TICKS:
        raise ValueError(
            f"the trigger moved {abs(squeezed - released)} ticks; squeeze it fully"
            f" (at least {MIN_TRIGGER_TRAVEL_TICKS} ticks) and calibrate again"
        )
    return OmyL100Calibration(motors, base_pose.tolist(), tool_rotvec.tolist(), [released, squeezed])


def set_zero_by_hand(bus: Any, pose_rad: np.ndarray) -> dict[str, MotorCalibration]:
    """Homing offsets that make the arm, held at ``pose_rad`` (6,) rad, read those angles; written
    where they differ. Returns what the motors now hold (all seven; the trigger keeps its zero)."""
    present = bus.sync_read("Present_Position", list(ARM_JOINTS), normalize=False)
    held = bus.sync_read("Homing_Offset", list(ARM_JOINTS), normalize=False)
    shafts = [present[j] - held[j] for j in ARM_JOINTS]
    offsets = homing_offsets_for_pose(shafts, pose_rad, RESOLUTION)
    write_if_changed(bus, "Homing_Offset", dict(zip(ARM_JOINTS, offsets.tolist(), strict=True)))
    bus.calibration = bus.read_calibration()
    return bus.calibration


def out_of_range_joints(joints_rad: np.ndarray) -> list[str]:
    """What reads more than ``RANGE_MARGIN_DEG`` outside its mechanical range (a zero that is off)."""
    joints_deg = np.rad2deg(joints_rad)
    return [
        f"{joint} reads {joints_deg[ARM_JOINTS.index(joint)]:.0f} deg, outside its range {low:.0f}..{high:.0f} deg"
        for joint, (low, high) in JOINT_RANGES_DEG.items()
        if not low - RANGE_MARGIN_DEG <= joints_deg[ARM_JOINTS.index(joint)] <= high + RANGE_MARGIN_DEG
    ]


def _checked_pose_deg(pose_deg: tuple[float, ...]) -> np.ndarray:
    pose_deg = np.asarray(pose_deg, dtype=float)
    for joint, (low, high) in JOINT_RANGES_DEG.items():
        value = pose_deg[ARM_JOINTS.index(joint)]
        if not low <= value <= high:
            raise ValueError(
                f"calibration_pose_deg puts {joint} at {value} deg, outside its range {low}..{high} deg"
            )
    return pose_deg
