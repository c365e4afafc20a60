"""ROBOTIS OMY-L100 leader arm: a LeRobot teleoperator producing TCP pose targets for ``ur_ff``.

Life cycle: ``connect()`` opens the Dynamixel bus at 4 Mbps (LeRobot's ``DynamixelMotorsBus``,
which pings every ID and checks every model), checks the FTDI latency timer, loads or runs the
calibration, configures the motors (arm passive, or gravity-compensated in current mode; trigger a
current-limited spring) and starts the sampling thread. Each read cycle (:meth:`OmyL100.sample_once`)
turns encoder ticks into joint angles (and, with gravity compensation, writes the holding currents),
the handle pose (forward kinematics), the pose mapped into the robot base frame and, once
engaged, the robot target; velocities come from the trajectory core's ``StreamDifferentiator``.
``get_action()`` returns the latest target under ``ur_ff``'s action keys; a robot attached with
``attach(robot, stream=True)`` additionally receives every (decimated) sample through its
``feed_stream(t, pose, gripper)`` (``ur_ff``'s ``stream`` reference mode), in the sampling thread.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from typing import Any, Protocol

import draccus
import numpy as np
from lerobot.motors import Motor, MotorCalibration, MotorNormMode
from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_ff import rendezvous
from lerobot_ff.contracts import ACTION_KEYS, GRIPPER_KEY, POSE_KEYS, pose_from_keys
from lerobot_ff.teleoperators.omy_l100.config_omy_l100 import OmyL100Config
from lerobot_ff.teleoperators.omy_l100.kinematics import gravity_torques, handle_pose
from lerobot_ff.teleoperators.omy_l100.mapping import (
    Decimator,
    check_engage,
    frame_calibration,
    goal_currents,
    homing_offsets_for_pose,
    map_to_robot,
    radians_to_ticks,
    relative_target,
    ticks_to_radians,
    trigger_fraction,
    usb_latency_timer_ms,
)
from lerobot_ff.trajectory.finite_difference import StreamDifferentiator
from lerobot_ff.trajectory.so3 import closest_rotvec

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
# Torque constant (N·m/A: stall torque / stall current at 12 V) and Goal_Current unit (A) of the arm
# motors, ROBOTIS e-Manual. XC330-T288: 1.00 N·m at 0.88 A, unit 1.0 mA. XH540-W150: 7.1 N·m, at
# the 4.4 A the e-Manual gives for the XM540-W150 (same size, motor class and 152.3:1 gear), unit
# 2.69 mA. Stall figures: the real torque/current curve is not linear (gravity_compensation_scale).
MOTOR_CURRENT = {"xh540-w150": (7.1 / 4.4, 2.69e-3), "xc330-t288": (1.00 / 0.88, 1.0e-3)}
TORQUE_CONSTANTS_NM_PER_A = np.array([MOTOR_CURRENT[MOTOR_MODELS[j][1]][0] for j in ARM_JOINTS])
CURRENT_UNITS_A = np.array([MOTOR_CURRENT[MOTOR_MODELS[j][1]][1] for j in ARM_JOINTS])
# Drive_Mode reverse bit of IDs 2, 4, 6, as ROBOTIS configures them ("Drive Mode" 5 = reverse +
# time-based profile) in open_manipulator_description/ros2_control/omy_l100_position.ros2_control.xacro,
# so that positive angles follow the URDF axes.
DRIVE_MODES = {"joint2": 1, "joint4": 1, "joint6": 1}
# Mechanical range of joint 2 (deg), ROBOTIS e-Manual; the others turn a full revolution.
JOINT_RANGES_DEG = {"joint2": (-70.0, 100.0)}
RESOLUTION = 4096  # ticks per turn of every X-series model used here
MIN_TRIGGER_TRAVEL_TICKS = 100
OPEN_TRIGGER_TICKS = RESOLUTION // 2  # calibration puts the released trigger at half a turn
REFUSAL_LOG_PERIOD_S = 2.0  # auto-engage retries every action; say why it refuses this often


class StreamTarget(Protocol):
    """A robot fed by the leader at the device rate (``ur_ff`` in ``stream`` reference mode)."""

    def feed_stream(self, t: float | None, pose: np.ndarray, gripper: float | None) -> None:
        """One sample: pose (6,) robot base frame (m, rotvec rad) at ``t`` (s, robot clock; None: now)."""


@dataclasses.dataclass(frozen=True)
class LeaderSample:
    """One read cycle of the leader (all poses in the robot base frame)."""

    t: float  # s, clock of the sampling thread (time.perf_counter)
    seq: int  # number of good reads so far
    joints_rad: np.ndarray  # (6,) joint1..joint6
    mapped_pose: np.ndarray  # (6,) calibrated 1:1 map of the handle (m, rotvec rad)
    target: np.ndarray | None  # (6,) robot TCP target, None while not engaged
    twist: np.ndarray  # (6,) filtered FD velocity [m/s; rad/s] of the target (mapped pose, scaled)
    gripper: float  # trigger travel in [0, 1]
    stale: bool = False  # the latest read failed: this is the last good sample


@dataclasses.dataclass
class OmyL100Calibration:
    """What ``lerobot-calibrate --teleop.type=omy_l100`` stores (JSON, LeRobot's calibration dir)."""

    motors: dict[str, MotorCalibration]
    base_pose: list[float]  # (6,) leader base frame in the robot base frame (m, rotvec rad)
    tool_rotvec: list[float]  # (3,) rotation from the handle frame to the robot tool frame (rad)


@dataclasses.dataclass(frozen=True)
class _Engagement:
    anchor: np.ndarray  # (6,) robot TCP pose when engaged
    mapped_at_engage: np.ndarray  # (6,) mapped leader pose when engaged


def _limits_ticks(name: str) -> tuple[int, int]:
    """(Min, Max) position limits in ticks: the mechanical range where known, else a full turn."""
    if name not in JOINT_RANGES_DEG:
        return 0, RESOLUTION - 1
    low, high = radians_to_ticks(np.deg2rad(JOINT_RANGES_DEG[name]), RESOLUTION)
    return int(low), int(high)


def _motors() -> dict[str, Motor]:
    return {name: Motor(id_, model, MotorNormMode.DEGREES) for name, (id_, model) in MOTOR_MODELS.items()}


class OmyL100(Teleoperator):
    """ROBOTIS OMY-L100 leader arm (7 Dynamixels on one TTL bus through a U2D2)."""

    config_class = OmyL100Config
    name = "omy_l100"

    def __init__(self, config: OmyL100Config):
        self.base_pose: np.ndarray | None = None
        self.tool_rotvec: np.ndarray | None = None
        super().__init__(config)
        self.config = config
        self.bus = None  # DynamixelMotorsBus, built in connect() (it imports dynamixel_sdk)
        self.clock = time.perf_counter
        self.read_errors = 0
        self._lock = threading.Lock()
        self._new_sample = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._differentiator = StreamDifferentiator(
            config.velocity_cutoff_hz, dim=6, max_gap_s=config.stale_timeout_s
        )
        self._decimator = Decimator(config.stream_rate_hz)
        self._sample: LeaderSample | None = None
        self._last_good_t: float | None = None
        self._rate_origin: tuple[int, float] | None = None  # (seq, t) of the first good read of this stream
        self._stream_stale = False
        self._engagement: _Engagement | None = None
        self._hold_pose: np.ndarray | None = None
        self._robot: Any = None
        self._stream_target: StreamTarget | None = None
        self._thread_error: BaseException | None = None
        self._feedback_pose: np.ndarray | None = None
        self._last_refusal_log_t = -math.inf
        self._gravity_active = False  # arm torque on in current mode, Goal_Current written every read
        self._current_limits: np.ndarray | None = None  # (6,) the arm motors' Current_Limit (units)

    # --- LeRobot interface -------------------------------------------------------------------

    @property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_KEYS, float)

    @property
    def feedback_features(self) -> dict[str, type]:
        return dict.fromkeys(POSE_KEYS, float)

    @property
    def is_connected(self) -> bool:
        return self.bus is not None and self.bus.is_connected

    @property
    def is_calibrated(self) -> bool:
        return self.base_pose is not None and self.bus is not None and self.bus.is_calibrated

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        from lerobot.motors.dynamixel import DynamixelMotorsBus

        self.bus = DynamixelMotorsBus(port=self.config.port, motors=_motors(), calibration=self.calibration)
        self.bus.port_handler.baudrate = self.config.baudrate  # openPort() opens at this rate
        try:
            self.bus.connect()  # pings every ID and checks every model number
        except Exception as e:
            if self.bus.port_handler.is_open:
                self.bus.port_handler.closePort()
            raise ConnectionError(
                f"{self}: the OMY-L100 on {self.config.port} at {self.config.baudrate} bit/s does not answer"
                f" as expected (IDs and models {MOTOR_MODELS}):\n{e}"
            ) from e
        try:
            self._check_latency_timer()
            if not self.is_calibrated:
                if self.calibration and self.base_pose is not None:
                    logger.info(
                        f"{self}: writing the calibration file {self.calibration_fpath} to the motors"
                    )
                    self._write_motor_calibration(self.calibration)
                elif calibrate:
                    self.calibrate()
            self.configure()
            if self.is_calibrated:
                self._warn_if_out_of_range()
                self.start_sampling()
            else:
                logger.warning(f"{self} is not calibrated: run lerobot-calibrate --teleop.type=omy_l100")
        except BaseException:
            self._close_bus()
            raise
        rendezvous.join_teleoperator(self)  # a connected robot is attached now, a later one on its connect
        logger.info(f"{self} connected.")

    @check_if_not_connected
    def calibrate(self) -> None:
        """Interactive: joint zero pose, alignment with the robot TCP, a straight stroke, the trigger."""
        from lerobot.motors.dynamixel import OperatingMode

        was_sampling = self.stop_sampling()
        self._gravity_active = False
        pose_deg = np.asarray(self.config.calibration_pose_deg, dtype=float)
        for joint, (low, high) in JOINT_RANGES_DEG.items():
            value = pose_deg[ARM_JOINTS.index(joint)]
            if not low <= value <= high:
                raise ValueError(
                    f"calibration_pose_deg puts {joint} at {value} deg, outside its range {low}..{high} deg"
                )
        self.bus.disable_torque()
        for motor in self.bus.motors:
            self.bus.write("Operating_Mode", motor, OperatingMode.EXTENDED_POSITION.value)
            self.bus.write("Drive_Mode", motor, DRIVE_MODES.get(motor, 0))
        self.bus.reset_calibration()

        input(
            f"[1/4] Hold the leader in its calibration pose {pose_deg.tolist()} deg (joint1..6),"
            " trigger released, and press ENTER..."
        )
        raw = self.bus.sync_read("Present_Position", normalize=False)
        names = [*ARM_JOINTS, TRIGGER]
        targets = np.deg2rad([*pose_deg, 0.0])
        offsets = homing_offsets_for_pose([raw[n] for n in names], targets, RESOLUTION)
        calibration = {
            name: MotorCalibration(
                MOTOR_MODELS[name][0], DRIVE_MODES.get(name, 0), int(offset), *_limits_ticks(name)
            )
            for name, offset in zip(names, offsets, strict=True)
        }
        self.bus.write_calibration(calibration)

        robot_pose = np.asarray(self.config.calibration_robot_pose, dtype=float)
        input(
            f"[2/4] Align the handle with the robot TCP at {robot_pose.tolist()} (robot base frame: position"
            " and tool orientation) and press ENTER..."
        )
        pose_a = handle_pose(self._read_joints())
        input(
            f"[3/4] Move the handle straight along the robot's {list(self.config.calibration_stroke_direction)}"
            " direction by about 20 cm, keep it there and press ENTER..."
        )
        pose_b = handle_pose(self._read_joints())
        base_pose, tool_rotvec = frame_calibration(
            pose_a, pose_b[:3], robot_pose, self.config.calibration_stroke_direction
        )
        input("[4/4] Squeeze the trigger fully, hold it and press ENTER...")
        closed = int(self.bus.read("Present_Position", TRIGGER, normalize=False))
        if abs(closed - OPEN_TRIGGER_TICKS) < MIN_TRIGGER_TRAVEL_TICKS:
            raise ValueError(
                f"the trigger moved {abs(closed - OPEN_TRIGGER_TICKS)} ticks; squeeze it fully"
                f" (at least {MIN_TRIGGER_TRAVEL_TICKS} ticks) and calibrate again"
            )
        calibration[TRIGGER] = dataclasses.replace(
            calibration[TRIGGER],
            range_min=min(closed, OPEN_TRIGGER_TICKS),
            range_max=max(closed, OPEN_TRIGGER_TICKS),
        )
        self.bus.write_calibration(calibration)
        self.calibration = calibration
        self.base_pose, self.tool_rotvec = base_pose, tool_rotvec
        self._save_calibration()
        logger.info(f"{self}: calibration saved to {self.calibration_fpath}")
        if was_sampling:
            self.configure()
            self.start_sampling()

    def configure(self) -> None:
        """Arm joints passive (torque off, extended position mode) or, with ``gravity_compensation``
        and once calibrated, in current control mode with torque on, holding their weight; the trigger
        a spring at its open position (current-based position mode with a small current limit)."""
        from lerobot.motors.dynamixel import OperatingMode

        self._gravity_active = False
        self.bus.disable_torque()
        self.bus.configure_motors()  # Return_Delay_Time = 0 (2 us instead of 500 us)
        arm_mode = (
            OperatingMode.CURRENT if self.config.gravity_compensation else OperatingMode.EXTENDED_POSITION
        )
        for joint in ARM_JOINTS:
            self.bus.write("Operating_Mode", joint, arm_mode.value)
        self.bus.write("Operating_Mode", TRIGGER, OperatingMode.CURRENT_POSITION.value)
        self.bus.write("Current_Limit", TRIGGER, self.config.trigger_current_limit)
        self.bus.write("Goal_Current", TRIGGER, self.config.trigger_goal_current)
        if self.is_calibrated:
            self.bus.enable_torque(TRIGGER)
            self.bus.write("Goal_Position", TRIGGER, OPEN_TRIGGER_TICKS, normalize=False)
            if self.config.gravity_compensation:
                self._start_gravity_compensation()

    def _start_gravity_compensation(self) -> None:
        """Command the holding currents of the present pose, then switch the arm's torque on."""
        limits = self.bus.sync_read("Current_Limit", list(ARM_JOINTS), normalize=False)
        self._current_limits = np.array([limits[j] for j in ARM_JOINTS])
        self._write_gravity_currents(self._read_joints())
        self.bus.enable_torque(list(ARM_JOINTS))
        self._gravity_active = True
        logger.info(f"{self}: gravity compensation on (scale {self.config.gravity_compensation_scale})")

    def gravity_currents(self, joints_rad: np.ndarray) -> np.ndarray:
        """Goal_Current (6,) in each arm motor's units that holds the arm at ``joints_rad`` (6,) rad
        (times ``gravity_compensation_scale``), clipped to ``gravity_current_limit_a`` and to the
        motors' Current_Limit."""
        currents = goal_currents(
            self.config.gravity_compensation_scale * gravity_torques(joints_rad),
            TORQUE_CONSTANTS_NM_PER_A,
            CURRENT_UNITS_A,
            self.config.gravity_current_limit_a,
        )
        return np.clip(currents, -self._current_limits, self._current_limits)

    def _write_gravity_currents(self, joints_rad: np.ndarray) -> None:
        currents = self.gravity_currents(joints_rad)
        self.bus.sync_write("Goal_Current", dict(zip(ARM_JOINTS, currents.tolist(), strict=True)))

    def _gravity_off(self, reason: str) -> None:
        """Gravity compensation stops: torque off on every motor, each tried on its own (5 retries)."""
        if not self._gravity_active:
            return
        self._gravity_active = False
        logger.warning(
            f"{self}: {reason}: gravity compensation off, torque off on all motors (reconnect to resume)"
        )
        for motor in self.bus.motors:
            try:
                self.bus.disable_torque(motor, num_retry=5)
            except (ConnectionError, RuntimeError) as e:
                logger.error(f"{self}: could not switch {motor}'s torque off: {e}")

    @check_if_not_connected
    def get_action(self) -> dict[str, float]:
        """Latest robot target ``x.pos .. rz.pos`` (m, rotvec rad, robot base frame) and ``gripper.pos``.

        Engages first when ``auto_engage`` is set and the robot's pose is known. While not engaged
        (or when the stream is stale) it returns the pose to hold.
        """
        sample = self._latest_sample()
        if not self.is_engaged:
            robot_pose = self._robot_pose()
            if robot_pose is not None and self._hold_pose is None:
                self._hold_pose = robot_pose
            if robot_pose is not None and self.config.auto_engage:
                try:
                    self.engage(robot_pose)
                except ValueError as e:
                    self._log_refusal(str(e))
                sample = self._latest_sample()
        pose = sample.target if sample.target is not None else self._hold_pose
        if pose is None:
            raise RuntimeError(
                f"{self} is not engaged and knows no robot pose to hold: attach the robot (attach(robot)) or"
                " send its TCP pose with send_feedback({'x.pos': ..., ...}), then engage()"
            )
        return {**dict(zip(POSE_KEYS, pose.tolist(), strict=True)), GRIPPER_KEY: sample.gripper}

    def send_feedback(self, feedback: dict[str, float]) -> None:
        """The robot's TCP pose (``x.pos .. rz.pos``): the anchor for the next engage and the pose held
        while not engaged."""
        pose = pose_from_keys(feedback, "feedback (the robot TCP pose)")
        with self._lock:
            self._feedback_pose = pose
            if self._engagement is None:
                self._hold_pose = pose

    @check_if_not_connected
    def disconnect(self) -> None:
        """Stop sampling, disengage and switch every motor's torque off (the arm is passive)."""
        rendezvous.leave(self)
        self._close_bus()
        logger.info(f"{self} disconnected.")

    def _close_bus(self) -> None:
        """Stop sampling, disengage, switch all torque off (5 retries each) and close the port."""
        self.stop_sampling()
        self.disengage()
        self._gravity_active = False
        try:
            self.bus.disconnect(disable_torque=True)
        finally:
            if self.bus.port_handler.is_open:
                self.bus.port_handler.closePort()

    # --- calibration file (motors + frame) ---------------------------------------------------

    def _load_calibration(self, fpath=None) -> None:
        fpath = self.calibration_fpath if fpath is None else fpath
        with open(fpath) as f, draccus.config_type("json"):
            stored = draccus.load(OmyL100Calibration, f)
        self.calibration = stored.motors
        self.base_pose = np.asarray(stored.base_pose, dtype=float)
        self.tool_rotvec = np.asarray(stored.tool_rotvec, dtype=float)

    def _save_calibration(self, fpath=None) -> None:
        fpath = self.calibration_fpath if fpath is None else fpath
        stored = OmyL100Calibration(
            motors=self.calibration, base_pose=self.base_pose.tolist(), tool_rotvec=self.tool_rotvec.tolist()
        )
        with open(fpath, "w") as f, draccus.config_type("json"):
            draccus.dump(stored, f, indent=4)

    def _write_motor_calibration(self, calibration: dict[str, MotorCalibration]) -> None:
        self.bus.disable_torque()
        for motor, cal in calibration.items():
            self.bus.write("Drive_Mode", motor, cal.drive_mode)
        self.bus.write_calibration(calibration)

    # --- robot link and clutch ---------------------------------------------------------------

    def attach(self, robot: Any, stream: bool = False) -> None:
        """Link the robot this leader drives (None to unlink): its TCP pose (``get_observation()``)
        anchors engaging; with ``stream`` every decimated sample also goes to its
        ``feed_stream(t, pose, gripper)`` (``ur_ff`` in ``stream`` reference mode)."""
        if stream and not callable(getattr(robot, "feed_stream", None)):
            raise ValueError(
                f"attach(stream=True) needs a robot with feed_stream(t, pose, gripper), got {robot!r}"
            )
        with self._lock:
            self._robot = robot
            self._stream_target = robot if stream else None
            self._decimator.reset()

    def meet(self, robot: Any, stream: bool) -> None:
        """Rendezvous (:mod:`lerobot_ff.rendezvous`): the robot connected in this process is the one this
        leader drives (the stock CLIs never link the two); ``stream``: it takes the samples."""
        self.attach(robot, stream=stream)

    @property
    def is_engaged(self) -> bool:
        return self._engagement is not None

    def engage(self, robot_pose: np.ndarray | None = None) -> None:
        """Engage the clutch at the robot TCP pose (6,) (default: the attached robot's or the last
        feedback). Raises ``ValueError`` when the mapped leader pose is far from it."""
        robot_pose = self._robot_pose() if robot_pose is None else np.asarray(robot_pose, dtype=float)
        if robot_pose is None:
            raise ValueError("engage() needs the robot TCP pose: pass it, attach(robot) or send_feedback()")
        sample = self._latest_sample()
        if sample.stale or self.is_stream_stale:
            raise ValueError(
                f"refusing to engage: the leader's stream is stale ({self.read_errors} read errors)"
            )
        check_engage(
            sample.mapped_pose,
            robot_pose,
            self.config.engage_max_distance_m,
            self.config.engage_max_angle_rad,
        )
        with self._lock:
            self._engagement = _Engagement(
                anchor=robot_pose.copy(), mapped_at_engage=sample.mapped_pose.copy()
            )
            self._hold_pose = robot_pose.copy()
            self._sample = dataclasses.replace(sample, target=robot_pose.copy())
            self._decimator.reset()
        logger.info(f"{self} engaged at robot pose {np.round(robot_pose, 4).tolist()}")

    def disengage(self) -> None:
        """Open the clutch: the robot holds the last target; the leader can be repositioned."""
        with self._lock:
            if self._engagement is not None and self._sample is not None and self._sample.target is not None:
                self._hold_pose = self._sample.target.copy()
            self._engagement = None
            if self._sample is not None:
                self._sample = dataclasses.replace(self._sample, target=None)

    def _robot_pose(self) -> np.ndarray | None:
        if self._robot is not None:
            observation = self._robot.get_observation()
            return np.array([observation[key] for key in POSE_KEYS], dtype=float)
        return self._feedback_pose

    def _log_refusal(self, message: str) -> None:
        now = self.clock()
        if now - self._last_refusal_log_t >= REFUSAL_LOG_PERIOD_S:
            self._last_refusal_log_t = now
            logger.warning(message)

    # --- sampling ----------------------------------------------------------------------------

    def sample_once(self, t: float | None = None) -> LeaderSample | None:
        """One read cycle at time ``t`` (s, default ``clock()``); returns the latest sample (flagged
        stale when this read failed), or None before the first good read."""
        t = self.clock() if t is None else t
        try:
            raw = self.bus.sync_read("Present_Position", normalize=False)
        except (ConnectionError, RuntimeError) as e:
            return self._on_read_error(t, e)
        joints = ticks_to_radians([raw[name] for name in ARM_JOINTS], RESOLUTION)
        if self._gravity_active:
            try:
                self._write_gravity_currents(joints)
            except (ConnectionError, RuntimeError) as e:
                self._gravity_off(f"writing Goal_Current failed ({e})")
        mapped = map_to_robot(handle_pose(joints), self.base_pose, self.tool_rotvec)
        gripper = trigger_fraction(raw[TRIGGER], OPEN_TRIGGER_TICKS, self._trigger_closed_ticks())
        twist = self._differentiator.update(t, mapped)
        twist[:3] *= self.config.translation_scale
        with self._lock:
            target = None
            if self._engagement is not None:
                target = relative_target(
                    mapped,
                    self._engagement.mapped_at_engage,
                    self._engagement.anchor,
                    self.config.translation_scale,
                )
                previous = self._sample.target if self._sample is not None else None
                reference = previous if previous is not None else self._engagement.anchor
                target[3:] = closest_rotvec(target[3:], reference[3:])
            seq = 1 if self._sample is None else self._sample.seq + 1
            sample = LeaderSample(t, seq, joints, mapped, target, twist, gripper)
            self._sample = sample
            self._last_good_t = t
            self._rate_origin = (seq, t) if self._rate_origin is None else self._rate_origin
            self._stream_stale = False
            stream_target = self._stream_target
            self._new_sample.notify_all()
        if target is not None and stream_target is not None and self._decimator(t):
            self._feed(stream_target, target, gripper)
        return sample

    def _feed(self, stream_target: StreamTarget, target: np.ndarray, gripper: float) -> None:
        try:
            stream_target.feed_stream(None, target, gripper)  # None: stamped on the robot's clock
        except Exception as e:
            logger.error(f"{self}: the robot refused a stream sample ({e}); stopped streaming and disengaged")
            with self._lock:
                self._stream_target = None
            self.disengage()

    def _on_read_error(self, t: float, error: Exception) -> LeaderSample | None:
        self.read_errors += 1
        logger.debug(f"{self}: read failed: {error}")
        # Drop what is left of a broken answer, or its remains would be parsed as the next one.
        self.bus.port_handler.ser.reset_input_buffer()
        with self._lock:
            if self._sample is not None:
                self._sample = dataclasses.replace(self._sample, stale=True)
            became_stale = (
                not self._stream_stale
                and self._last_good_t is not None
                and t - self._last_good_t > self.config.stale_timeout_s
            )
            if became_stale:
                self._stream_stale = True
            self._new_sample.notify_all()
            sample = self._sample
        if became_stale:
            logger.warning(
                f"{self}: no good read for {t - self._last_good_t:.3f} s ({self.read_errors} read errors):"
                " the stream is stale, disengaging (the robot holds its last target)"
            )
            self.disengage()
            self._gravity_off("the stream is stale")
        return sample

    @property
    def is_stream_stale(self) -> bool:
        """True after ``stale_timeout_s`` without a good read."""
        return self._stream_stale

    @property
    def latest_sample(self) -> LeaderSample | None:
        return self._sample

    @property
    def sample_rate_hz(self) -> float:
        """Average rate of good reads since the stream (re)started (Hz)."""
        with self._lock:
            if self._rate_origin is None or self._sample.seq == self._rate_origin[0]:
                return 0.0
            return (self._sample.seq - self._rate_origin[0]) / (self._last_good_t - self._rate_origin[1])

    def wait_for_sample(self, after_seq: int = 0, timeout_s: float = 1.0) -> LeaderSample:
        """Block until a sample with ``seq > after_seq`` exists (sampling thread); raises TimeoutError."""
        with self._new_sample:
            if not self._new_sample.wait_for(
                lambda: self._sample is not None and self._sample.seq > after_seq, timeout=timeout_s
            ):
                raise TimeoutError(
                    f"{self}: no new sample within {timeout_s} s ({self.read_errors} read errors)"
                )
            return self._sample

    def _latest_sample(self) -> LeaderSample:
        if self.base_pose is None:
            raise RuntimeError(f"{self} is not calibrated: run lerobot-calibrate --teleop.type=omy_l100")
        if self._thread_error is not None:
            raise RuntimeError(
                f"{self}: the sampling thread failed: {self._thread_error!r}"
            ) from self._thread_error
        return self.wait_for_sample(0, timeout_s=self.config.stale_timeout_s * 10)

    def start_sampling(self) -> None:
        """Start the sampling thread (``connect()`` does once calibrated)."""
        self._thread_error = None
        self._restart_stream()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"{self} sampler", daemon=True)
        self._thread.start()

    def stop_sampling(self) -> bool:
        """Stop the sampling thread (then drive :meth:`sample_once` yourself); True if it was running."""
        if self._thread is None:
            return False
        self._stop.set()
        self._thread.join()
        self._thread = None
        self._restart_stream()
        return True

    def _restart_stream(self) -> None:
        """Forget the velocity history, decimation phase and rate origin: a new clock may follow."""
        with self._lock:
            self._differentiator.reset()
            self._decimator.reset()
            self._rate_origin = None

    def _run(self) -> None:
        period = 0.0 if self.config.sample_rate_hz is None else 1.0 / self.config.sample_rate_hz
        next_t = self.clock()
        try:
            while not self._stop.is_set():
                self.sample_once()
                if period:
                    next_t += period
                    self._stop.wait(max(0.0, next_t - self.clock()))
        except Exception as e:
            logger.exception(f"{self}: the sampling thread failed")
            self._thread_error = e
            self.disengage()
            self._gravity_off("the sampling thread failed")
            with self._lock:
                self._new_sample.notify_all()

    def _read_joints(self) -> np.ndarray:
        raw = self.bus.sync_read("Present_Position", ARM_JOINTS, normalize=False)
        return ticks_to_radians([raw[name] for name in ARM_JOINTS], RESOLUTION)

    def _trigger_closed_ticks(self) -> int:
        cal = self.calibration[TRIGGER]
        far_max = abs(cal.range_max - OPEN_TRIGGER_TICKS) >= abs(cal.range_min - OPEN_TRIGGER_TICKS)
        return cal.range_max if far_max else cal.range_min

    def _check_latency_timer(self) -> None:
        latency_ms = usb_latency_timer_ms(self.config.port)
        if latency_ms is not None and latency_ms != 1:
            logger.warning(
                f"{self}: the USB latency timer of {self.config.port} is {latency_ms} ms, not 1 ms: reads will be"
                " slow (see the README section 'USB latency timer' for the udev rule)"
            )

    def _warn_if_out_of_range(self) -> None:
        joints = np.rad2deg(self._read_joints())
        for joint, (low, high) in JOINT_RANGES_DEG.items():
            value = joints[ARM_JOINTS.index(joint)]
            if not low - 10.0 <= value <= high + 10.0:
                logger.warning(
                    f"{self}: {joint} reads {value:.0f} deg, outside its range {low:.0f}..{high:.0f} deg:"
                    " the calibration looks wrong, run lerobot-calibrate --teleop.type=omy_l100"
                )
