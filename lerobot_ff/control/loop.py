"""The control loop: one pure ``tick(t)`` (reference -> controller -> safety -> driver), a
lock-step ``run_ticks(n)``, and :class:`RealTimeRunner`, which calls the same tick from its own
thread at the driver's rate (``initPeriod``/``waitPeriod`` on a UR).
"""

from __future__ import annotations

import gc
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lerobot_ff.control.admittance import AdmittanceController, pose_error
from lerobot_ff.control.driver import Driver, Gripper, RobotState, check_state
from lerobot_ff.control.safety import SafetyLayer, SafetyStop
from lerobot_ff.control.telemetry import TelemetryLog
from lerobot_ff.control.wrench import WrenchConditioner
from lerobot_ff.trajectory.reference import Accepted, Reference

logger = logging.getLogger(__name__)

COMMAND_INTERFACES = ("speedl", "servol")


class ControlLoopError(RuntimeError):
    """The control thread stopped; the message names the cause (``__cause__`` is the original)."""


def loop_stopped(cause: BaseException) -> ControlLoopError:
    """The error a caller sees once the control loop has stopped on ``cause`` (raise it ``from cause``)."""
    return ControlLoopError(f"the control loop stopped: {type(cause).__name__}: {cause}")


def wait_until(deadline: float, spin_s: float = 0.0005) -> None:
    """Sleep, then yield-spin the last ``spin_s`` s, until ``time.perf_counter() >= deadline``."""
    remaining = deadline - time.perf_counter()
    if remaining > spin_s:
        time.sleep(remaining - spin_s)
    while time.perf_counter() < deadline:
        time.sleep(0)  # releases the GIL while spinning


class LoopSnapshot(NamedTuple):
    """A consistent copy of what the control loop last measured (:meth:`ControlLoop.snapshot`)."""

    tcp_pose: np.ndarray  # (6,) base frame, position m + rotation vector rad
    tcp_twist: np.ndarray  # (6,) [v m/s; w rad/s], base frame
    gripper_position: float  # measured gripper position in [0, 1]
    reference_update_time: float | None  # s, driver clock: the reference's last update (None: none yet)
    wrench: (
        np.ndarray
    )  # (6,) [N; N m] base frame: the conditioned wrench the law got that tick (NaN: inputs not finite)
    reference_pose: np.ndarray  # (6,) x_d the tick tracked: base frame, m + rotation vector rad


@dataclass
class TickResult:
    """What one tick sent. Arrays are the loop's buffers: valid until the next tick."""

    t: float = 0.0  # s, driver clock
    command: np.ndarray | None = None  # (6,) twist sent (speedL) or that produced the pose (servoL)
    pose_command: np.ndarray | None = None  # (6,) commanded pose
    limit_flags: int = 0  # bits of lerobot_ff.control.safety.Limit


class ControlLoop:
    """Tracks ``reference`` with ``controller`` on ``driver``, through ``safety``, logging ``telemetry``.

    Args:
        driver: the robot backend (:class:`lerobot_ff.control.driver.Driver`).
        reference: a reference mode (``lerobot_ff.trajectory.reference``).
        controller: the admittance law.
        safety: limits between the law and the driver.
        telemetry: the control-rate log ticks append to (swap it per episode with
            :meth:`swap_telemetry`).
        conditioner: wrench conditioning; default: the driver's frame, no filter.
        gripper: optional gripper, commanded from the tick when the target changes.
        command_interface: "speedl" (twist) or "servol" (integrated pose).
        servo_lookahead_s, servo_gain: servoL parameters (UR ranges 0.03-0.2 s, 100-2000).

    Threading: :attr:`lock` is held for a whole tick; every method that touches shared state
    (reference updates, gripper target, snapshots, telemetry swaps) takes it too.
    """

    def __init__(
        self,
        driver: Driver,
        reference: Reference,
        controller: AdmittanceController,
        safety: SafetyLayer,
        telemetry: TelemetryLog,
        *,
        conditioner: WrenchConditioner | None = None,
        gripper: Gripper | None = None,
        command_interface: str = "speedl",
        servo_lookahead_s: float = 0.1,
        servo_gain: float = 300.0,
    ):
        if command_interface not in COMMAND_INTERFACES:
            raise ValueError(
                f"command_interface must be one of {COMMAND_INTERFACES}, got {command_interface!r}"
            )
        self.driver = driver
        self.reference = reference
        self.controller = controller
        self.safety = safety
        # speedL's one acceleration (m/s^2; rad/s^2 for the rotation): the larger of the linear and
        # angular limits. ur_rtde's script calls URScript's speedl without aRot, so the robot ramps the
        # rotation at the same number. The safety layer already limits the change of both parts of the
        # command; the ramp only has to keep up with it. Given the linear limit (5), the rotation lagged
        # commands changing at up to 15 rad/s^2 and the stiff rotational admittance turned that lag
        # into a sustained oscillation at the angular speed limit.
        self.speedl_acceleration = max(
            safety.limits.max_linear_accel_mps2, safety.limits.max_angular_accel_radps2
        )
        self.telemetry = telemetry
        self.conditioner = conditioner or WrenchConditioner(frame=driver.wrench_frame)
        self.gripper = gripper
        self.command_interface = command_interface
        self.servo_lookahead_s = float(servo_lookahead_s)
        self.servo_gain = float(servo_gain)
        self.dt = float(driver.period_s)
        self.lock = threading.Lock()
        self.state: RobotState | None = None  # last state read by a tick (or reset)
        self.gripper_target: float | None = None  # [0, 1]
        self.gripper_position = 0.0  # measured (or echoed) gripper position, [0, 1]
        self.ticks = 0
        self._gripper_sent: float | None = None
        self._previous = np.zeros(6)  # twist sent last tick
        self._error = np.zeros(6)
        self._zero = np.zeros(6)
        self._pose = np.zeros(6)
        self._twist = np.zeros(6)
        self._wrench = np.zeros(6)  # conditioned wrench of the last tick (zero before the first)
        self._reference_pose = np.zeros(6)  # x_d of the last tick (the measured pose before the first)
        self._result = TickResult()

    # --- called by the owner (robot, env, experiment) -------------------------------------

    def reset(self, t: float | None = None) -> RobotState:
        """Read the robot and start everything at rest at its pose (reference at time t, s)."""
        with self.lock:
            state = self.driver.read_state()
            check_state(state)
            t = self.driver.now() if t is None else t
            self._store_state(state)
            self._wrench[:] = 0.0
            self._reference_pose[...] = self._pose
            self.reference.reset(self._pose.copy(), t)
            self.controller.reset(state.tcp_pose)
            self.conditioner.reset()
            self.safety.reset()
            self._previous[:] = 0.0
            return state

    def update_reference(self, t: float, pose: np.ndarray) -> None:
        """A new target / control point / device sample (6,) received at time t (s, driver clock)."""
        with self.lock:
            self.reference.update(t, pose)

    def offer_reference(self, t: float, pose: np.ndarray) -> Accepted:
        """An action's target / control point (6,) at time t (s, driver clock), stored as the reference
        decides between two ticks (a tick may be about to use the newest point); what it did."""
        with self.lock:
            return self.reference.offer(t, pose)

    def reference_rest_time(self) -> float:
        """s (driver clock) from which the reference rests at its last target, until the next update."""
        with self.lock:
            return self.reference.rest_time

    def reset_reference(self, t: float, pose: np.ndarray | None = None) -> None:
        """Restart the reference at rest at time t (s) (after a pause in actions), at ``pose`` (6,)
        or, by default, where the reference is now (the measured pose if it cannot be sampled)."""
        with self.lock:
            if pose is None:
                try:
                    pose = self.reference.sample(t)[0]
                except ValueError:
                    pose = self._pose.copy()
            self.reference.reset(pose, t)

    def set_gripper(self, position: float) -> None:
        """Gripper target in [0, 1]; sent by the next tick."""
        with self.lock:
            self.gripper_target = min(max(float(position), 0.0), 1.0)

    def snapshot(self) -> LoopSnapshot:
        """Copies of the measured TCP pose and twist, the gripper position, the reference's last update
        time, and the conditioned wrench and reference pose of the same tick."""
        with self.lock:
            return LoopSnapshot(
                self._pose.copy(),
                self._twist.copy(),
                self.gripper_position,
                self.reference.last_update_time,
                self._wrench.copy(),
                self._reference_pose.copy(),
            )

    def swap_telemetry(self, telemetry: TelemetryLog) -> TelemetryLog:
        """Install a new log and return the old one (O(1) under the lock; save it outside)."""
        with self.lock:
            old, self.telemetry = self.telemetry, telemetry
            return old

    def telemetry_since(self, t: float) -> dict[str, np.ndarray]:
        """Copies of the installed log's rows with ``t >= t`` (s, driver clock), under the lock: keep
        ``t`` recent (a copy of the tail, not of the whole log, holds the control thread off)."""
        with self.lock:
            return self.telemetry.arrays(since=t)

    # --- the tick ------------------------------------------------------------------------

    def _store_state(self, state: RobotState) -> None:
        self.state = state
        self._pose[...] = state.tcp_pose
        self._twist[...] = state.tcp_twist

    def tick(self, t: float) -> TickResult:
        """One control step at time t (s, driver clock): read, sample, law, limits, command, log.

        Raises DriverError (robot refused or lost) and SafetyStop (force threshold; the robot is
        stopped first). The returned object is reused by the next tick.
        """
        with self.lock:
            return self._tick(t)

    def _tick(self, t: float) -> TickResult:
        driver, safety, controller, dt = self.driver, self.safety, self.controller, self.dt
        state = driver.read_state()
        check_state(state)
        self._store_state(state)
        x, xd = state.tcp_pose, state.tcp_twist
        safety.begin()
        try:
            x_d, xd_d, xdd_d = self.reference.sample(t)
            sampled = True
        except ValueError as exc:  # a bad reference state must not end control: rest instead
            logger.debug("reference could not be sampled at t = %.4f s: %s", t, exc)
            safety.reference_fault()
            x_d, xd_d, xdd_d, sampled = x, self._zero, self._zero, False
        stale = safety.is_stale(t, self.reference.last_update_time)
        finite = safety.check_inputs(x_d, xd_d, xdd_d, x, xd, state.wrench)
        wrench = self.conditioner(state.wrench, x, dt) if finite else self._zero
        if finite:  # thresholds on the measured wrench; the law gets the filtered one
            safety.check_force(self.conditioner.measured)
        self._wrench[...] = wrench if finite else math.nan  # no conditioned wrench on this tick
        self._reference_pose[...] = x_d
        rest = stale or not finite or not sampled or safety.stop_reason is not None
        if rest:
            target = self._zero
        else:
            safety.clip_reference_error(pose_error(x_d, x, self._error))
            controller.compute_acceleration(self._error, xd_d, xdd_d, xd, wrench)
            target = controller.integrate(dt)
        servo = self.command_interface == "servol"
        base = controller.pose if servo else x
        twist = safety.limit(target, self._previous, base[:3], dt, rest, None if servo else xd[:3])
        pose_command = controller.commit(twist, dt, None if servo else x)
        self._previous[...] = twist

        if safety.stop_reason is not None:
            self._log(t, x_d, xd_d, xdd_d, x, xd, wrench, twist)
            driver.stop()
            raise SafetyStop(safety.stop_reason)
        if servo:
            driver.command_pose(pose_command, dt, self.servo_lookahead_s, self.servo_gain)
        else:
            driver.command_twist(twist, self.speedl_acceleration, dt)
        self._update_gripper()
        self._log(t, x_d, xd_d, xdd_d, x, xd, wrench, twist)
        self.ticks += 1
        result = self._result
        result.t, result.command, result.pose_command, result.limit_flags = (
            t,
            twist,
            pose_command,
            safety.flags,
        )
        return result

    def _update_gripper(self) -> None:
        target = self.gripper_target
        if self.gripper is None:
            self.gripper_position = 0.0 if target is None else target
            return
        if target is not None and target != self._gripper_sent:
            self.gripper.move(target)
            self._gripper_sent = target
        self.gripper_position = self.gripper.position()

    def _log(self, t, x_d, xd_d, xdd_d, x, xd, wrench, twist) -> None:
        gripper_d = 0.0 if self.gripper_target is None else self.gripper_target
        self.telemetry.append(t, x_d, xd_d, xdd_d, x, xd, wrench, twist, self.safety.flags, gripper_d)

    def run_ticks(self, n: int) -> TickResult | None:
        """Lock-step: n x (init_period, tick(now), wait_period). Returns the last tick's result."""
        result = None
        for _ in range(n):
            start = self.driver.init_period()
            result = self.tick(self.driver.now())
            self.driver.wait_period(start)
        return result


class RealTimeRunner:
    """Runs ``loop.tick`` in its own thread, paced by the driver (``init_period``/``wait_period``).

    An exception in the thread (driver failure, safety stop) stops the robot, calls
    ``on_failure(exc)`` in the thread (e.g. to save telemetry) and is re-raised as
    :class:`ControlLoopError` by the next :meth:`check` in the caller's thread.

    Timing: the start-to-start period of every tick and its compute time are kept for the last
    ``history`` ticks; ``overruns`` counts ticks whose compute took longer than one period.
    While running, Python's GIL switch interval is lowered to a quarter period so a busy caller
    thread cannot hold the control thread off for the default 5 ms, and the objects alive at
    start are frozen out of the cyclic garbage collector (``gc.freeze``): a full collection of a
    LeRobot process's heap takes hundreds of ms and would stall every thread. With ``priority`` (1..99)
    the thread asks for SCHED_FIFO, as ur_rtde's ``rt_priority`` does; if the OS refuses, it
    logs a warning and runs with normal scheduling.
    """

    def __init__(
        self,
        loop: ControlLoop,
        on_failure: Callable[[BaseException], None] | None = None,
        history: int = 30000,
        name: str = "lerobot-ff-control",
        priority: int | None = None,
    ):
        self.loop = loop
        self.on_failure = on_failure
        self.name = name
        self.priority = priority
        self.realtime_scheduling = False  # True once the thread runs under SCHED_FIFO
        self.error: BaseException | None = None
        self.overruns = 0
        self.ticks = 0
        self._periods = np.zeros(history)  # s, start-to-start
        self._compute = np.zeros(history)  # s, init_period to end of tick
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._switch_interval: float | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        if self.running:
            raise RuntimeError("the control thread is already running")
        self.error = None
        self._stop.clear()
        self._switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch_interval, self.loop.dt / 4))
        gc.freeze()
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Ask the thread to finish its tick and exit; waits up to timeout_s s. Idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            if self._thread.is_alive():
                logger.error("control thread did not stop within %.1f s", timeout_s)
            self._thread = None
        if self._switch_interval is not None:
            sys.setswitchinterval(self._switch_interval)
            self._switch_interval = None
            gc.unfreeze()

    def check(self) -> None:
        """Raise :class:`ControlLoopError` (cause attached) if the control thread has failed."""
        if self.error is not None:
            raise loop_stopped(self.error) from self.error

    def stats(self) -> dict[str, float]:
        """Timing of the recorded ticks: period error (ms) and compute time (us) percentiles, and
        ``late_ticks``: ticks that started more than one period late (start-to-start > 2 periods)."""
        n = min(self.ticks, len(self._compute))
        periods = self._periods[: min(max(self.ticks - 1, 0), len(self._periods))]
        summary = {"ticks": self.ticks, "overruns": self.overruns}
        if n:
            compute_us = self._compute[:n] * 1e6
            summary["compute_median_us"] = float(np.median(compute_us))
            summary["compute_p99_us"] = float(np.percentile(compute_us, 99))
        if len(periods):
            error_ms = np.abs(periods - self.loop.dt) * 1e3
            summary["period_error_median_ms"] = float(np.median(error_ms))
            summary["period_error_p99_ms"] = float(np.percentile(error_ms, 99))
            summary["period_error_max_ms"] = float(error_ms.max())
            summary["late_ticks"] = int(np.count_nonzero(periods > 2 * self.loop.dt))
        return summary

    def _set_priority(self) -> None:
        """SCHED_FIFO at ``priority`` for this thread (needs CAP_SYS_NICE or an rtprio limit)."""
        if self.priority is None:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            self.realtime_scheduling = True
        except (OSError, AttributeError) as exc:
            logger.warning(
                "control thread keeps normal scheduling (SCHED_FIFO %s refused: %s)", self.priority, exc
            )

    def _run(self) -> None:
        loop, driver = self.loop, self.loop.driver
        size = len(self._periods)
        previous_start = None
        self._set_priority()
        try:
            while not self._stop.is_set():
                period_start = driver.init_period()
                start = time.perf_counter()
                if previous_start is not None:
                    self._periods[(self.ticks - 1) % size] = start - previous_start
                previous_start = start
                loop.tick(driver.now())
                busy = time.perf_counter() - start
                self._compute[self.ticks % size] = busy
                if busy > loop.dt:
                    self.overruns += 1
                self.ticks += 1
                driver.wait_period(period_start)
        except BaseException as exc:  # noqa: BLE001 - every failure must stop the robot
            self.error = exc
            logger.error("control loop stopped: %s: %s", type(exc).__name__, exc)
            try:
                driver.stop()
            except Exception as stop_error:  # noqa: BLE001
                logger.error("could not stop the robot after the failure: %s", stop_error)
            if self.on_failure is not None:
                try:
                    self.on_failure(exc)
                except Exception as callback_error:  # noqa: BLE001
                    logger.error("on_failure callback failed: %s", callback_error)
