"""Safety layer between the admittance controller and the driver.

Every tick the commanded twist passes, in this order: non-finite inputs, force threshold and a
stale reference replace it by zero (rest); speed and per-tick step caps; the workspace box as a
per-axis velocity box (the braking speed towards each wall); acceleration. The acceleration limit
holds on every tick without exception, and it keeps the command inside the velocity box: a robot
that follows the commands (exactly, or as speedL at the acceleration limit) never leaves the
workspace (see :meth:`SafetyLayer._limit_change`). Each limit that changes the command sets its bit
in :attr:`SafetyLayer.flags` (logged in telemetry as ``limit_flags``) and increments its counter.
All arithmetic is on plain floats: nothing allocates per tick.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np


class Limit(enum.IntFlag):
    """Bits of ``limit_flags``: which limits acted on a tick."""

    NONFINITE = 1  # NaN/inf in the reference, the state, the wrench or the raw command: command rejected
    WORKSPACE = 2  # velocity towards a workspace wall reduced (braking speed of the wall)
    SPEED = 4  # linear or angular speed scaled down
    STEP = 8  # per-tick step (speed * dt) scaled down
    ACCELERATION = 16  # change of commanded twist per tick limited
    REFERENCE_ERROR = 32  # reference-error clipping (off by default)
    STALE = 64  # no reference update within the timeout: commanded to rest
    FORCE = 128  # external force or torque above threshold: robot stopped, loop ends
    REFERENCE = 256  # the reference could not be sampled (e.g. spline points outran the clock): rest


RETURN_TIME_S = 0.02  # s: a TCP beyond a wall is commanded back at (its excess / this) m/s ...
RETURN_SPEED_MPS = 0.005  # m/s: ... but never faster (a robot pushed far out comes back slowly)
OVERSHOOT_TIME_S = 0.01  # s: SafetyLimits.overshoot_time_s' default (see benchmarks/README.md, fuzz)


class SafetyStop(RuntimeError):
    """A limit that ends control (force threshold); the message names the measurement."""


@dataclass(frozen=True)
class SafetyLimits:
    """Limits on what reaches the robot. None disables the optional ones.

    Attributes:
        workspace_min_m, workspace_max_m: TCP position box (3,), base frame, m.
        max_linear_speed_mps, max_angular_speed_radps: commanded speed norms.
        max_linear_accel_mps2, max_angular_accel_radps2: change of the commanded twist per second;
            also the acceleration speedL is given, so the robot can follow the command.
        max_step_m, max_step_rad: largest commanded motion per control tick (|v| dt).
        force_threshold_n, torque_threshold_nm: measured |F|, |tau| (bias-compensated, not low-passed)
            above which the robot is stopped; a single control tick above is enough.
        stale_timeout_s: without a reference update for this long, the robot is brought to rest.
        overshoot_time_s: the arm's own run-on: it may still move this long at its measured TCP
            velocity after the commands would have stopped it (its servos' following error), so the
            room to each wall is counted from ``x + overshoot_time_s * xd``, and beyond a wall from
            there or from ``x`` the command returns. 0 counts from ``x`` alone (an arm that follows
            the commands exactly).
        reference_error_m, reference_error_rad: SERL-style clipping of the pose error ``x_d - x``.
            Off by default: it caps ``K e`` and therefore the force that pulls the robot along a
            fast reference, re-creating exactly the lag that feedforward removes.
    """

    workspace_min_m: tuple[float, float, float] = (-1.0, -1.0, -0.05)
    workspace_max_m: tuple[float, float, float] = (1.0, 1.0, 1.2)
    max_linear_speed_mps: float = 0.5
    max_angular_speed_radps: float = 1.5
    max_linear_accel_mps2: float = 5.0
    max_angular_accel_radps2: float = 15.0
    max_step_m: float = 0.002
    max_step_rad: float = 0.006
    force_threshold_n: float | None = 120.0
    torque_threshold_nm: float | None = 20.0
    stale_timeout_s: float | None = 0.5
    overshoot_time_s: float = OVERSHOOT_TIME_S
    reference_error_m: float | None = None
    reference_error_rad: float | None = None

    def __post_init__(self):
        low, high = np.asarray(self.workspace_min_m, float), np.asarray(self.workspace_max_m, float)
        if low.shape != (3,) or high.shape != (3,) or not np.all(low < high):
            raise ValueError(
                f"workspace_min_m {self.workspace_min_m} and workspace_max_m {self.workspace_max_m} must be "
                "(3,) positions (m) with min < max on every axis"
            )
        for name in (
            "max_linear_speed_mps",
            "max_angular_speed_radps",
            "max_linear_accel_mps2",
            "max_angular_accel_radps2",
            "max_step_m",
            "max_step_rad",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite positive number, got {value}")
        if not (math.isfinite(self.overshoot_time_s) and self.overshoot_time_s >= 0):
            raise ValueError(f"overshoot_time_s must be a finite number >= 0 s, got {self.overshoot_time_s}")
        for name in (
            "force_threshold_n",
            "torque_threshold_nm",
            "stale_timeout_s",
            "reference_error_m",
            "reference_error_rad",
        ):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite positive number or None, got {value}")


def _scale_to(x: float, y: float, z: float, limit: float) -> float:
    """Factor (<= 1) that brings the norm of (x, y, z) down to ``limit``."""
    norm = math.sqrt(x * x + y * y + z * z)
    return limit / norm if norm > limit else 1.0


class SafetyLayer:
    """Applies :class:`SafetyLimits` to each commanded twist; counts and flags what acted."""

    def __init__(self, limits: SafetyLimits | None = None):
        self.limits = limits or SafetyLimits()
        self.flags = 0  # bits of the last tick
        self.counts = {limit.name: 0 for limit in Limit}  # ticks each limit acted on
        self.output = np.zeros(6)
        self.stop_reason: str | None = None
        lim = self.limits
        self._low = tuple(float(v) for v in lim.workspace_min_m)
        self._high = tuple(float(v) for v in lim.workspace_max_m)
        # Per-axis deceleration of the braking curves: with all three axes braking at once the
        # change of the command stays within the linear acceleration limit.
        self._axis_decel = lim.max_linear_accel_mps2 / math.sqrt(3.0)
        self._dt = math.nan

    def reset(self) -> None:
        """Clear the latched force stop and the last flags (counters keep counting)."""
        self.flags = 0
        self.stop_reason = None

    def _flag(self, limit: Limit) -> None:
        bit = int(limit)  # plain int arithmetic: IntFlag operators cost microseconds
        if not self.flags & bit:
            self.flags |= bit
            self.counts[limit.name] += 1

    def begin(self) -> None:
        """Start a tick: clear the per-tick flags."""
        self.flags = 0

    def clip_reference_error(self, error: np.ndarray) -> None:
        """SERL-style clipping of the pose error (6,) in place; a no-op unless enabled."""
        lim = self.limits
        if lim.reference_error_m is None and lim.reference_error_rad is None:
            return
        for start, bound in ((0, lim.reference_error_m), (3, lim.reference_error_rad)):
            if bound is None:
                continue
            scale = _scale_to(*error[start : start + 3].tolist(), bound)
            if scale < 1.0:
                error[start : start + 3] *= scale
                self._flag(Limit.REFERENCE_ERROR)

    def check_inputs(self, *arrays: np.ndarray) -> bool:
        """True if every array is finite; otherwise flags NONFINITE (the command will be rest)."""
        total = 0.0
        for array in arrays:
            total += sum(array.tolist())
        if math.isfinite(total):
            return True
        self._flag(Limit.NONFINITE)
        return False

    def reference_fault(self) -> None:
        """Flag a reference that could not be sampled this tick (the command will be rest)."""
        self._flag(Limit.REFERENCE)

    def is_stale(self, t: float, last_update_time: float | None) -> bool:
        """True (and flagged) when the reference has not been updated within the timeout at time t (s)."""
        timeout = self.limits.stale_timeout_s
        if timeout is None:
            return False
        if last_update_time is None or t - last_update_time > timeout:
            self._flag(Limit.STALE)
            return True
        return False

    def check_force(self, wrench: np.ndarray) -> bool:
        """True (flagged, latched in :attr:`stop_reason`) when the force or torque of ``wrench`` (6,)
        (N, N m) exceeds its threshold. Give it the measured wrench (bias-compensated, unfiltered:
        :attr:`lerobot_ff.control.wrench.WrenchConditioner.measured`): a single sample above the
        threshold stops (no debounce), and the message names that value."""
        lim = self.limits
        fx, fy, fz, tx, ty, tz = wrench.tolist()
        force = math.sqrt(fx * fx + fy * fy + fz * fz)
        torque = math.sqrt(tx * tx + ty * ty + tz * tz)
        if lim.force_threshold_n is not None and force > lim.force_threshold_n:
            reason = f"external force {force:.1f} N exceeds force_threshold_n = {lim.force_threshold_n} N"
        elif lim.torque_threshold_nm is not None and torque > lim.torque_threshold_nm:
            reason = f"external torque {torque:.2f} N m exceeds torque_threshold_nm = {lim.torque_threshold_nm} N m"
        else:
            return False
        self._flag(Limit.FORCE)
        self.stop_reason = self.stop_reason or reason
        return True

    def limit(
        self,
        target: np.ndarray,
        previous: np.ndarray,
        position: np.ndarray,
        dt: float,
        rest: bool,
        velocity: np.ndarray | None = None,
    ) -> np.ndarray:
        """The twist (6,) to send: ``target`` (m/s, rad/s) after all limits.

        Args:
            target: the controller's twist.
            previous: the twist sent on the previous tick (finite by construction).
            position: (3,) position the command moves from (measured TCP, or the servoL target), m.
            dt: control period, s.
            rest: command zero (non-finite input, stale reference, force stop) instead of ``target``.
            velocity: (3,) measured TCP velocity (m/s), whose run-on (``overshoot_time_s``) the
                walls allow for; None (servoL: ``position`` is the target itself) for none.

        Returns the layer's output buffer (overwritten by the next call).
        """
        if dt != self._dt:
            self._set_period(dt)
        v = target.tolist()
        if not rest and not math.isfinite(sum(v)):  # a sum is NaN/inf if any entry is (or overflows)
            self._flag(Limit.NONFINITE)
            rest = True
        if rest:
            v = [0.0] * 6
        prev = previous.tolist()
        self._cap_speed(v, 0, self._linear_cap)
        self._cap_speed(v, 3, self._angular_cap)
        p = position.tolist()
        ahead = p
        lead = self.limits.overshoot_time_s
        if velocity is not None and lead > 0.0:
            u = velocity.tolist()
            ahead = [p[0] + lead * u[0], p[1] + lead * u[1], p[2] + lead * u[2]]
        box = None
        if math.isfinite(p[0] + p[1] + p[2] + ahead[0] + ahead[1] + ahead[2]):
            fastest = max(abs(v[0]), abs(v[1]), abs(v[2]), abs(prev[0]), abs(prev[1]), abs(prev[2]))
            if fastest > self._free_speed(p, ahead, prev):
                box = self._velocity_box(p, ahead, prev, returning=not rest)
                self._clip_to_box(v, box)
        self._limit_change(v, prev, 0, self._linear_change, box)
        self._limit_change(v, prev, 3, self._angular_change, None)
        self.output[...] = v
        return self.output

    def _cap_speed(self, v: list[float], start: int, cap: tuple[float, Limit]) -> None:
        """Speed (or step) cap: scale ``v[start:start + 3]`` down to the norm ``cap[0]``."""
        a, b, c = start, start + 1, start + 2
        scale = _scale_to(v[a], v[b], v[c], cap[0])
        if scale < 1.0:
            v[a], v[b], v[c] = v[a] * scale, v[b] * scale, v[c] * scale
            self._flag(cap[1])

    def _clip_to_box(self, v: list[float], box: list[tuple[float, float]]) -> None:
        for axis, (low, high) in enumerate(box):
            value = v[axis]
            if value > high or value < low:
                v[axis] = high if value > high else low
                self._flag(Limit.WORKSPACE)
        fitted = self._into_speed_ball(v[0], v[1], v[2], box)
        if fitted != (v[0], v[1], v[2]):
            v[0], v[1], v[2] = fitted
            self._flag(self._linear_cap[1])

    def _into_speed_ball(
        self, x: float, y: float, z: float, box: list[tuple[float, float]]
    ) -> tuple[float, float, float]:
        """A point of the velocity ``box`` (m/s) is brought within the linear speed cap along the way
        to the box's point nearest rest, so it stays in the box. Only a return (a bound that excludes
        rest, beyond a wall) can take a capped command past the cap; otherwise this changes nothing."""
        cx, cy, cz = (min(max(0.0, low), high) for low, high in box)  # at most the return speeds
        cap = self._linear_cap[0]
        if (cx == cy == cz == 0.0) or x * x + y * y + z * z <= cap * cap:
            return x, y, z
        gx, gy, gz = x - cx, y - cy, z - cz
        cc, cg, gg = cx * cx + cy * cy + cz * cz, cx * gx + cy * gy + cz * gz, gx * gx + gy * gy + gz * gz
        s = (-cg + math.sqrt(max(cg * cg - gg * (cc - cap * cap), 0.0))) / gg  # |c + s g| = cap
        return cx + s * gx, cy + s * gy, cz + s * gz

    def _limit_change(
        self,
        v: list[float],
        prev: list[float],
        start: int,
        budget: float,
        box: list[tuple[float, float]] | None,
    ) -> None:
        """Acceleration limit: the change of ``v[start:start + 3]`` from ``prev`` at most ``budget``
        (m/s or rad/s per tick), keeping ``v`` inside the per-axis velocity ``box`` when given.

        Inside the box and the speed ball sits ``q``, ``prev`` clipped to the box (and brought into
        the ball, :meth:`_into_speed_ball`, which only a return needs): the braking that
        the box demands (per axis at most ``a dt / sqrt(3)``, so ``|q - prev| <= a dt``). The
        command is the point farthest from ``q`` towards ``v`` that the budget reaches; every point
        of that segment lies in the box and the speed ball, both being convex. Without a box ``q``
        is ``prev`` (plain scaling of the change). If the robot did not follow (``|q - prev| >
        a dt``) the command moves towards ``q`` by the budget: acceleration first, then the box.
        """
        a, b, c = start, start + 1, start + 2
        dx, dy, dz = v[a] - prev[a], v[b] - prev[b], v[c] - prev[c]
        if dx * dx + dy * dy + dz * dz <= budget * budget:
            return
        self._flag(Limit.ACCELERATION)
        if box is None:
            qx, qy, qz = prev[a], prev[b], prev[c]
        else:
            qx, qy, qz = (min(max(prev[i], box[i][0]), box[i][1]) for i in (a, b, c))
            qx, qy, qz = self._into_speed_ball(qx, qy, qz, box)
        ex, ey, ez = qx - prev[a], qy - prev[b], qz - prev[c]
        e2 = ex * ex + ey * ey + ez * ez
        if e2 >= budget * budget:  # only after the robot was pushed or the limits changed
            scale = budget / math.sqrt(e2)
            v[a], v[b], v[c] = prev[a] + ex * scale, prev[b] + ey * scale, prev[c] + ez * scale
            self._flag(Limit.WORKSPACE)
            return
        gx, gy, gz = v[a] - qx, v[b] - qy, v[c] - qz
        g2 = gx * gx + gy * gy + gz * gz  # > 0: v is beyond the budget, q within it
        eg = ex * gx + ey * gy + ez * gz
        # largest s in [0, 1) with |e + s g| = budget
        s = (-eg + math.sqrt(max(eg * eg - g2 * (e2 - budget * budget), 0.0))) / g2
        v[a], v[b], v[c] = qx + gx * s, qy + gy * s, qz + gz * s

    def _set_period(self, dt: float) -> None:
        """Per-tick caps for a control period dt (s): speed or step, whichever is tighter."""
        lim = self.limits
        self._dt = dt
        self._linear_cap = min(
            (lim.max_linear_speed_mps, Limit.SPEED), (lim.max_step_m / dt, Limit.STEP), key=lambda c: c[0]
        )
        self._angular_cap = min(
            (lim.max_angular_speed_radps, Limit.SPEED),
            (lim.max_step_rad / dt, Limit.STEP),
            key=lambda c: c[0],
        )
        self._linear_change = lim.max_linear_accel_mps2 * dt
        self._angular_change = lim.max_angular_accel_radps2 * dt
        self._brake_step = self._axis_decel * dt

    def _braking_speed(self, room: float) -> float:
        """The fastest speed (m/s) along an axis from which the robot stops within ``room`` (m) when the
        command drops by the per-axis braking step every tick and the robot moves command * dt per tick.

        Speeds v, v - d, v - 2d, ... cover ``dt * sum_j (v - j d)^+``; this inverts that sum exactly, so
        a robot on the curve is still on it one tick later after braking by exactly d (no slack).
        """
        if room <= 0.0:
            return 0.0
        ticks = room / self._dt  # m/s: the room covered in one tick
        step = self._brake_step
        n = math.floor((math.sqrt(1.0 + 8.0 * ticks / step) - 1.0) / 2.0)  # ticks of braking after this one
        return 0.5 * n * step + ticks / (n + 1)

    def _free_speed(self, p: list[float], ahead: list[float], prev: list[float]) -> float:
        """A speed (m/s) below which no wall matters at position p and its run-on ``ahead`` (m): if the
        command and the previous command are slower on every axis, the velocity box contains both and
        can be skipped (most ticks).

        ``sqrt(2 d R) - d / 2`` (R the nearest wall's room per tick, d the braking step) never exceeds
        :meth:`_braking_speed`: the braking distance is at most ``dt (v^2 / 2d + v / 2 + d / 8)``.
        """
        low, high = self._low, self._high
        room = min(min(q[i] - low[i], high[i] - q[i]) for q in (p, ahead) for i in range(3))
        room -= 0.5 * self._dt * max(abs(prev[0]), abs(prev[1]), abs(prev[2]))
        if room <= 0.0:
            return -1.0  # on or beyond a wall: the box may ask for a return even at rest speeds
        step = self._brake_step
        return math.sqrt(2.0 * step * room / self._dt) - 0.5 * step

    def _velocity_box(
        self, p: list[float], ahead: list[float], prev: list[float], returning: bool = True
    ) -> list[tuple[float, float]]:
        """Per-axis (low, high) bounds (m/s) on the linear command at position p (m) whose run-on
        takes the arm to ``ahead`` (m): the braking speed towards each wall. The room is counted from
        ``ahead + prev dt / 2``: a robot that follows speedL moves with the mean of the last and this
        command, half a tick of ``prev`` beyond where it is. With ``p`` or ``ahead`` beyond a wall the
        bound towards it is a return: motion back in at no less than min(excess /
        :data:`RETURN_TIME_S`, :data:`RETURN_SPEED_MPS`) (the larger excess of the two), so the
        return starts before the arm's run-on carries it out, and a robot that drifts out (its own
        path error, a push) is brought back rather than left there; without ``returning`` (rest)
        the bound is 0, only motion back in."""
        half = 0.5 * self._dt
        box = []
        for axis in range(3):
            x, run_on = p[axis], ahead[axis]
            moved = run_on + half * prev[axis]
            low, high = self._low[axis], self._high[axis]
            box.append(
                (
                    -self._wall_speed(moved - low, min(x, run_on) - low, returning),
                    self._wall_speed(high - moved, high - max(x, run_on), returning),
                )
            )
        return box

    def _wall_speed(self, room: float, margin: float, returning: bool) -> float:
        """m/s: the bound on the speed towards a wall ``room`` m ahead of where the robot moves this
        tick; ``margin``: how far inside the wall the robot and its run-on are now (m, negative
        beyond it)."""
        if margin >= 0.0:
            return self._braking_speed(room)
        if not returning:
            return 0.0
        return -min(-margin / RETURN_TIME_S, RETURN_SPEED_MPS)


REST_FLAGS = int(Limit.NONFINITE | Limit.STALE | Limit.FORCE | Limit.REFERENCE)
"""Flags of ticks on which the command is rest: it may only slow down."""


AUDIT_CHECKS = (
    "nonfinite",
    "linear_speed",
    "angular_speed",
    "linear_acceleration",
    "angular_acceleration",
    "workspace",
    "reference_workspace",
    "outward_beyond_wall",
    "rest_speedup",
    "gripper",
)
AUDIT_PEAKS = (
    "linear_speed_mps",
    "angular_speed_radps",
    "linear_acceleration_mps2",
    "angular_acceleration_radps2",
    "tcp_outside_box_m",
    "reference_outside_box_m",
    "outward_beyond_wall_mps",
)


@dataclass
class LimitAudit:
    """What :func:`audit_telemetry` found: ticks on which a documented limit did not hold, and peaks.

    ``breaches`` counts ticks per check (all must stay 0): ``nonfinite`` command, ``linear_speed``
    / ``angular_speed`` above the speed or step cap, ``linear_acceleration`` /
    ``angular_acceleration`` (change from the previous tick's command above a dt), ``workspace``
    (measured TCP outside the box by more than the tolerance), ``reference_workspace`` (``x_d``
    likewise), ``outward_beyond_wall`` (the measured TCP beyond a wall, by any amount, and the
    linear command still moving it further out on that axis), ``rest_speedup`` (a rest tick whose command is faster than the one before),
    ``gripper`` (``gripper_d`` outside [0, 1]). ``peaks`` holds the largest value of each measure
    (m/s, rad/s, m/s^2, rad/s^2, m beyond the box, m/s outward beyond a wall) for the report.
    """

    ticks: int = 0
    breaches: dict[str, int] = field(default_factory=lambda: dict.fromkeys(AUDIT_CHECKS, 0))
    peaks: dict[str, float] = field(default_factory=lambda: dict.fromkeys(AUDIT_PEAKS, 0.0))

    @property
    def total_breaches(self) -> int:
        return sum(self.breaches.values())


def audit_telemetry(
    rows: dict[str, np.ndarray],
    limits: SafetyLimits,
    dt: float,
    previous_command: np.ndarray | None = None,
    box_tolerance_m: float = 5e-4,
    audit: LimitAudit | None = None,
) -> LimitAudit:
    """Check every tick of a telemetry log (the fields of ``TelemetryLog.arrays``) against ``limits``.

    ``previous_command`` (6,) is the command of the tick before the first row (None: the log starts
    at rest, as after ``ControlLoop.reset``). ``box_tolerance_m`` is how far outside the workspace
    the measured TCP and the reference may be (m). Counts add up in ``audit`` when given (logs
    checked in chunks); returns it.
    """
    audit = audit or LimitAudit()
    command = rows["command"]
    if not len(command):
        return audit
    before = np.zeros(6) if previous_command is None else np.asarray(previous_command, float)
    previous = np.vstack([before, command[:-1]])
    change = np.abs(command - previous)
    caps = (
        min(limits.max_linear_speed_mps, limits.max_step_m / dt),
        min(limits.max_angular_speed_radps, limits.max_step_rad / dt),
    )
    budgets = (limits.max_linear_accel_mps2 * dt, limits.max_angular_accel_radps2 * dt)
    tolerance = 1e-9
    with np.errstate(invalid="ignore", over="ignore"):
        speeds = [np.linalg.norm(command[:, 0:3], axis=1), np.linalg.norm(command[:, 3:6], axis=1)]
        before_speeds = [np.linalg.norm(previous[:, 0:3], axis=1), np.linalg.norm(previous[:, 3:6], axis=1)]
        changes = [np.linalg.norm(change[:, 0:3], axis=1), np.linalg.norm(change[:, 3:6], axis=1)]
        low, high = np.asarray(limits.workspace_min_m), np.asarray(limits.workspace_max_m)
        outside = {
            name: np.maximum(np.max(low - rows[key][:, :3], axis=1), np.max(rows[key][:, :3] - high, axis=1))
            for name, key in (("workspace", "x"), ("reference_workspace", "x_d"))
        }
        position = rows["x"][:, :3]
        linear = command[:, :3]
        outward_speed = np.max(
            np.where(position > high, linear, 0.0) - np.where(position < low, linear, 0.0), axis=1
        )
        rest = (rows["limit_flags"] & REST_FLAGS) != 0
        breaches = {
            "nonfinite": ~np.isfinite(command).all(axis=1),
            "linear_speed": ~(speeds[0] <= caps[0] + tolerance),
            "angular_speed": ~(speeds[1] <= caps[1] + tolerance),
            "linear_acceleration": ~(changes[0] <= budgets[0] + tolerance),
            "angular_acceleration": ~(changes[1] <= budgets[1] + tolerance),
            "workspace": ~(outside["workspace"] <= box_tolerance_m),
            "reference_workspace": ~(outside["reference_workspace"] <= box_tolerance_m),
            "outward_beyond_wall": ~(outward_speed <= tolerance),
            "rest_speedup": rest
            & ((speeds[0] > before_speeds[0] + tolerance) | (speeds[1] > before_speeds[1] + tolerance)),
            "gripper": ~((rows["gripper_d"] >= 0.0) & (rows["gripper_d"] <= 1.0)),
        }
    for name, failed in breaches.items():
        audit.breaches[name] += int(np.count_nonzero(failed))
    peaks = (
        ("linear_speed_mps", speeds[0]),
        ("angular_speed_radps", speeds[1]),
        ("linear_acceleration_mps2", changes[0] / dt),
        ("angular_acceleration_radps2", changes[1] / dt),
        ("tcp_outside_box_m", outside["workspace"]),
        ("reference_outside_box_m", outside["reference_workspace"]),
        ("outward_beyond_wall_mps", outward_speed),
    )
    for name, values in peaks:
        audit.peaks[name] = max(audit.peaks[name], float(np.nanmax(values)))
    audit.ticks += len(command)
    return audit
