"""Configuration of the ROBOTIS OMY-L100 leader arm (LeRobot teleoperator type ``omy_l100``)."""

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("omy_l100")
@dataclass
class OmyL100Config(TeleoperatorConfig):
    # Serial port of the U2D2 (e.g. /dev/ttyUSB0 or /dev/serial/by-id/usb-FTDI_...).
    port: str
    # TTL bus rate, bit/s (the OMY-L100 ships at 4 Mbps).
    baudrate: int = 4_000_000

    # Sampling thread: target rate (Hz, None = as fast as the bus allows) and velocity low-pass (Hz).
    sample_rate_hz: float | None = None
    velocity_cutoff_hz: float | None = 20.0
    # A failed read keeps the last good sample, flagged stale; after this long (s) without a good
    # read the stream is stale: the clutch disengages, nothing is fed to the robot and get_action()
    # returns the last target, so the robot holds.
    stale_timeout_s: float = 0.1
    # Rate at which samples are fed to ur_ff's ``stream`` reference (None = every sample); the
    # paper's device-rate study uses 5, 15, 60 and 500 Hz.
    stream_rate_hz: float | None = None

    # Clutch: leader motion maps onto the robot TCP pose at engage, translations scaled by this.
    translation_scale: float = 1.0
    # Engage on the first action once the robot's pose is known (else call engage()).
    auto_engage: bool = True
    # Engaging is refused when the calibrated mapping of the leader is farther from the robot's TCP
    # than this (m, rad); None disables a check.
    engage_max_distance_m: float | None = 0.10
    engage_max_angle_rad: float | None = 0.5

    # Calibration (lerobot-calibrate --teleop.type=omy_l100, or the first connect without a file):
    # the robot TCP pose (m, rotation vector rad, robot base frame) the handle is aligned with, and
    # the robot base-frame direction of the straight stroke that follows. The joint zero is the
    # motors' factory zero (nothing written); calibrate_zero adds a first step for an arm whose zero
    # is off: hold the arm at calibration_pose_deg (deg, joint1..6; the URDF zero is the arm upright)
    # and the homing offsets that make it read so are written to the motors.
    calibration_robot_pose: tuple[float, ...] = (0.4, 0.0, 0.3, 3.141592653589793, 0.0, 0.0)
    calibration_stroke_direction: tuple[float, ...] = (1.0, 0.0, 0.0)
    calibrate_zero: bool = False
    calibration_pose_deg: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    # Trigger (joint 7) as a spring holding its released position: current-based position mode,
    # goal current and limit in the motor's units (XC330: 1 mA).
    trigger_goal_current: int = 60
    trigger_current_limit: int = 100

    # Gravity compensation: the arm joints in current control mode with torque on, each read cycle
    # commanding the currents that hold the arm's weight (URDF masses) at the pose just read, times
    # the scale; each joint's current is clipped to +- the limit (A). Off: the arm is passive.
    gravity_compensation: bool = False
    gravity_compensation_scale: float = 1.0
    gravity_current_limit_a: float = 1.5

    def __post_init__(self):
        for name, length in (
            ("calibration_pose_deg", 6),
            ("calibration_robot_pose", 6),
            ("calibration_stroke_direction", 3),
        ):
            if len(getattr(self, name)) != length:
                raise ValueError(f"{name} needs {length} numbers, got {getattr(self, name)}")
        if not self.stale_timeout_s > 0:
            raise ValueError(f"stale_timeout_s must be > 0 s, got {self.stale_timeout_s}")
        if not 0 <= self.gravity_compensation_scale <= 2:
            raise ValueError(
                f"gravity_compensation_scale must be in [0, 2], got {self.gravity_compensation_scale}"
            )
        if not self.gravity_current_limit_a > 0:
            raise ValueError(f"gravity_current_limit_a must be > 0 A, got {self.gravity_current_limit_a}")
        if not self.translation_scale > 0:
            raise ValueError(f"translation_scale must be > 0, got {self.translation_scale}")
