"""Reference modes: what the admittance controller tracks, as ``sample(t) -> (x_d, xd_d, xdd_d)``.

``x_d`` is a pose ``[x, y, z, rx, ry, rz]`` (m, rotation vector in rad), ``xd_d`` a twist
``[v; w]`` (m/s, rad/s, base frame) and ``xdd_d`` its derivative (m/s^2, rad/s^2). ``update`` takes
a target pose, a B-spline control point or a device sample, depending on the mode; ``offer`` is
what a robot's actions go through: the mode decides what it stores (:class:`Accepted`: in spline
mode a point arriving before the curve has used the newest one replaces it). ``rest_time`` says
when the reference comes to rest at its last target. ``sample`` is called at the control rate
(500 Hz): it uses no scipy ``Rotation`` and returns fresh arrays that the caller may keep or modify.

Bad input (not a pose by :func:`lerobot_ff.contracts.check_pose`: wrong shape or type, non-finite
values) raises ``ValueError`` and leaves the reference as it was.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Protocol, runtime_checkable

import numpy as np

from lerobot_ff.contracts import check_pose
from lerobot_ff.trajectory.bspline import StreamingBSpline
from lerobot_ff.trajectory.finite_difference import StreamDifferentiator
from lerobot_ff.trajectory.so3 import (
    angular_rates_floats,
    closest_equivalent_floats,
    compose_rotvec_floats,
    rotvec_difference_floats,
)

MODES = ("position", "finite_difference", "spline", "stream")
INTERPOLATIONS = ("hold", "linear")  # finite_difference


@dataclass(frozen=True)
class Accepted:
    """What :meth:`Reference.offer` did with a target."""

    pose: np.ndarray  # (6,) what the reference follows: spline: the control point stored; else the pose given
    replaced: bool = False  # spline: it replaced the newest control point (faster than the knots)
    restarted: bool = False  # spline: the curve had come to rest; its knot grid restarted there first
    held: int = 0  # spline: knots held at the newest point (samples had padded them before it arrived)


@runtime_checkable
class Reference(Protocol):
    """A reference trajectory; every mode below implements this."""

    def reset(self, pose: np.ndarray, t: float) -> None:
        """At rest at ``pose`` (6,) at time ``t`` (s); forgets all updates."""

    def update(self, t: float, pose: np.ndarray) -> None:
        """A new target / control point / device sample ``(6,)`` received at time ``t`` (s)."""

    def offer(self, t: float, pose: np.ndarray) -> Accepted:
        """A robot's action ``pose`` (6,) at time ``t`` (s): stored as the mode decides; what it did."""

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``x_d`` (6,) pose, ``xd_d`` (6,) twist, ``xdd_d`` (6,) acceleration at time ``t`` (s)."""

    @property
    def last_update_time(self) -> float | None:
        """Time (s) of the last ``update``; None after ``reset`` until the first one."""

    @property
    def rest_time(self) -> float:
        """Time (s) from which ``sample`` rests at the last target (zero twist) until the next update."""


def _check_time(t: float) -> float:
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"time must be finite (s), got {t}")
    return t


def _check_period(period_s: float) -> float:
    period_s = float(period_s)
    if not (period_s > 0 and math.isfinite(period_s)):
        raise ValueError(f"period_s must be positive and finite (s), got {period_s}")
    return period_s


def _unwrap_against(pose: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """``pose`` with its rotation vector replaced by the equivalent closest to ``previous``'s."""
    pose[3:] = closest_equivalent_floats(*pose[3:].tolist(), *previous[3:].tolist())
    return pose


class _ReferenceBase:
    """What the modes below share: ``last_update_time`` and ``rest_time`` bookkeeping and ``offer``.

    ``rest_time`` is the last reset or update time plus :attr:`_motion_after_update_s`."""

    _last_update_time: float | None = None
    _last_change_time = -math.inf  # s: the last reset or update
    _motion_after_update_s = 0.0  # s the reference moves after an update

    @property
    def last_update_time(self) -> float | None:
        return self._last_update_time

    @property
    def rest_time(self) -> float:
        return self._last_change_time + self._motion_after_update_s

    def offer(self, t: float, pose) -> Accepted:
        """Stored as an update (only spline mode decides otherwise); returns the pose given."""
        pose = check_pose(pose)
        self.update(t, pose)
        return Accepted(pose)


class PositionReference(_ReferenceBase):
    """Baseline: hold the latest target pose; zero velocity and acceleration."""

    def __init__(self):
        self._pose = np.zeros(6)

    def reset(self, pose, t: float) -> None:
        self._pose = check_pose(pose)
        self._last_update_time = None
        self._last_change_time = float(t)

    def update(self, t: float, pose) -> None:
        pose, t = check_pose(pose), _check_time(t)
        self._pose = _unwrap_against(pose, self._pose)
        self._last_update_time = self._last_change_time = t

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._pose.copy(), np.zeros(6), np.zeros(6)


class FiniteDifferenceReference(_ReferenceBase):
    """Pose targets with finite-difference velocity ``(x_k - x_{k-1}) / period_s``.

    ``interpolation="hold"``: ``x_d`` is the latest target. ``"linear"``: ``x_d`` moves from
    ``x_{k-1}`` to ``x_k`` over one period after the target is received (the rotation along the
    relative rotation, at constant angular velocity), then holds. The velocity is zero once more
    than ``period_s`` has passed since the last target (no new target: the motion has stopped).
    The angular velocity comes from the relative rotation; acceleration is always zero.
    """

    def __init__(self, period_s: float, interpolation: Literal["hold", "linear"] = "hold"):
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation must be 'hold' or 'linear', got {interpolation!r}")
        self.period_s = self._motion_after_update_s = _check_period(period_s)
        self.interpolation = interpolation
        self._previous = np.zeros(6)
        self._target = np.zeros(6)
        self._velocity = np.zeros(6)

    def reset(self, pose, t: float) -> None:
        pose = check_pose(pose)
        self._previous, self._target = pose, pose.copy()
        self._velocity[:] = 0.0
        self._last_update_time = None
        self._last_change_time = float(t) - self.period_s  # at rest from t

    def update(self, t: float, pose) -> None:
        pose, t = check_pose(pose), _check_time(t)
        previous = self._target
        target = _unwrap_against(pose, previous)
        self._velocity[:3] = (target[:3] - previous[:3]) / self.period_s
        self._velocity[3:] = rotvec_difference_floats(target[3:], previous[3:])
        self._velocity[3:] /= self.period_s
        self._previous, self._target = previous, target
        self._last_update_time = self._last_change_time = t

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._last_update_time is None:
            return self._target.copy(), np.zeros(6), np.zeros(6)
        elapsed = t - self._last_update_time
        if elapsed > self.period_s:
            return self._target.copy(), np.zeros(6), np.zeros(6)
        if self.interpolation == "hold":
            return self._target.copy(), self._velocity.copy(), np.zeros(6)
        fraction = max(elapsed, 0.0) / self.period_s
        pose = self._previous + fraction * (self._target - self._previous)
        turn = (self._velocity[3:] * (fraction * self.period_s)).tolist()
        pose[3:] = compose_rotvec_floats(turn, self._previous[3:].tolist())
        pose[3:] = closest_equivalent_floats(*pose[3:].tolist(), *self._target[3:].tolist())
        return pose, self._velocity.copy(), np.zeros(6)


class SplineReference(_ReferenceBase):
    """Uniform cubic B-spline streamed one control point per ``update`` (knot spacing ``period_s``).

    ``reset(pose, t)`` starts the knot grid at ``t`` at rest at ``pose``; the k-th ``update`` is
    control point ``P_{k+lookahead}`` (see :class:`StreamingBSpline`); its time only feeds
    ``last_update_time``. Rotation-vector control points are unwrapped against the previous
    point, and the returned angular velocity and acceleration are the true base-frame ones of
    the rotation curve (SO(3) left Jacobian), not rotation-vector rates.
    """

    def __init__(
        self,
        period_s: float,
        lookahead: int = 2,
        acceleration_feedforward: bool = True,
        max_point_step=None,
    ):
        self.period_s = _check_period(period_s)
        self.acceleration_feedforward = bool(acceleration_feedforward)
        self.spline = StreamingBSpline(self.period_s, 6, lookahead=lookahead, max_point_step=max_point_step)
        self._last_point = np.zeros(6)

    @property
    def rest_time(self) -> float:
        return self.spline.rest_time

    def reset(self, pose, t: float) -> None:
        pose, t = check_pose(pose), _check_time(t)
        self.spline.reset(pose, t)
        self._last_point = pose
        self._last_update_time = None

    def update(self, t: float, pose) -> None:
        pose, t = check_pose(pose), _check_time(t)
        self._last_point = self.spline.push(_unwrap_against(pose, self._last_point))
        self._last_update_time = t

    def append_unsampled(self, t: float, pose) -> int:
        """Like :meth:`update`, but ``pose`` goes to the first control point no sample has used
        (:meth:`StreamingBSpline.push_unsampled`): the curve sampled so far is never revised.
        Returns the knots held at the previous point (0 when the point arrived in time)."""
        pose, t = check_pose(pose), _check_time(t)
        self._last_point, held = self.spline.push_unsampled(_unwrap_against(pose, self._last_point))
        self._last_update_time = t
        return held

    def replace_last(self, t: float, pose) -> None:
        """Like :meth:`update`, but ``pose`` replaces the newest control point, which no sample may have
        used yet (:meth:`StreamingBSpline.replace_last`); ``ValueError`` otherwise, nothing changed."""
        pose, t = check_pose(pose), _check_time(t)
        previous = self.spline.point(self.spline.last_index - 1)
        self._last_point = self.spline.replace_last(_unwrap_against(pose, previous))
        self._last_update_time = t

    def offer(self, t: float, pose) -> Accepted:
        """One control point per knot: a point arriving before the curve has used the newest one
        replaces it (the curve stays C2, the latest pose wins), any other is appended at the first
        knot no sample has used: a point arriving after the 500 Hz samples have padded its slot (a
        late action, an RTC seam's revised first point) never rewrites what was sampled, so the
        reference stays C2 (:meth:`append_unsampled`). If the curve had come to rest before ``t``'s
        knot interval, the knot grid first restarts at rest there, at ``t``. Returns the point stored
        (clipped by ``max_point_step``, unwrapped)."""
        pose, t = check_pose(pose), _check_time(t)
        spline = self.spline
        restarted = spline.last_index < spline.knot_index(t) - 1
        if restarted:
            self.reset(self.sample(t)[0], t)
        replaced, held = spline.can_replace_last, 0
        if replaced:
            self.replace_last(t, pose)
        else:
            held = self.append_unsampled(t, pose)
        return Accepted(spline.point(spline.last_index), replaced, restarted, held)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        values = self.spline.sample_array(t)  # rows: pose, rotvec rates, rotvec accelerations
        pose, rate, rate_of_rate = values.tolist()
        if self.acceleration_feedforward:
            omega, alpha = angular_rates_floats(pose[3:], rate[3:], rate_of_rate[3:])
            # Element stores: cheaper than slice assignments of tuples at 500 Hz.
            values[2, 3], values[2, 4], values[2, 5] = alpha
        else:
            omega = angular_rates_floats(pose[3:], rate[3:])[0]
            values[2] = 0.0
        values[1, 3], values[1, 4], values[1, 5] = omega
        return values[0], values[1], values[2]


class StreamReference(_ReferenceBase):
    """Device samples: ``x_d`` is the latest sample, ``xd_d`` its filtered finite difference.

    ``cutoff_hz`` sets the first-order low-pass on the velocity (None: unfiltered); it delays the
    velocity by ``1 / (2 pi cutoff_hz)`` s. The velocity is zero once no sample has arrived for
    more than ``max_gap_s`` (s). Acceleration is zero.
    """

    def __init__(self, cutoff_hz: float | None = None, max_gap_s: float = 0.1):
        self.differentiator = StreamDifferentiator(cutoff_hz, dim=6, max_gap_s=max_gap_s)
        self.max_gap_s = self._motion_after_update_s = self.differentiator.max_gap_s
        self._pose = np.zeros(6)
        self._velocity = np.zeros(6)

    def reset(self, pose, t: float) -> None:
        self._pose = check_pose(pose)
        self._velocity[:] = 0.0
        self.differentiator.reset()
        self._last_update_time = None
        self._last_change_time = float(t) - self.max_gap_s  # at rest from t

    def update(self, t: float, pose) -> None:
        pose, t = check_pose(pose), _check_time(t)
        pose = _unwrap_against(pose, self._pose)
        self._velocity = self.differentiator.update(t, pose)
        self._pose = pose
        self._last_update_time = self._last_change_time = t

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        stale = self._last_update_time is None or t - self._last_update_time > self.max_gap_s
        velocity = np.zeros(6) if stale else self._velocity.copy()
        return self._pose.copy(), velocity, np.zeros(6)


def make_reference(
    mode: str,
    *,
    period_s: float,
    interpolation: Literal["hold", "linear"] = "hold",
    acceleration_feedforward: bool = True,
    cutoff_hz: float | None = None,
    lookahead: int = 2,
    max_point_step=None,
) -> Reference:
    """Build the reference for ``mode`` (one of :data:`MODES`); ``period_s`` is the action period (s)."""
    if mode == "position":
        return PositionReference()
    if mode == "finite_difference":
        return FiniteDifferenceReference(period_s, interpolation)
    if mode == "spline":
        return SplineReference(
            period_s,
            lookahead=lookahead,
            acceleration_feedforward=acceleration_feedforward,
            max_point_step=max_point_step,
        )
    if mode == "stream":
        return StreamReference(cutoff_hz)
    raise ValueError(f"unknown reference mode {mode!r}; valid modes: {', '.join(MODES)}")
