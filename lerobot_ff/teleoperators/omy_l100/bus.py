"""The OMY-L100's Dynamixel bus: which motor is where, opening the bus, reads, and EEPROM writes.

The bus is LeRobot's ``DynamixelMotorsBus``; it imports ``dynamixel_sdk``, so it is built when the
leader connects. Every EEPROM item (control-table addresses below ``Torque_Enable``, 64) is read
before it is written and written only where it differs (:func:`write_if_changed`): EEPROM cells
survive a limited number of writes, and a leader connected many times a day should not spend them
rewriting the same values.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.motors import Motor, MotorCalibration, MotorNormMode

from lerobot_ff.teleoperators.omy_l100.mapping import ticks_to_radians

logger = logging.getLogger(__name__)

ARM_JOINTS = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
TRIGGER = "gripper"
# ID and model of each Dynamixel (ROBOTIS e-Manual, OMY-L100): joints 1-3 XH540-W150, joints 4-6
# XC330-T288, the trigger XC330-T181.
MOTOR_MODELS = {
    "joint1": (1, "xh540-w150"),
    "joint2": (2, "xh540-w150"),
    "joint3": (3, "xh540-w150"),
    "joint4": (4, "xc330-t288"),
    "joint5": (5, "xc330-t288"),
    "joint6": (6, "xc330-t288"),
    TRIGGER: (7, "xc330-t181"),
}
# Drive_Mode of IDs 2, 4, 6 (reverse bit) and 0 elsewhere, as ROBOTIS' own leader set-up writes them
# ("Drive Mode" of dxl1..dxl7 in open_manipulator's omy_l100_current.ros2_control.xacro, main
# branch), so that positive angles follow the URDF axes.
DRIVE_MODES = {"joint2": 1, "joint4": 1, "joint6": 1}
# Mechanical range of joint 2 (deg), ROBOTIS e-Manual; the others turn a full revolution.
JOINT_RANGES_DEG = {"joint2": (-70.0, 100.0)}
RESOLUTION = 4096  # ticks per turn of every X-series model used here


def open_bus(port: str, baudrate: int, calibration: dict[str, MotorCalibration]) -> Any:
    """LeRobot's ``DynamixelMotorsBus`` on ``port`` at ``baudrate`` (bit/s), connected: it pings
    every ID and checks every model number. Raises ``ConnectionError`` (port closed again)."""
    from lerobot.motors.dynamixel import DynamixelMotorsBus

    motors = {name: Motor(id_, model, MotorNormMode.DEGREES) for name, (id_, model) in MOTOR_MODELS.items()}
    bus = DynamixelMotorsBus(port=port, motors=motors, calibration=calibration)
    bus.port_handler.baudrate = baudrate  # openPort() opens at this rate
    try:
        bus.connect()
    except Exception as e:
        if bus.port_handler.is_open:
            bus.port_handler.closePort()
        raise ConnectionError(
            f"the OMY-L100 on {port} at {baudrate} bit/s does not answer as expected (IDs and models"
            f" {MOTOR_MODELS}):\n{e}"
        ) from e
    return bus


def write_if_changed(bus: Any, data_name: str, values: dict[str, int]) -> list[str]:
    """Write the raw ``values`` (by motor) of a control-table item only where the motor holds
    another value (read first; EEPROM items need torque off). Returns the motors written."""
    present = bus.sync_read(data_name, list(values), normalize=False)
    changed = [motor for motor, value in values.items() if int(present[motor]) != int(value)]
    for motor in changed:
        bus.write(data_name, motor, int(values[motor]), normalize=False)
    if changed:
        logger.info(f"OMY-L100: wrote {data_name} of {changed} (they held {[present[m] for m in changed]})")
    return changed


def write_motor_calibration(bus: Any, calibration: dict[str, MotorCalibration]) -> None:
    """Make the motors hold ``calibration`` (drive modes, homing offsets, position limits), writing
    only what differs; the bus caches it (``bus.is_calibrated`` compares against it)."""
    for data_name, field in (
        ("Drive_Mode", "drive_mode"),
        ("Homing_Offset", "homing_offset"),
        ("Min_Position_Limit", "range_min"),
        ("Max_Position_Limit", "range_max"),
    ):
        write_if_changed(bus, data_name, {motor: getattr(cal, field) for motor, cal in calibration.items()})
    bus.calibration = calibration


def read_positions(bus: Any) -> dict[str, int]:
    """Present_Position (ticks) of all seven motors, one sync read. A failed read raises
    ``ConnectionError``/``RuntimeError`` after dropping what is left of the broken answer, or its
    remains would be parsed as the next one."""
    try:
        return bus.sync_read("Present_Position", normalize=False)
    except (ConnectionError, RuntimeError):
        bus.port_handler.ser.reset_input_buffer()
        raise


def read_joints(bus: Any) -> np.ndarray:
    """Joint angles (6,) rad, URDF convention (tick 2048 is 0 rad)."""
    raw = bus.sync_read("Present_Position", list(ARM_JOINTS), normalize=False)
    return ticks_to_radians([raw[name] for name in ARM_JOINTS], RESOLUTION)


def usb_latency_timer_ms(port: str, sysfs_root: Path = Path("/sys/bus/usb-serial/devices")) -> int | None:
    """The FTDI latency timer (ms) of a serial ``port`` (symlinks resolved), or None if not an FTDI port."""
    entry = Path(sysfs_root) / Path(os.path.realpath(port)).name / "latency_timer"
    try:
        return int(entry.read_text().strip())
    except (OSError, ValueError):
        return None


def warn_if_latency_timer_slow(port: str) -> None:
    latency_ms = usb_latency_timer_ms(port)
    if latency_ms is not None and latency_ms != 1:
        logger.warning(
            f"OMY-L100: the USB latency timer of {port} is {latency_ms} ms, not 1 ms: reads will be slow"
            " (see docs/omy-l100.md, 'USB latency timer', for the udev rule)"
        )


def write_settings(bus: Any, config: Any) -> None:
    """The motors' EEPROM settings (torque off), each written only where the motor holds another
    value: Return_Delay_Time 0 (2 us instead of 500 us), ROBOTIS' drive modes, the arm in extended
    position mode (passive) or, for ``config.gravity_compensation``, current control, the trigger in
    current-based position mode (a spring) with ``config.trigger_current_limit``."""
    from lerobot.motors.dynamixel import OperatingMode

    arm = OperatingMode.CURRENT if config.gravity_compensation else OperatingMode.EXTENDED_POSITION
    write_if_changed(bus, "Return_Delay_Time", dict.fromkeys(bus.motors, 0))
    write_if_changed(bus, "Drive_Mode", {motor: DRIVE_MODES.get(motor, 0) for motor in bus.motors})
    write_if_changed(
        bus,
        "Operating_Mode",
        {**dict.fromkeys(ARM_JOINTS, arm.value), TRIGGER: OperatingMode.CURRENT_POSITION.value},
    )
    write_if_changed(bus, "Current_Limit", {TRIGGER: config.trigger_current_limit})
