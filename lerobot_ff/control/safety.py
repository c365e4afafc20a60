"""Safety layer between the admittance controller and the driver.

Every tick the commanded twist passes, in this order: non-finite inputs, force threshold and a
stale reference replace it by zero (rest); workspace box (braking curve); speed; per-tick step;
acceleration; a last hard workspace clamp. Each limit that changes the command sets its bit in
:attr:`SafetyLayer.flags` (logged in telemetry as ``limit_flags``) and increments its counter.
All arithmetic is on plain floats: nothing allocates per tick.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np


class Limit(enum.IntFlag):
    """Bits of ``limit_flags``: which limits acted on a tick."""

    NONFINITE = 1  # NaN/inf in the reference, the state, the wrench or the raw command: command rejected
    WORKSPACE = 2  # velocity towards a workspace wall reduced (braking curve or hard clamp)
    SPEED = 4  # linear or angular speed scaled down
    STEP = 8  # per-tick step (speed * dt) scaled down
    ACCELERATION = 16  # change of commanded twist per tick limited
    REFERENCE_ERROR = 32  # reference-error clipping (off by default)
    STALE = 64  # no reference update within the timeout: commanded to rest
    FORCE = 128  # external force or torque above threshold: robot stopped, loop ends
    REFERENCE = 256  # the reference could not be sampled (e.g. spline points outran the clock): rest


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
        force_threshold_n, torque_threshold_nm: |F_ext| above which the robot is stopped.
        stale_timeout_s: without a reference update for this long, the robot is brought to rest.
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
        # Per-axis deceleration of the braking curve: with all three axes braking at once the
        # norm stays within the linear acceleration limit.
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
        """True (flagged, latched in :attr:`stop_reason`) when the force or torque exceeds its threshold."""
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
    ) -> np.ndarray:
        """The twist (6,) to send: ``target`` (m/s, rad/s) after all limits.

        Args:
            target: the controller's twist.
            previous: the twist sent on the previous tick (finite by construction).
            position: (3,) position the command moves from (measured TCP, or the servoL target), m.
            dt: control period, s.
            rest: command zero (non-finite input, stale reference, force stop) instead of ``target``.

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
        p = position.tolist()
        position_ok = math.isfinite(p[0] + p[1] + p[2])
        if position_ok:
            braking_free, free = self._free_speeds(p, dt)
            if max(abs(v[0]), abs(v[1]), abs(v[2])) > braking_free:
                self._clip_workspace(v, p, dt, braking=True)
        prev = previous.tolist()
        self._cap_group(v, prev, 0, self._linear_cap, self._linear_change)
        self._cap_group(v, prev, 3, self._angular_cap, self._angular_change)
        if position_ok and max(abs(v[0]), abs(v[1]), abs(v[2])) > free:
            self._clip_workspace(v, p, dt, braking=False)
        self.output[...] = v
        return self.output

    def _cap_group(
        self, v: list[float], prev: list[float], start: int, cap: tuple[float, Limit], max_change: float
    ) -> None:
        """Speed (or step) cap, then acceleration limit, of ``v[start:start + 3]`` against ``prev``."""
        a, b, c = start, start + 1, start + 2
        scale = _scale_to(v[a], v[b], v[c], cap[0])
        if scale < 1.0:
            v[a], v[b], v[c] = v[a] * scale, v[b] * scale, v[c] * scale
            self._flag(cap[1])
        dx, dy, dz = v[a] - prev[a], v[b] - prev[b], v[c] - prev[c]
        scale = _scale_to(dx, dy, dz, max_change)
        if scale < 1.0:
            v[a], v[b], v[c] = prev[a] + dx * scale, prev[b] + dy * scale, prev[c] + dz * scale
            self._flag(Limit.ACCELERATION)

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

    def _free_speeds(self, p: list[float], dt: float) -> tuple[float, float]:
        """Per-axis speeds (m/s) that no wall clips at position p (m): (with braking, without).

        Both bounds of :meth:`_clip_workspace` grow with the room to the wall, so below the bound
        of the nearest wall no axis is clipped and the per-axis pass can be skipped (most ticks).
        """
        (x, y, z), low, high = p, self._low, self._high
        room = min(x - low[0], high[0] - x, y - low[1], high[1] - y, z - low[2], high[2] - z)
        if room <= 0.0:
            return 0.0, 0.0
        return min(room / dt, math.sqrt(2.0 * self._axis_decel * room)), room / dt

    def _clip_workspace(self, v: list[float], p: list[float], dt: float, braking: bool) -> None:
        """Limit v[0:3] (m/s) so the TCP at p (m) does not leave the box within the next tick and,
        with ``braking``, can still stop before a wall. Outside the box only motion back is allowed."""
        decel2 = 2.0 * self._axis_decel
        for axis in range(3):
            value = v[axis]
            if value > 0.0:
                room = self._high[axis] - p[axis]
            elif value < 0.0:
                room = p[axis] - self._low[axis]
            else:
                continue
            bound = (
                0.0 if room <= 0.0 else (min(room / dt, math.sqrt(decel2 * room)) if braking else room / dt)
            )
            if abs(value) > bound:
                v[axis] = bound if value > 0.0 else -bound
                self._flag(Limit.WORKSPACE)
