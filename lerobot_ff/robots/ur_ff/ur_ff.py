"""The ``ur_ff`` LeRobot robot: a Universal Robot under admittance control with feedforward.

Life cycle: ``connect()`` opens the backend (ur_rtde or MuJoCo), sets TCP, payload and zeroes the
F/T sensor, connects gripper and cameras, starts the reference at rest at the measured pose and
starts the 500 Hz control thread (with ``control_process``, all of this but the cameras runs in a
child process: :mod:`lerobot_ff.robots.ur_ff.control_process`). ``send_action`` turns each action into a reference update;
``get_observation`` reads the control loop's latest measurement. ``disconnect()`` lets a spline
come to rest at its last control point, stops the thread and leaves the robot stopped. The math
lives in ``lerobot_ff.control`` and ``lerobot_ff.trajectory``; this file only wires it to LeRobot.

Actions (``x.pos .. rz.pos``, ``gripper.pos``): the TCP pose in the base frame (m, rotation vector
rad; in spline mode a B-spline control point) and the gripper in [0, 1]. Validation:

- a missing pose key, a key that is neither an action key nor an observation-style ``*.pos`` /
  ``*.vel`` scalar, or a value that is not a finite number raises ``ValueError`` in the caller;
  nothing reaches the reference, and the robot keeps tracking the previous one;
- a position outside the workspace box is clipped onto it and a gripper value outside [0, 1] is
  clipped; the returned action is what was accepted;
- an all-zero pose (0.6.1's RTC queue zero-pads its prefix; the base origin is unreachable) is
  read as "no new target": the previous accepted action is repeated (before any, the measured pose
  is held); in stream mode an all-zero ``feed_stream`` pose is dropped as no sample;
- extra observation keys that lerobot-rollout sends when it returns home are ignored;
- a loaded policy trained for another action space or recording controller is refused
  (:mod:`lerobot_ff.robots.ur_ff.policy_guard`; ``allow_mismatched_policy`` runs it);
- spline mode takes one control point per knot (``1 / action_fps``): a point that arrives before
  the curve has used the newest one replaces it (lerobot-rollout returns home at 50 Hz), so the
  curve stays C2 and follows the latest pose; a warning says so once per burst (until the actions
  pause and the reference restarts).

Stream mode: a teleoperator in the same process calls :meth:`UrFf.feed_stream` at its own rate;
``send_action`` then only sets the gripper.

Telemetry: the control-rate log is saved per episode as ``episode_XXXXXX.npz``
(:mod:`lerobot_ff.robots.ur_ff.episodes`). The dataset being recorded says where episodes are:
connecting installs hooks on ``LeRobotDataset`` (:mod:`lerobot_ff.robots.ur_ff.dataset_hooks`), so
stock lerobot-record writes each episode's log into ``<dataset root>/meta/ff_telemetry`` (or
``telemetry_dir``). Scripts call :meth:`UrFf.start_episode` / :meth:`UrFf.end_episode`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path

import numpy as np
from lerobot.cameras import make_cameras_from_configs
from lerobot.robots.robot import Robot
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected
from lerobot.utils.errors import DeviceNotConnectedError

from lerobot_ff import rendezvous
from lerobot_ff.contracts import (
    ENVIRONMENT_STATE_KEYS,
    GRIPPER_KEY,
    POSE_KEYS,
    VELOCITY_KEYS,
    check_pose,
    real_number,
)
from lerobot_ff.control import (
    AdmittanceController,
    ControlLoop,
    RealTimeRunner,
    SafetyLayer,
    WrenchConditioner,
    critical_damping,
)
from lerobot_ff.control.loop import loop_stopped
from lerobot_ff.control.process import ControlProcess, DriverClient, LoopClient, RunnerClient
from lerobot_ff.trajectory.reference import make_reference
from lerobot_ff.trajectory.so3 import RotvecUnwrapper

from . import dataset_hooks, exit_safety
from .actions import parse_action
from .config_ur_ff import UrFfConfig, safety_limits
from .control_process import EpisodesClient, start_control_process
from .drivers.rtde import RtdeDriver
from .episodes import EpisodeTelemetry, idle_log
from .policy_guard import PolicyGuard
from .reach_check import check_workspace_reach
from .recording import recording_settings
from .robotiq import RobotiqGripper

logger = logging.getLogger(__name__)

BIAS_TICKS = 25  # control ticks averaged into the wrench bias at connect (50 ms at 500 Hz)
REST_WAIT_MARGIN_S = 0.05  # s of wall clock a disconnect waits beyond the reference's rest time


class UrFf(Robot):
    """A UR (ur_rtde) or its MuJoCo twin, tracking action references with feedforward."""

    config_class = UrFfConfig
    name = "ur_ff"

    def __init__(self, config: UrFfConfig):
        super().__init__(config)
        self.config = config
        self.limits = safety_limits(config)
        self._observed_rotvec = RotvecUnwrapper()  # observations stay continuous through |r| = pi
        self._cube_rotvec = RotvecUnwrapper()  # likewise the cube's (sim_environment_state)
        self.cameras = make_cameras_from_configs(config.cameras) if config.backend == "rtde" else {}
        self.driver = None
        self.gripper = None
        # With config.control_process, the clients of what the control process hosts (LoopClient, ...).
        self.loop: ControlLoop | LoopClient | None = None
        self.runner: RealTimeRunner | RunnerClient | None = None
        self.episodes: EpisodeTelemetry | EpisodesClient | None = None  # this connection's telemetry episodes
        self.policy_guard = PolicyGuard(config)  # refuses a policy trained for another controller
        self._realtime = config.backend == "rtde" or config.sim_realtime
        self._failure: BaseException | None = None
        self._last_pose: np.ndarray | None = None  # last accepted pose target / control point
        self._last_gripper: float | None = None
        self._coalescing = False  # spline mode: points replaced since the reference last restarted
        self._zero_stream_noted = False  # stream mode: an all-zero sample was logged once
        self._sim_ticks_due = 0.0
        self.control_process: ControlProcess | None = (
            None  # the loop's process (config.control_process), while connected
        )

    # --- features --------------------------------------------------------------------------

    @property
    def _state_ft(self) -> dict[str, type]:
        keys = [
            *POSE_KEYS,
            GRIPPER_KEY,
            *(VELOCITY_KEYS if self.config.observe_twist else ()),
            *(ENVIRONMENT_STATE_KEYS if self.config.sim_environment_state else ()),
        ]
        return dict.fromkeys(keys, float)

    @property
    def _cameras_ft(self) -> dict[str, tuple]:
        if self.config.backend == "mujoco":
            return {name: (size[1], size[0], 3) for name, size in self.config.sim_cameras.items()}
        return {name: (cfg.height, cfg.width, 3) for name, cfg in self.config.cameras.items()}

    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        return {**self._state_ft, **self._cameras_ft}

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys((*POSE_KEYS, GRIPPER_KEY), float)

    @property
    def is_connected(self) -> bool:
        return self.loop is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate: a UR's kinematics are calibrated at the factory."""

    # --- life cycle ------------------------------------------------------------------------

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        dataset_hooks.install()  # a LeRobotDataset's episodes delimit the logs (refuses another LeRobot)
        self.policy_guard.check_remote()  # a policy on a policy server is named before the robot connects
        self._failure = None
        self._observed_rotvec.reset()
        self._cube_rotvec.reset()
        self._last_pose = self._last_gripper = None
        if self.config.control_process:
            # The child process runs _open_control and hosts what it builds; here, its clients.
            process = self.control_process = start_control_process(self)
            self.driver = DriverClient(process, clock=RtdeDriver.clock)  # the child's driver clock
            self.runner = RunnerClient(process)
            self.episodes = EpisodesClient(process)
            self.loop = LoopClient(process)
        else:
            self._open_control()
        try:
            for camera in self.cameras.values():
                camera.connect()
            if self.config.backend == "mujoco":  # set up the renderers now, so the first frame is on time
                self.driver.render_all(self.config.sim_cameras)
        except BaseException:
            self._close_connection()
            raise
        # The stock CLIs never link the teleoperator to the robot: the connected ones meet it here.
        rendezvous.join_robot(self, stream=self.config.reference_mode == "stream")
        exit_safety.stop_at_exit(self)  # a process that ends without disconnect() disconnects it
        logger.info(
            "%s connected (%s backend, %s mode%s).",
            self,
            self.config.backend,
            self.config.reference_mode,
            f", control process {self.control_process.pid}" if self.control_process else "",
        )

    def _open_control(self) -> None:
        """Driver, gripper and control loop (the F/T bias estimated at rest), the telemetry episodes
        and, in real time, the control thread: what the control process hosts with ``control_process``."""
        self.driver = self._make_driver()
        self.driver.connect()
        try:
            self.configure()
            tool_rotvec = self.driver.read_state().tcp_pose[3:]  # rad, before any command moves it
            check_workspace_reach(self.driver, self.limits, tool_rotvec, self.config.workspace_reach_check)
            self.gripper = self._make_gripper()
            if self.gripper is not None:
                self.gripper.connect()
            self.loop = self._make_loop()
            self.loop.reset()
            if self.loop.conditioner.zeroing:
                # Estimate the F/T bias at rest, before any action can move the robot: a bias taken
                # during a motion holds an inertial force, a constant push (and pose offset) from then on.
                self.loop.run_ticks(self.loop.conditioner.bias_samples)
        except BaseException:
            self.driver.disconnect()
            self.loop = None  # not connected
            raise
        self.episodes = EpisodeTelemetry(
            self.loop, self.config.telemetry_dir, recording=recording_settings(self.config)
        )
        if self._realtime:
            self.runner = RealTimeRunner(
                self.loop, on_failure=self._on_failure, priority=self.config.control_thread_priority
            )
            self.runner.start()

    def _close_control(self) -> None:
        """Stop the control thread, save the open episode, stop the robot and close the driver and
        the gripper (in the control process with ``control_process``: what closing it runs)."""
        try:
            if self.runner is not None:
                self.runner.stop()
            if self.episodes is not None:
                self.episodes.stop()
        finally:
            self.driver.disconnect()
            if self.gripper is not None:
                self.gripper.disconnect()

    def _close_connection(self) -> None:
        """Close the control (here or its process) and the cameras; not connected afterwards."""
        try:
            if self.control_process is not None:
                self.control_process.close()  # the child runs _close_control
            elif self.loop is not None:
                self._close_control()
        finally:
            for camera in self.cameras.values():
                if camera.is_connected:
                    camera.disconnect()
            self.loop = self.runner = self.episodes = self.control_process = None

    def configure(self) -> None:
        """TCP offset, payload, and F/T zeroing (the robot must be at rest, nothing touching the tool)."""
        cfg = self.config
        self.driver.set_tcp(np.asarray(cfg.tcp_offset, dtype=float))
        if cfg.payload_mass_kg is not None:
            self.driver.set_payload(cfg.payload_mass_kg, np.asarray(cfg.payload_cog_m, dtype=float))
        if cfg.zero_ft_on_connect:
            self.driver.zero_wrench()

    def _make_driver(self):
        cfg = self.config
        period_s = 1.0 / cfg.control_rate_hz
        if cfg.backend == "mujoco":
            from lerobot_ff.sim.driver import MujocoDriver

            size = next(iter(cfg.sim_cameras.values()), None)
            return MujocoDriver(
                period_s=period_s, realtime=cfg.sim_realtime, seed=cfg.sim_seed, camera_size=size
            )
        return RtdeDriver(
            cfg.robot_ip, period_s=period_s, watchdog_min_frequency_hz=cfg.watchdog_min_frequency_hz
        )

    def _make_gripper(self):
        if self.config.backend == "mujoco":
            return self.driver.gripper
        if self.config.gripper == "robotiq":
            return RobotiqGripper(self.config.robot_ip, port=self.config.gripper_port)
        return None

    def _make_loop(self) -> ControlLoop:
        cfg = self.config
        reference = make_reference(
            cfg.reference_mode,
            period_s=1.0 / cfg.action_fps,
            interpolation=cfg.interpolation,
            acceleration_feedforward=cfg.acceleration_feedforward,
            cutoff_hz=cfg.stream_cutoff_hz,
            max_point_step=cfg.spline_max_point_step,
        )
        controller = AdmittanceController(
            stiffness=(cfg.stiffness_translation, cfg.stiffness_rotation),
            mass=(cfg.mass_translation, cfg.mass_rotation),
            damping=None
            if cfg.damping_translation is None and cfg.damping_rotation is None
            else self._damping(),
            acceleration_feedforward=cfg.acceleration_feedforward,
        )
        conditioner = WrenchConditioner(
            frame=self.driver.wrench_frame,
            deadband=(cfg.wrench_deadband_n, cfg.wrench_deadband_nm),
            cutoff_hz=cfg.wrench_cutoff_hz,
            # What zeroFtSensor leaves (and any sensor without it) is averaged away over the first ticks.
            bias_samples=BIAS_TICKS if cfg.zero_ft_on_connect else 0,
        )
        return ControlLoop(
            self.driver,
            reference,
            controller,
            SafetyLayer(self.limits),
            idle_log(),
            conditioner=conditioner,
            gripper=self.gripper,
            command_interface=cfg.command_interface,
            servo_lookahead_s=cfg.servo_lookahead_time_s,
            servo_gain=cfg.servo_gain,
        )

    def _damping(self) -> np.ndarray:
        """Diagonal damping (6,); a group left None is critically damped (``critical_damping``)."""
        cfg = self.config
        stiffness = np.repeat([cfg.stiffness_translation, cfg.stiffness_rotation], 3)
        mass = np.repeat([cfg.mass_translation, cfg.mass_rotation], 3)
        critical = np.diag(critical_damping(np.diag(stiffness), np.diag(mass)))
        for axes, given in ((slice(0, 3), cfg.damping_translation), (slice(3, 6), cfg.damping_rotation)):
            if given is not None:
                critical[axes] = given
        return critical

    @check_if_not_connected
    def disconnect(self) -> None:
        """Let the reference come to rest, stop the control thread, save the open episode, stop the
        robot and close everything (the control process, with ``control_process``)."""
        rendezvous.leave(self)  # no more teleoperators or dataset events
        try:
            if self.runner is not None:
                self._let_reference_come_to_rest()
        finally:
            self._close_connection()
            logger.info("%s disconnected.", self)

    def _let_reference_come_to_rest(self) -> None:
        """Real time: the control thread runs on until the reference has come to rest at its last
        target, so the robot stops where the last action asked (lerobot-rollout disconnects 20 ms
        after its last pose home; a spline trails it by 1-2 knots and rests lookahead + 2 knots after
        its last point, a linear finite difference one action period after its last target)."""
        if not self.runner.running:
            return
        at_rest = self.loop.reference_rest_time()  # s, driver clock
        # Twice the wait on the wall clock: a late control thread (a loaded machine) still gets there.
        deadline = time.monotonic() + 2.0 * max(at_rest - self.driver.now(), 0.0) + REST_WAIT_MARGIN_S
        while self.runner.running and self.driver.now() < at_rest and time.monotonic() < deadline:
            time.sleep(self.loop.dt)

    # --- failures ----------------------------------------------------------------------------

    def _on_failure(self, exc: BaseException) -> None:
        """Control thread (or lock-step step) failed: the robot is stopped; save the episode."""
        self._failure = exc
        self.episodes.stop()

    def _raise_if_failed(self) -> None:
        if self.runner is not None:
            self.runner.check()
        elif self._failure is not None:
            raise loop_stopped(self._failure) from self._failure

    def _step_simulation(self) -> None:
        """Lock-step simulation: advance one action period of control ticks."""
        self._sim_ticks_due += self.config.control_rate_hz / self.config.action_fps
        ticks = int(self._sim_ticks_due)
        self._sim_ticks_due -= ticks
        try:
            self.loop.run_ticks(ticks)
        except Exception as exc:
            try:
                self.driver.stop()
            finally:
                self._on_failure(exc)
            self._raise_if_failed()

    # --- observation and action -----------------------------------------------------------------

    def now(self) -> float:
        """Seconds on the driver clock (the clock of reference updates and telemetry)."""
        return self.driver.now()

    @check_if_not_connected
    def get_observation(self) -> dict:
        self._raise_if_failed()
        self.episodes.observed(self.driver.now())
        measured = self.loop.snapshot()
        pose = measured.tcp_pose
        pose[3:] = self._observed_rotvec(pose[3:])
        observation = dict(zip(POSE_KEYS, pose.tolist(), strict=True))
        observation[GRIPPER_KEY] = float(measured.gripper_position)
        if self.config.observe_twist:
            observation.update(zip(VELOCITY_KEYS, measured.tcp_twist.tolist(), strict=True))
        if self.config.sim_environment_state:
            cube = self.driver.cube_pose()
            cube[3:] = self._cube_rotvec(cube[3:])
            observation.update(zip(ENVIRONMENT_STATE_KEYS, cube.tolist(), strict=True))
        if self.config.backend == "mujoco":
            observation.update(self.driver.render_all(self.config.sim_cameras))
        for name, camera in self.cameras.items():
            observation[name] = camera.read_latest()
        return observation

    @check_if_not_connected
    def send_action(self, action: Mapping) -> dict:
        """Validate ``action``, update the reference (and gripper); return what was accepted."""
        self._raise_if_failed()
        self.policy_guard.check()  # PolicyMismatchError before a mismatched policy's action moves the robot
        stream = self.config.reference_mode == "stream"
        pose, gripper = parse_action(action, require_pose=not stream)
        if not stream and not np.any(pose):
            # 0.6.1's RTC queue zero-pads its prefix: no new target. Repeat the previous action; before
            # the first one hold the measured pose (the base origin would be taken as a real target).
            if self._last_pose is not None:
                pose, gripper = self._last_pose, self._last_gripper
            else:
                logger.info("%s: an all-zero pose before any action: holding the measured pose", self)
                pose, gripper = self.loop.snapshot().tcp_pose, None
        accepted = {}
        if not stream:
            pose = self._update_pose_reference(self._clip_to_workspace(pose))
            accepted = dict(zip(POSE_KEYS, pose.tolist(), strict=True))
            self._last_pose = pose
        if gripper is not None:
            gripper = min(max(gripper, 0.0), 1.0)
            self.loop.set_gripper(gripper)
            accepted[GRIPPER_KEY] = gripper
            self._last_gripper = gripper
        if not self._realtime:
            self._step_simulation()
        return accepted

    @check_if_not_connected
    def step_without_action(self) -> None:
        """Lock-step simulation only: one action period of control ticks without an action, what the
        real-time control thread runs while the caller sends none (lerobot-rollout skips
        ``send_action`` while the policy has no action ready). The reference runs on, and after
        ``stale_timeout_s`` the robot rests. The period is counted as :meth:`send_action` counts its
        periods, so the actions that follow stay on the same tick grid."""
        self._raise_if_failed()
        if self._realtime:
            raise RuntimeError(
                "step_without_action is for the lock-step simulation (backend 'mujoco', sim_realtime "
                "False); in real time the control thread runs on by itself"
            )
        self._step_simulation()

    @check_if_not_connected
    def feed_stream(self, t: float | None, pose, gripper: float | None = None) -> None:
        """Stream mode: one device sample, pose (6,) base frame (m, rad), at time t (s on :meth:`now`'s
        clock; None = on receipt). Call from any thread at the device's rate."""
        self._raise_if_failed()
        if self.config.reference_mode != "stream":
            raise ValueError(
                f"feed_stream needs reference_mode='stream', this robot uses {self.config.reference_mode!r}"
            )
        pose = check_pose(pose, "stream pose")
        gripper = None if gripper is None else real_number(gripper, "gripper")
        t = self.driver.now() if t is None else real_number(t, "t")
        if np.any(pose):
            self.loop.update_reference(t, self._clip_to_workspace(pose))
        elif not self._zero_stream_noted:
            # As in send_action: the base origin is no target. The sample is dropped, so a stream of
            # zeros goes stale and the robot comes to rest where it is.
            self._zero_stream_noted = True
            logger.info("%s: an all-zero stream pose is no sample: dropped (the stream goes stale)", self)
        if gripper is not None:
            self.loop.set_gripper(gripper)

    def _clip_to_workspace(self, pose: np.ndarray) -> np.ndarray:
        pose = pose.copy()
        np.clip(pose[:3], self.limits.workspace_min_m, self.limits.workspace_max_m, out=pose[:3])
        return pose

    def _update_pose_reference(self, pose: np.ndarray) -> np.ndarray:
        """Offer one target / control point; restart the reference at its current pose after a pause.
        Returns what the reference follows (spline mode: the point stored)."""
        loop, t = self.loop, self.driver.now()
        last = loop.snapshot().reference_update_time
        timeout = self.limits.stale_timeout_s
        if last is None or (timeout is not None and t - last > timeout):
            loop.reset_reference(t)
            self._coalescing = False
        accepted = loop.offer_reference(t, pose)
        if accepted.restarted:
            self._coalescing = False
        if accepted.replaced and not self._coalescing:
            logger.warning(
                "spline mode: control points arrive faster than action_fps = %g Hz: each knot takes the "
                "latest (lerobot-rollout returning home sends 50 Hz; a policy should send one per knot)",
                self.config.action_fps,
            )
        self._coalescing = self._coalescing or accepted.replaced
        return accepted.pose

    # --- telemetry episodes (scripts; a recorded dataset delimits its own) ------------------------

    def start_episode(self, index: int, t0: float | None = None) -> None:
        """Start logging episode ``index``; ``t0`` (s, :meth:`now`'s clock, default now) is its first frame."""
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        self.episodes.start(index, t0)

    @check_if_not_connected
    def end_episode(self, path: str | Path | None = None) -> Path | None:
        """Save the episode's control-rate log to ``path`` (default ``<telemetry_dir>/episode_XXXXXX.npz``).

        Returns the file written, or None without an episode or without a place to save it.
        """
        return self.episodes.end(path)
