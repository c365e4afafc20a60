"""Uniform cubic B-spline: polynomial reproduction, continuity, scipy interop, streaming."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.interpolate import BSpline

from lerobot_ff.trajectory import (
    StreamingBSpline,
    UniformCubicBSpline,
    cubic_basis,
    cubic_basis_d1,
    cubic_basis_d2,
)
from tests.helpers.splines import received_so_far

SETTINGS = settings(max_examples=40, deadline=None)
spacing = st.floats(0.005, 0.5)
start_time = st.floats(-10.0, 10.0)


def points_strategy(min_points=4, max_points=30, dim=3):
    return st.integers(min_points, max_points).flatmap(
        lambda m: arrays(np.float64, (m, dim), elements=st.floats(-5.0, 5.0))
    )


def test_basis_is_a_partition_of_unity_with_the_documented_knot_values():
    u = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(cubic_basis(u).sum(axis=-1), 1.0)
    np.testing.assert_allclose(cubic_basis_d1(u).sum(axis=-1), 0.0, atol=1e-15)
    np.testing.assert_allclose(cubic_basis_d2(u).sum(axis=-1), 0.0, atol=1e-15)
    np.testing.assert_allclose(cubic_basis(0.0), [1 / 6, 4 / 6, 1 / 6, 0.0])
    # Derivatives of the basis are the derivatives of the weights (finite differences in u).
    eps = 1e-6
    np.testing.assert_allclose(
        (cubic_basis(u + eps) - cubic_basis(u - eps)) / (2 * eps), cubic_basis_d1(u), atol=1e-8
    )
    np.testing.assert_allclose(
        (cubic_basis_d1(u + eps) - cubic_basis_d1(u - eps)) / (2 * eps), cubic_basis_d2(u), atol=1e-7
    )


@SETTINGS
@given(
    coefficients=arrays(np.float64, (4, 2), elements=st.floats(-3.0, 3.0)),
    t0=start_time,
    h=spacing,
    num_points=st.integers(4, 20),
)
def test_cubic_polynomials_are_reproduced_exactly(coefficients, t0, h, num_points):
    poly = np.polynomial.polynomial
    centre = t0 + num_points * h / 2  # expand around the middle to keep the numbers well scaled
    knots = t0 + h * np.arange(num_points) - centre
    # Dual functionals of the uniform cubic B-spline: P_j = p(t_j) - h^2 / 6 p''(t_j).
    d2 = poly.polyder(coefficients, 2)
    points = poly.polyval(knots, coefficients).T - h**2 / 6 * poly.polyval(knots, d2).T
    spline = UniformCubicBSpline(t0, h, points)
    t = np.linspace(*spline.time_range, 97)
    for nu in range(3):
        expected = poly.polyval(t - centre, poly.polyder(coefficients, nu)).T
        np.testing.assert_allclose(spline(t, nu), expected, atol=1e-7 / h**nu)


@SETTINGS
@given(points=points_strategy(min_points=6), t0=start_time, h=spacing)
def test_curve_is_c2_continuous_at_knots(points, t0, h):
    spline = UniformCubicBSpline(t0, h, points)
    i = np.arange(2, spline.num_points - 3)  # interior knots between two segments
    # End of segment i - 1 (u = 1) against start of segment i (u = 0), from the basis directly.
    for basis, nu in ((cubic_basis, 0), (cubic_basis_d1, 1), (cubic_basis_d2, 2)):
        left = np.einsum("k,nkd->nd", basis(1.0), points[(i - 1)[:, None] + np.arange(-1, 3)])
        right = np.einsum("k,nkd->nd", basis(0.0), points[i[:, None] + np.arange(-1, 3)])
        np.testing.assert_allclose(left, right, atol=1e-12)
        # and through the public evaluation just either side of the knot
        eps = 1e-7 * h
        knot_times = t0 + i * h
        scale = np.abs(points).max() + 1.0
        np.testing.assert_allclose(
            spline(knot_times - eps, nu), spline(knot_times + eps, nu), atol=1e-5 * scale / h**nu
        )


@SETTINGS
@given(points=points_strategy(), t0=start_time, h=spacing)
def test_to_scipy_gives_the_same_curve_and_round_trips(points, t0, h):
    spline = UniformCubicBSpline(t0, h, points)
    scipy_spline = spline.to_scipy()
    assert isinstance(scipy_spline, BSpline)
    t = np.linspace(*spline.time_range, 51)
    for nu in range(3):
        np.testing.assert_allclose(spline(t, nu), scipy_spline(t, nu), atol=1e-8 / h**nu)
        if nu:
            np.testing.assert_allclose(spline.derivative(nu)(t), spline(t, nu), atol=1e-8 / h**nu)
    back = UniformCubicBSpline.from_scipy(scipy_spline)
    assert back.t0 == pytest.approx(t0, abs=1e-9) and back.h == pytest.approx(h)
    np.testing.assert_array_equal(back.control_points, points)
    np.testing.assert_allclose(spline.knot_times(), t0 + h * np.arange(len(points)))


def test_evaluate_clamps_outside_the_valid_range():
    points = np.arange(24, dtype=float).reshape(8, 3) ** 2
    spline = UniformCubicBSpline(1.0, 0.1, points)
    start, end = spline.time_range
    assert (start, end) == pytest.approx((1.1, 1.6))
    for nu in range(3):
        np.testing.assert_allclose(spline(0.0, nu), spline(start, nu))
        np.testing.assert_allclose(spline(5.0, nu), spline(end, nu))
    pos, vel, acc = spline.evaluate(np.array([1.2, 1.3]))
    assert pos.shape == vel.shape == acc.shape == (2, 3)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: UniformCubicBSpline(0.0, 0.1, np.zeros((3, 2))), "M >= 4"),
        (lambda: UniformCubicBSpline(0.0, 0.1, np.zeros(6)), r"\(M, D\)"),
        (lambda: UniformCubicBSpline(0.0, 0.0, np.zeros((6, 2))), "positive"),
        (lambda: UniformCubicBSpline(0.0, -0.1, np.zeros((6, 2))), "positive"),
        (lambda: UniformCubicBSpline(0.0, 0.1, np.full((6, 2), np.nan)), "finite"),
        (lambda: UniformCubicBSpline(0.0, 0.1, np.zeros((6, 2)))(0.5, nu=4), "nu"),
        (lambda: UniformCubicBSpline.from_scipy(BSpline(np.arange(8.0), np.zeros(5), 2)), "cubic"),
        (lambda: UniformCubicBSpline.from_scipy(BSpline(np.arange(10.0) ** 2, np.zeros(6), 3)), "uniform"),
        (lambda: StreamingBSpline(0.0, 3), "positive"),
        (lambda: StreamingBSpline(0.1, 3, lookahead=0), "lookahead"),
        (lambda: StreamingBSpline(0.1, 3, max_point_step=-1.0), "max_point_step"),
    ],
)
def test_bad_construction_is_rejected(build, message):
    with pytest.raises(ValueError, match=message):
        build()


@SETTINGS
@given(
    points=points_strategy(min_points=2, max_points=25),
    t0=start_time,
    h=spacing,
    lookahead=st.integers(1, 4),
    fractions=arrays(np.float64, 5, elements=st.floats(0.0, 0.999)),
)
def test_streaming_evaluator_equals_the_batch_spline(points, t0, h, lookahead, fractions):
    reset_point, pushed = points[0], points[1:]
    stream = StreamingBSpline(h, points.shape[1], lookahead=lookahead)
    stream.reset(reset_point, t0)
    scale = np.abs(points).max() + 1.0
    # Frame k: push the k-th point, then sample segment k at a few times (one push per knot).
    for k in range(len(pushed) + 3):
        if k < len(pushed):
            stream.push(pushed[k])
        batch = received_so_far(reset_point, pushed[: k + 1], t0, h, lookahead)
        for fraction in np.sort(fractions):
            t = t0 + (k + fraction) * h
            for got, want, nu in zip(stream.sample(t), batch.evaluate(t), range(3), strict=True):
                np.testing.assert_allclose(got, want, atol=1e-9 * scale / h**nu)


def test_stream_before_any_push_rests_at_the_reset_point():
    stream = StreamingBSpline(0.1, 2)
    stream.reset(np.array([1.0, -2.0]), 3.0)
    for t in (2.0, 3.0, 3.15, 3.4):
        pos, vel, acc = stream.sample(t)
        np.testing.assert_allclose(pos, [1.0, -2.0])
        np.testing.assert_allclose(vel, 0.0, atol=1e-12)
        np.testing.assert_allclose(acc, 0.0, atol=1e-9)


def test_stream_rate_limits_control_points_and_counts_them():
    stream = StreamingBSpline(0.1, 2, max_point_step=np.array([0.1, 1.0]))
    stream.reset(np.zeros(2), 0.0)
    np.testing.assert_allclose(stream.push(np.array([0.05, 0.5])), [0.05, 0.5])
    assert stream.num_clipped == 0
    np.testing.assert_allclose(stream.push(np.array([1.0, -3.0])), [0.15, -0.5])
    assert stream.num_clipped == 1
    np.testing.assert_allclose(stream.point(stream.last_index), [0.15, -0.5])


def test_stream_rejects_bad_input_and_keeps_its_points():
    stream = StreamingBSpline(0.1, 3)
    with pytest.raises(RuntimeError, match="reset"):
        stream.push(np.zeros(3))
    with pytest.raises(RuntimeError, match="reset"):
        stream.sample(0.0)
    stream.reset(np.zeros(3), 0.0)
    stream.push(np.ones(3))
    before = stream.sample(0.05)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        stream.push(np.ones(4))
    with pytest.raises(ValueError, match="finite"):
        stream.push(np.array([0.0, np.inf, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        stream.sample(float("nan"))
    assert stream.last_index == 2
    for got, want in zip(stream.sample(0.05), before, strict=True):
        np.testing.assert_array_equal(got, want)
    for _ in range(20):
        stream.push(np.ones(3))
    with pytest.raises(ValueError, match="no longer buffered"):
        stream.sample(0.15)  # segment 1 needs P_0, long overwritten in the ring buffer


def test_stream_sample_returns_arrays_the_caller_owns():
    stream = StreamingBSpline(0.1, 2)
    stream.reset(np.zeros(2), 0.0)
    stream.push(np.ones(2))
    pos, vel, acc = stream.sample(0.05)
    expected = pos.copy()
    pos[:] = 99.0
    np.testing.assert_array_equal(stream.sample(0.05)[0], expected)
    values = stream.sample_array(0.05)  # the same rows, stacked (3, dim)
    assert values.shape == (3, 2)
    for got, want in zip(values, stream.sample(0.05), strict=True):
        np.testing.assert_array_equal(got, want)
    values[:] = 99.0
    np.testing.assert_array_equal(stream.sample_array(0.05)[0], expected)
