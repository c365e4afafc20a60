"""Uniform cubic B-splines: basis, batch evaluation, scipy interop and a streaming evaluator.

Knots are uniform, ``t_j = t0 + j h`` (s), one control point ``P_j`` per knot. Segment ``i``
covers ``[t_i, t_{i+1})`` and is evaluated from ``P_{i-1}, P_i, P_{i+1}, P_{i+2}`` with the local
parameter ``u = (t - t_i) / h``; at a knot the curve is ``(P_{i-1} + 4 P_i + P_{i+1}) / 6``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.interpolate import BSpline

# Rows: power-basis coefficients (1, u, u^2, u^3) of the curve; columns: P_{i-1}, ..., P_{i+2}.
_POWER_FROM_POINTS = (
    np.array(
        [
            [1.0, 4.0, 1.0, 0.0],
            [-3.0, 0.0, 3.0, 0.0],
            [3.0, -6.0, 3.0, 0.0],
            [-1.0, 3.0, -3.0, 1.0],
        ]
    )
    / 6.0
)


def cubic_basis(u) -> np.ndarray:
    """Weights ``(..., 4)`` of ``P_{i-1}..P_{i+2}`` at local parameter ``u`` in [0, 1]."""
    u = np.asarray(u, dtype=float)
    v = 1.0 - u
    return np.stack([v**3, 3 * u**3 - 6 * u**2 + 4, -3 * u**3 + 3 * u**2 + 3 * u + 1, u**3], axis=-1) / 6.0


def cubic_basis_d1(u) -> np.ndarray:
    """First derivative of :func:`cubic_basis` w.r.t. ``u`` (divide by ``h`` for time)."""
    u = np.asarray(u, dtype=float)
    v = 1.0 - u
    return np.stack([-(v**2), 3 * u**2 - 4 * u, -3 * u**2 + 2 * u + 1, u**2], axis=-1) / 2.0


def cubic_basis_d2(u) -> np.ndarray:
    """Second derivative of :func:`cubic_basis` w.r.t. ``u`` (divide by ``h**2`` for time)."""
    u = np.asarray(u, dtype=float)
    return np.stack([1.0 - u, 3 * u - 2, 1 - 3 * u, u], axis=-1)


def cubic_basis_d3(u) -> np.ndarray:
    """Third derivative of :func:`cubic_basis` w.r.t. ``u`` (constant per segment)."""
    u = np.asarray(u, dtype=float)
    return np.broadcast_to(np.array([-1.0, 3.0, -3.0, 1.0]), (*u.shape, 4)).copy()


_BASES = (cubic_basis, cubic_basis_d1, cubic_basis_d2, cubic_basis_d3)

# Knots: a time this close below a knot (in knot spacings) counts as on it. Clocks are float sums
# of control periods, so a time meant to fall on knot i can read a few ulp before it (one in 3,000
# did at 500 Hz, 1e-13 knots early); 1e-4 knots is far above that over hours of 500 Hz ticks and
# far below any real timing (0.2 us at 500 Hz knots).
KNOT_TOLERANCE = 1e-4


def _check_spacing(h: float) -> float:
    h = float(h)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"knot spacing h must be positive and finite (s), got {h}")
    return h


class UniformCubicBSpline:
    """Uniform cubic B-spline ``t0`` (s), ``h`` (s), ``control_points`` ``(M, D)``, ``M >= 4``.

    The curve is defined on ``[t0 + h, t0 + (M - 2) h]``; outside it ``t`` is clamped, so
    position, velocity and acceleration are those of the nearest end (scipy's ``BSpline`` would
    extrapolate the end polynomial instead).
    """

    def __init__(self, t0: float, h: float, control_points):
        points = np.array(control_points, dtype=float)
        if points.ndim != 2 or points.shape[0] < 4:
            raise ValueError(f"control_points must have shape (M, D) with M >= 4, got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("control_points must be finite")
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite (s), got {t0}")
        self.t0 = float(t0)
        self.h = _check_spacing(h)
        self.control_points = points

    @property
    def num_points(self) -> int:
        return self.control_points.shape[0]

    @property
    def dim(self) -> int:
        return self.control_points.shape[1]

    @property
    def time_range(self) -> tuple[float, float]:
        """``(start, end)`` of the valid time range (s)."""
        return self.t0 + self.h, self.t0 + (self.num_points - 2) * self.h

    def knot_times(self) -> np.ndarray:
        """Knot time ``t0 + j h`` (s) of each control point ``j``, ``(M,)``."""
        return self.t0 + self.h * np.arange(self.num_points)

    def segments(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Segment index ``i`` (in ``[1, M - 3]``) and local parameter ``u`` for times ``t`` (s)."""
        s = (np.clip(np.asarray(t, dtype=float), *self.time_range) - self.t0) / self.h
        index = np.clip(np.floor(s).astype(np.intp), 1, self.num_points - 3)
        return index, s - index

    def __call__(self, t, nu: int = 0) -> np.ndarray:
        """The ``nu``-th time derivative (0..3) at times ``t`` (s): shape ``(*t.shape, D)``."""
        if nu not in (0, 1, 2, 3):
            raise ValueError(f"derivative order nu must be 0, 1, 2 or 3, got {nu}")
        index, u = self.segments(t)
        weights = _BASES[nu](u) / self.h**nu
        points = self.control_points[index[..., None] + np.arange(-1, 3)]
        return np.einsum("...k,...kd->...d", weights, points)

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity (1/s) and acceleration (1/s^2) at times ``t`` (s)."""
        return self(t, 0), self(t, 1), self(t, 2)

    def derivative(self, nu: int = 1) -> BSpline:
        """The ``nu``-th derivative as a scipy ``BSpline`` of degree ``3 - nu`` (no longer cubic)."""
        return self.to_scipy().derivative(nu)

    def to_scipy(self) -> BSpline:
        """The same curve as a scipy ``BSpline`` (knots ``t0 + (j - 2) h``, ``j = 0..M+3``)."""
        knots = self.t0 + self.h * (np.arange(self.num_points + 4) - 2.0)
        return BSpline(knots, self.control_points, 3)

    @classmethod
    def from_scipy(cls, spline: BSpline) -> UniformCubicBSpline:
        """From a cubic scipy ``BSpline`` with uniform knots (1-D coefficients become D = 1)."""
        if spline.k != 3:
            raise ValueError(f"need a cubic BSpline (k=3), got k={spline.k}")
        knots = np.asarray(spline.t, dtype=float)
        steps = np.diff(knots)
        h = float(steps.mean()) if len(steps) else 0.0
        if len(knots) < 8 or not np.allclose(steps, h, rtol=1e-9, atol=0.0):
            raise ValueError("need at least 8 knots with uniform spacing to build a UniformCubicBSpline")
        num_points = len(knots) - 4
        coefficients = np.asarray(spline.c, dtype=float)[:num_points]
        if coefficients.ndim == 1:
            coefficients = coefficients[:, None]
        return cls(knots[0] + 2 * h, h, coefficients.reshape(num_points, -1))


class StreamingBSpline:
    """Evaluates a uniform cubic B-spline while its control points arrive one per knot.

    ``reset(point, t0)`` starts the knot grid at ``t0`` (s) with the curve at rest at ``point``:
    ``P_{-1}..P_{lookahead-1}`` are set to ``point``. Each ``push`` then appends the next control
    point ``P_lookahead, P_lookahead+1, ...`` (knot of ``P_j`` at ``t0 + j h``), never revised once
    sampled. ``sample(t)`` evaluates segment ``floor((t - t0) / h)`` from ``P_{i-1}..P_{i+2}``;
    points not received yet are padded with the last one (the curve comes to rest there), points
    before ``P_{-1}`` equal ``P_{-1}``. With ``lookahead=2`` and one push per frame, frame ``k``'s push
    completes segment ``k`` exactly when it starts.

    ``max_point_step`` (units of the points, scalar or ``(dim,)``) clips each new point's change
    relative to the previous one; ``num_clipped`` counts the points that were clipped.

    A point pushed after a sample has already padded its slot revises the curve there (a sample
    taken before it arrived no longer matches); :meth:`push_unsampled` instead puts it into the first
    slot no sample has used, the slots in between holding the newest point as the samples saw it, so
    the curve sampled so far is unchanged (a late point costs one knot of lag, never a jump).

    ``replace_last(point)`` swaps the newest pushed point for another while no sample has used it
    (no segment sampled so far reaches it: segment ``i`` uses points up to ``P_{i+2}``), so the
    curve sampled so far is unchanged and stays C2; points arriving faster than the knots can then
    take one knot each, the latest winning.

    Bookkeeping is in integer knot indices: :meth:`knot_index` puts a time on the knot grid (a time
    within ``KNOT_TOLERANCE`` before a knot counts as on it), the samples record the highest knot
    interval they reached, and :attr:`rest_time` is where the curve comes to rest.

    Hot path: the last ``lookahead + 6`` points live in a ring buffer (a segment needing an older
    point raises ``ValueError``); a segment's power-basis coefficients are computed once, so a
    sample is one small matrix product whose ``(3, dim)`` result the caller owns
    (:meth:`sample_array`).
    """

    def __init__(self, h: float, dim: int, lookahead: int = 2, max_point_step=None):
        self.h = _check_spacing(h)
        self.dim = int(dim)
        if self.dim < 1:
            raise ValueError(f"dim must be >= 1, got {dim}")
        if int(lookahead) < 1:
            raise ValueError(f"lookahead must be >= 1 (knots), got {lookahead}")
        self.lookahead = int(lookahead)
        self.max_point_step = None
        if max_point_step is not None:
            step = np.broadcast_to(np.asarray(max_point_step, dtype=float), (self.dim,)).copy()
            if not np.all(step > 0):
                raise ValueError(f"max_point_step must be positive, got {max_point_step}")
            self.max_point_step = step
        # Enough history for a sample up to two segments behind the newest complete one.
        self._capacity = self.lookahead + 6
        self._ring = np.zeros((self._capacity, self.dim))
        self._coefficients = np.zeros((4, self.dim))
        self._cached_segment: tuple[int, int] | None = None
        # Row-major (3, 4) matrix mapping power coefficients to (pos, vel, acc) at u.
        self._powers = np.zeros((3, 4))
        self._powers[0, 0], self._powers[1, 1], self._powers[2, 2] = 1.0, 1.0 / self.h, 2.0 / self.h**2
        self._powers_view = memoryview(self._powers).cast("B").cast("d")
        self.t0: float | None = None
        self.last_index = -1
        self.num_clipped = 0
        self._latest_sampled: int | None = None  # highest knot interval sampled since reset

    def reset(self, point, t0: float) -> None:
        """Start a new curve at rest at ``point`` ``(dim,)`` with knot 0 at ``t0`` (s)."""
        point = self._check_point(point)
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite (s), got {t0}")
        self._ring[:] = point
        self.t0 = float(t0)
        self.last_index = self.lookahead - 1
        self.num_clipped = 0
        self._cached_segment = None
        self._latest_sampled = None

    def push(self, point) -> np.ndarray:
        """Append the next control point ``(dim,)``; returns the point stored (after clipping)."""
        if self.t0 is None:
            raise RuntimeError("StreamingBSpline.push() before reset(point, t0)")
        point = self._check_point(point)
        previous = self._ring[self.last_index % self._capacity]
        if self.max_point_step is not None:
            clipped = np.clip(point, previous - self.max_point_step, previous + self.max_point_step)
            if not np.array_equal(clipped, point):
                self.num_clipped += 1
                point = clipped
        self.last_index += 1
        self._ring[self.last_index % self._capacity] = point
        return point.copy()

    @property
    def first_unsampled_index(self) -> int:
        """Index of the first control point that no sample has used (padded or not): the point after
        the newest, or ``P_{i+3}`` once segment ``i`` has been sampled, whichever is later."""
        if self._latest_sampled is None:
            return self.last_index + 1
        return max(self.last_index + 1, self._latest_sampled + 3)

    def push_unsampled(self, point) -> tuple[np.ndarray, int]:
        """Append ``point`` ``(dim,)`` at :attr:`first_unsampled_index`; the slots before it that samples
        already padded with the newest point keep holding it. Returns the point stored (after
        clipping, as :meth:`push`) and how many slots were held (0 when on time)."""
        if self.t0 is None:
            raise RuntimeError("StreamingBSpline.push_unsampled() before reset(point, t0)")
        point = self._check_point(point)
        held = self.first_unsampled_index - self.last_index - 1
        newest = self._ring[self.last_index % self._capacity].copy()
        for _ in range(held):
            self.last_index += 1
            self._ring[self.last_index % self._capacity] = newest
        return self.push(point), held

    def knot_index(self, t: float) -> int:
        """Index ``i`` of the knot interval ``[t_i, t_{i+1})`` holding ``t`` (s), counting a time within
        ``KNOT_TOLERANCE`` knots before a knot as on it (see the module constant)."""
        if self.t0 is None:
            raise RuntimeError("StreamingBSpline.knot_index() before reset(point, t0)")
        return math.floor((t - self.t0) / self.h + KNOT_TOLERANCE)

    @property
    def rest_time(self) -> float:
        """Time (s) from which the curve rests at the newest point ``P_last``: the knot of
        ``P_{last + 1}``, from where every segment's points are padded with it (``t0`` while only
        ``reset``'s points are there)."""
        if self.t0 is None:
            raise RuntimeError("StreamingBSpline.rest_time before reset(point, t0)")
        if self.last_index < self.lookahead:
            return self.t0
        return self.t0 + (self.last_index + 1) * self.h

    @property
    def can_replace_last(self) -> bool:
        """Whether the newest point was pushed (not set by ``reset``) and no sample has used it yet."""
        latest = self._latest_sampled
        return self.last_index >= self.lookahead and (latest is None or self.last_index > latest + 2)

    def replace_last(self, point) -> np.ndarray:
        """Replace the newest point by ``point`` ``(dim,)`` (clipped against the one before it, like
        :meth:`push`); returns the point stored. ``ValueError`` if a sample has used the newest point
        or ``reset`` set it (see :attr:`can_replace_last`); nothing changes then."""
        if self.t0 is None:
            raise RuntimeError("StreamingBSpline.replace_last() before reset(point, t0)")
        point = self._check_point(point)
        if not self.can_replace_last:
            raise ValueError(
                f"control point {self.last_index} cannot be replaced: "
                + (
                    "reset set it, no point has been pushed since"
                    if self.last_index < self.lookahead
                    else f"segment {self._latest_sampled} has been sampled and uses it"
                )
            )
        self.last_index -= 1  # the unused newest point's slot is written again by push
        return self.push(point)

    def point(self, j: int) -> np.ndarray:
        """Control point ``P_j`` as the evaluator uses it (padded/clamped), ``(dim,)``."""
        return self._ring[self._slot(j)].copy()

    def _slot(self, j: int) -> int:
        j = min(max(j, -1), self.last_index)
        if j <= self.last_index - self._capacity:
            raise ValueError(
                f"control point {j} is no longer buffered (newest is {self.last_index}); "
                "sample times must not fall more than a few knots behind the pushed points"
            )
        return j % self._capacity

    def _check_point(self, point) -> np.ndarray:
        point = np.asarray(point, dtype=float)
        if point.shape != (self.dim,):
            raise ValueError(f"control point must have shape ({self.dim},), got {point.shape}")
        if not np.all(np.isfinite(point)):
            raise ValueError(f"control point must be finite, got {point}")
        return point

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity (1/s) and acceleration (1/s^2), each ``(dim,)``, at time ``t`` (s)."""
        values = self.sample_array(t)
        return values[0], values[1], values[2]

    def sample_array(self, t: float) -> np.ndarray:
        """Rows position, velocity (1/s), acceleration (1/s^2) of a new ``(3, dim)`` array at ``t`` (s)."""
        if self.t0 is None:
            raise RuntimeError("StreamingBSpline sampled before reset(point, t0)")
        s = (t - self.t0) / self.h
        if not math.isfinite(s):
            raise ValueError(f"sample time must be finite (s), got {t}")
        i = math.floor(s)
        # The segment's coefficients change only when the segment or its newest point does.
        key = (i, min(i + 2, self.last_index))
        if key != self._cached_segment:
            slots = [self._slot(j) for j in range(i - 1, i + 3)]
            np.dot(_POWER_FROM_POINTS, self._ring[slots], out=self._coefficients)
            self._cached_segment = key
        # The knot interval reached, on the knot grid of knot_index (may be i + 1 at u = 1 - 1e-13).
        reached = math.floor(s + KNOT_TOLERANCE)
        if self._latest_sampled is None or reached > self._latest_sampled:
            self._latest_sampled = reached
        u = s - i
        h = self.h
        powers = self._powers_view
        # Row 0: 1, u, u^2, u^3; row 1: 0, 1/h, 2u/h, 3u^2/h; row 2: 0, 0, 2/h^2, 6u/h^2.
        powers[1] = u
        powers[2] = u * u
        powers[3] = u * u * u
        powers[6] = 2.0 * u / h
        powers[7] = 3.0 * u * u / h
        powers[11] = 6.0 * u / (h * h)
        return self._powers.dot(self._coefficients)  # ndarray.dot: half the call cost of `@` here
