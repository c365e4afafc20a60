"""ROBOTIS OMY-L100 leader arm: a LeRobot teleoperator producing TCP pose targets for ``ur_ff``.

Its jobs live beside it: the Dynamixel bus (:mod:`.bus`), the calibration (:mod:`.calibration`),
gravity compensation (:mod:`.gravity`), the clutch (:mod:`.clutch`) and the sampling thread that
feeds an attached robot at the device rate (:mod:`.stream`).
"""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_ff import rendezvous
from lerobot_ff.contracts import ACTION_KEYS, GRIPPER_KEY, POSE_KEYS, pose_from_keys
from lerobot_ff.teleoperators.omy_l100 import bus as omy_bus
from lerobot_ff.teleoperators.omy_l100.bus import ARM_JOINTS, RESOLUTION, TRIGGER
from lerobot_ff.teleoperators.omy_l100.calibration import (
    load_calibration,
    out_of_range_joints,
    run_calibration,
    save_calibration,
)
from lerobot_ff.teleoperators.omy_l100.clutch import Clutch
from lerobot_ff.teleoperators.omy_l100.config_omy_l100 import OmyL100Config
from lerobot_ff.teleoperators.omy_l100.gravity import GravityCompensation
from lerobot_ff.teleoperators.omy_l100.kinematics import handle_pose
from lerobot_ff.teleoperators.omy_l100.mapping import map_to_robot, ticks_to_radians, trigger_fraction
from lerobot_ff.teleoperators.omy_l100.stream import LeaderSample, LeaderStream

logger = logging.getLogger(__name__)

REFUSAL_LOG_PERIOD_S = 2.0  # auto-engage retries every action; say why it refuses this often


class OmyL100(Teleoperator):
    """ROBOTIS OMY-L100 leader arm (7 Dynamixels on one TTL bus through a U2D2)."""

    config_class = OmyL100Config
    name = "omy_l100"

    def __init__(self, config: OmyL100Config):
        self.base_pose = self.tool_rotvec = self.trigger_ticks = None  # from the calibration file
        super().__init__(config)
        self.config = config
        self.bus = None  # DynamixelMotorsBus, opened in connect() (it imports dynamixel_sdk)
        self.clutch = Clutch(
            config.translation_scale, config.engage_max_distance_m, config.engage_max_angle_rad
        )
        self.gravity = GravityCompensation(config, str(self))
        self.stream = LeaderStream(self._read_cycle, self.clutch, config, self.gravity.off, str(self))
        self._robot: Any = None
        self._feedback_pose: np.ndarray | None = None
        self._last_refusal_log_t = -math.inf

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
        """The leader's frame is known and the motors hold the stored zero (none stored: factory)."""
        zero_held = not self.calibration or (self.is_connected and self.bus.is_calibrated)
        return self.base_pose is not None and zero_held

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        self.bus = omy_bus.open_bus(self.config.port, self.config.baudrate, self.calibration)
        try:
            omy_bus.warn_if_latency_timer_slow(self.config.port)
            if not self.is_calibrated and self.base_pose is not None:
                logger.info(f"{self}: the motors lost the zero of {self.calibration_fpath}: writing it back")
                self.bus.disable_torque()
                omy_bus.write_motor_calibration(self.bus, self.calibration)
            elif not self.is_calibrated and calibrate:
                self.calibrate()
            self.configure()
            if self.is_calibrated:
                for problem in out_of_range_joints(omy_bus.read_joints(self.bus)):
                    logger.warning(
                        f"{self}: {problem}: is the zero off? (docs/omy-l100.md: 'Checking the zero')"
                    )
                self.stream.start()
            else:
                logger.warning(f"{self} is not calibrated: run lerobot-calibrate --teleop.type=omy_l100")
        except BaseException:
            self._close_bus()
            raise
        rendezvous.join_teleoperator(self)  # a connected robot is attached now, a later one on its connect
        logger.info(f"{self} connected.")

    @check_if_not_connected
    def calibrate(self) -> None:
        """Interactive: the handle aligned with the robot TCP, a straight stroke, the trigger; with
        ``calibrate_zero`` first the joint zero by hand (:func:`.calibration.run_calibration`)."""
        was_sampling = self.stream.stop()
        self.gravity.active = False
        self.bus.disable_torque()
        omy_bus.write_settings(self.bus, self.config)
        save_calibration(self.calibration_fpath, run_calibration(self.bus, self.config))
        self._load_calibration()
        self.bus.calibration = self.calibration
        logger.info(f"{self}: calibration saved to {self.calibration_fpath}")
        if was_sampling:
            self.configure()
            self.stream.start()

    def configure(self) -> None:
        """Arm joints passive (torque off) or, with ``gravity_compensation`` and once calibrated,
        holding their weight in current control mode; the trigger a spring at its released position."""
        self.gravity.active = False
        self.bus.disable_torque()
        omy_bus.write_settings(self.bus, self.config)
        self.bus.write("Goal_Current", TRIGGER, self.config.trigger_goal_current)
        if self.is_calibrated:
            self.bus.enable_torque(TRIGGER)
            self.bus.write("Goal_Position", TRIGGER, self.trigger_ticks[0], normalize=False)
            if self.config.gravity_compensation:
                self.gravity.start(self.bus)

    @check_if_not_connected
    def get_action(self) -> dict[str, float]:
        """Latest robot target ``x.pos .. rz.pos`` (m, rotvec rad, robot base frame) and ``gripper.pos``;
        engages first (``auto_engage``) once the robot's pose is known; not engaged: the pose to hold."""
        sample = self._latest_sample()
        if not self.clutch.engaged:
            robot_pose = self._robot_pose()
            if robot_pose is not None:
                self.clutch.hold(robot_pose, replace=False)
                if self.config.auto_engage:
                    try:
                        self.engage(robot_pose)
                    except ValueError as e:
                        self._log_refusal(str(e))
        pose = self.clutch.command()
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
        self._feedback_pose = pose
        self.clutch.hold(pose)

    @check_if_not_connected
    def disconnect(self) -> None:
        """Stop sampling, disengage and switch every motor's torque off (the arm is passive)."""
        rendezvous.leave(self)
        self._close_bus()
        logger.info(f"{self} disconnected.")

    def attach(self, robot: Any, stream: bool = False) -> None:
        """Link the robot this leader drives (None to unlink): its TCP pose (``get_observation()``)
        anchors engaging; with ``stream`` every decimated target also goes to its
        ``feed_stream(t, pose, gripper)`` (``ur_ff`` in ``stream`` reference mode)."""
        if stream and not callable(getattr(robot, "feed_stream", None)):
            raise ValueError(f"attach(stream=True) needs a robot with feed_stream(), got {robot!r}")
        self._robot = robot
        self.stream.feed(robot if stream else None)

    def meet(self, robot: Any, stream: bool) -> None:
        """Rendezvous (:mod:`lerobot_ff.rendezvous`): the robot connected in this process is the one this
        leader drives (the stock CLIs never link the two); ``stream``: it takes the samples."""
        self.attach(robot, stream=stream)

    def engage(self, robot_pose: np.ndarray | None = None) -> None:
        """Engage the clutch at the robot TCP pose (6,) (default: the attached robot's or the last
        feedback). Raises ``ValueError`` when the stream is stale or the mapped leader pose is far."""
        robot_pose = self._robot_pose() if robot_pose is None else np.asarray(robot_pose, dtype=float)
        if robot_pose is None:
            raise ValueError("engage() needs the robot TCP pose: pass it, attach(robot) or send_feedback()")
        sample = self._latest_sample()
        if sample.stale or self.stream.is_stale:
            raise ValueError(
                f"refusing to engage: the leader's stream is stale ({self.stream.read_errors} errors)"
            )
        self.clutch.engage(sample.mapped_pose, robot_pose)
        logger.info(f"{self} engaged at robot pose {np.round(robot_pose, 4).tolist()}")

    def disengage(self) -> None:
        """Open the clutch: the robot holds the last target; the leader can be repositioned."""
        self.clutch.disengage()

    def _read_cycle(self) -> tuple[np.ndarray, np.ndarray, float]:
        ticks = omy_bus.read_positions(self.bus)
        joints = ticks_to_radians([ticks[name] for name in ARM_JOINTS], RESOLUTION)
        self.gravity.hold(joints)
        mapped = map_to_robot(handle_pose(joints), self.base_pose, self.tool_rotvec)
        return joints, mapped, trigger_fraction(ticks[TRIGGER], *self.trigger_ticks)

    def _latest_sample(self) -> LeaderSample:
        if self.base_pose is None:
            raise RuntimeError(f"{self} is not calibrated: run lerobot-calibrate --teleop.type=omy_l100")
        return self.stream.wait_for_sample(0, timeout_s=self.config.stale_timeout_s * 10)

    def _robot_pose(self) -> np.ndarray | None:
        if self._robot is not None:
            observation = self._robot.get_observation()
            return np.array([observation[key] for key in POSE_KEYS], dtype=float)
        return self._feedback_pose

    def _log_refusal(self, message: str) -> None:
        now = self.stream.clock()
        if now - self._last_refusal_log_t >= REFUSAL_LOG_PERIOD_S:
            self._last_refusal_log_t = now
            logger.warning(message)

    def _close_bus(self) -> None:
        """Stop sampling, disengage, switch all torque off (5 retries each) and close the port."""
        self.stream.stop()
        self.disengage()
        self.gravity.active = False
        try:
            self.bus.disconnect(disable_torque=True)
        finally:
            if self.bus.port_handler.is_open:
                self.bus.port_handler.closePort()

    def _load_calibration(self, fpath=None) -> None:
        stored = load_calibration(fpath or self.calibration_fpath)
        self.calibration, self.trigger_ticks = stored.motors, tuple(stored.trigger_ticks)
        self.base_pose, self.tool_rotvec = np.array(stored.base_pose), np.array(stored.tool_rotvec)
