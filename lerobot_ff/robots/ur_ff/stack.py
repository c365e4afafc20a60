"""The control stack of one ``ur_ff`` connection, built from its config in one place: the driver,
the gripper, the :class:`~lerobot_ff.control.ControlLoop` (reference, admittance controller,
wrench conditioner, safety layer), the telemetry episodes and, in real time, the
:class:`~lerobot_ff.control.RealTimeRunner`.

:class:`ControlStack` holds them in this process. With ``control_process`` the robot uses
:class:`~lerobot_ff.robots.ur_ff.control_process.ProcessStack` instead, whose forked child opens a
``ControlStack`` and which holds clients with the same methods. The robot calls either the same
way: ``open``, ``check``, ``step`` (lock-step), ``come_to_rest``, ``close``, and reads ``driver``,
``loop``, ``runner``, ``episodes``.
"""

from __future__ import annotations

import time

import numpy as np

from lerobot_ff.control import (
    AdmittanceController,
    ControlLoop,
    RealTimeRunner,
    SafetyLayer,
    WrenchConditioner,
    critical_damping,
)
from lerobot_ff.control.loop import loop_stopped
from lerobot_ff.control.safety import SafetyLimits
from lerobot_ff.trajectory.reference import make_reference

from .config_ur_ff import UrFfConfig
from .episodes import EpisodeTelemetry, idle_log
from .reach_check import check_workspace_reach
from .recording import recording_settings

BIAS_TICKS = 25  # control ticks averaged into the wrench bias at connect (50 ms at 500 Hz)
REST_WAIT_MARGIN_S = 0.05  # s of wall clock a disconnect waits beyond the reference's rest time


def build_loop(config: UrFfConfig, limits: SafetyLimits, driver, gripper) -> ControlLoop:
    """The control loop of ``config`` on ``driver`` (reference mode, gains, wrench conditioning)."""
    cfg = config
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
        damping=damping(cfg),
        acceleration_feedforward=cfg.acceleration_feedforward,
    )
    conditioner = WrenchConditioner(
        frame=driver.wrench_frame,
        deadband=(cfg.wrench_deadband_n, cfg.wrench_deadband_nm),
        cutoff_hz=cfg.wrench_cutoff_hz,
        # What zeroFtSensor leaves (and any sensor without it) is averaged away over the first ticks.
        bias_samples=BIAS_TICKS if cfg.zero_ft_on_connect else 0,
    )
    return ControlLoop(
        driver,
        reference,
        controller,
        SafetyLayer(limits),
        idle_log(),
        conditioner=conditioner,
        gripper=gripper,
        command_interface=cfg.command_interface,
        servo_lookahead_s=cfg.servo_lookahead_time_s,
        servo_gain=cfg.servo_gain,
    )


def damping(cfg: UrFfConfig) -> np.ndarray | None:
    """Diagonal damping (6,); a group left None is critically damped; None if both are (the
    controller's own critical damping)."""
    if cfg.damping_translation is None and cfg.damping_rotation is None:
        return None
    stiffness = np.repeat([cfg.stiffness_translation, cfg.stiffness_rotation], 3)
    mass = np.repeat([cfg.mass_translation, cfg.mass_rotation], 3)
    critical = np.diag(critical_damping(np.diag(stiffness), np.diag(mass)))
    for axes, given in ((slice(0, 3), cfg.damping_translation), (slice(3, 6), cfg.damping_rotation)):
        if given is not None:
            critical[axes] = given
    return critical


def come_to_rest(runner, loop, driver) -> None:
    """Real time: let the control thread run on until the reference has come to rest at its last
    target, so the robot stops where the last action asked (lerobot-rollout disconnects 20 ms
    after its last pose home; a spline trails it by 1-2 knots and rests lookahead + 2 knots after
    its last point, a linear finite difference one action period after its last target)."""
    if runner is None or not runner.running:
        return
    at_rest = loop.reference_rest_time()  # s, driver clock
    # Twice the wait on the wall clock: a late control thread (a loaded machine) still gets there.
    deadline = time.monotonic() + 2.0 * max(at_rest - driver.now(), 0.0) + REST_WAIT_MARGIN_S
    while runner.running and driver.now() < at_rest and time.monotonic() < deadline:
        time.sleep(loop.dt)


class ControlStack:
    """Driver, gripper, control loop, telemetry episodes and (``backend.realtime``) the control
    thread of one connection, in this process."""

    def __init__(self, config: UrFfConfig, limits: SafetyLimits, backend):
        self.config = config
        self.limits = limits
        self.backend = backend  # .make_driver(), .make_gripper(driver), .realtime
        self.driver = None
        self.gripper = None
        self.loop: ControlLoop | None = None
        self.episodes: EpisodeTelemetry | None = None
        self.runner: RealTimeRunner | None = None
        self.failure: BaseException | None = None  # lock-step: what stopped the loop
        self._ticks_due = 0.0  # lock-step: control ticks owed to the next step (fraction)

    def open(self) -> None:
        """Connect the driver, configure the tool, check the workspace's reach, connect the gripper,
        build the loop at rest at the measured pose (the F/T bias estimated there), open the
        telemetry episodes and, in real time, start the control thread."""
        self.driver = self.backend.make_driver()
        self.driver.connect()
        try:
            self.configure()
            tool_rotvec = self.driver.read_state().tcp_pose[3:]  # rad, before any command moves it
            check_workspace_reach(self.driver, self.limits, tool_rotvec, self.config.workspace_reach_check)
            self.gripper = self.backend.make_gripper(self.driver)
            if self.gripper is not None:
                self.gripper.connect()
            loop = build_loop(self.config, self.limits, self.driver, self.gripper)
            loop.reset()
            if loop.conditioner.zeroing:
                # Estimate the F/T bias at rest, before any action can move the robot: a bias taken
                # during a motion holds an inertial force, a constant push (and pose offset) from then on.
                loop.run_ticks(loop.conditioner.bias_samples)
        except BaseException:
            self.driver.disconnect()
            raise
        self.loop = loop
        self.episodes = EpisodeTelemetry(
            loop, self.config.telemetry_dir, recording=recording_settings(self.config)
        )
        if self.backend.realtime:
            self.runner = RealTimeRunner(
                loop, on_failure=self._on_failure, priority=self.config.control_thread_priority
            )
            self.runner.start()

    def configure(self) -> None:
        """TCP offset, payload, and F/T zeroing (the robot must be at rest, nothing touching the tool)."""
        cfg = self.config
        self.driver.set_tcp(np.asarray(cfg.tcp_offset, dtype=float))
        if cfg.payload_mass_kg is not None:
            self.driver.set_payload(cfg.payload_mass_kg, np.asarray(cfg.payload_cog_m, dtype=float))
        if cfg.zero_ft_on_connect:
            self.driver.zero_wrench()

    def close(self) -> None:
        """Stop the control thread, save the open episode, stop the robot and close the driver and
        the gripper."""
        try:
            if self.runner is not None:
                self.runner.stop()
            if self.episodes is not None:
                self.episodes.stop()
        finally:
            self.driver.disconnect()
            if self.gripper is not None:
                self.gripper.disconnect()

    def check(self) -> None:
        """ControlLoopError if the control loop stopped (its thread failed, or a lock-step step)."""
        if self.runner is not None:
            self.runner.check()
        elif self.failure is not None:
            raise loop_stopped(self.failure) from self.failure

    def step(self, periods_per_step: float) -> None:
        """Lock-step: run ``periods_per_step`` control periods (the fractions carried over, so the
        steps stay on one tick grid); a failure stops the robot, saves the episode and is raised."""
        self._ticks_due += periods_per_step
        ticks = int(self._ticks_due)
        self._ticks_due -= ticks
        try:
            self.loop.run_ticks(ticks)
        except Exception as exc:
            try:
                self.driver.stop()
            finally:
                self._on_failure(exc)
            self.check()

    def come_to_rest(self) -> None:
        come_to_rest(self.runner, self.loop, self.driver)

    def _on_failure(self, exc: BaseException) -> None:
        """The control thread (or a lock-step step) failed: the robot is stopped; save the episode."""
        self.failure = exc
        self.episodes.stop()
