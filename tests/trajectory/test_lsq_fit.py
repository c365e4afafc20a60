"""Banded least-squares fit against scipy, dense references, and the episode label recipe."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline, make_lsq_spline
from scipy.spatial.transform import Rotation

from lerobot_ff.trajectory import (
    StreamingBSpline,
    episode_knot_grid,
    fit_pose_trajectory,
    fit_uniform_cubic,
    rotvec_difference,
    spline_action_labels,
)

SETTINGS = settings(max_examples=30, deadline=None)


def random_problem(seed, num_points, samples_per_segment, dim):
    rng = np.random.default_rng(seed)
    h, t0 = rng.uniform(0.01, 0.5), rng.uniform(-5, 5)
    # Random times, stratified per segment so every control point is supported (well posed).
    segments = np.repeat(np.arange(1, num_points - 2), samples_per_segment)
    t = t0 + h * (segments + rng.uniform(0.0, 1.0, len(segments)))
    t = rng.permutation(np.r_[t, t0 + h, t0 + (num_points - 2) * h])
    y = np.sin(3 * t[:, None] / (h * num_points) + np.arange(dim)) + 0.1 * rng.normal(size=(len(t), dim))
    return t, y, t0, h


def dense_design(t, t0, h, num_points):
    knots = t0 + h * (np.arange(num_points + 4) - 2.0)
    return BSpline.design_matrix(t, knots, 3).toarray()


@SETTINGS
@given(
    seed=st.integers(0, 2**32 - 1),
    num_points=st.integers(4, 60),
    samples_per_segment=st.integers(2, 12),
    dim=st.integers(1, 7),
)
def test_fit_matches_scipy_make_lsq_spline(seed, num_points, samples_per_segment, dim):
    t, y, t0, h = random_problem(seed, num_points, samples_per_segment, dim)
    fit = fit_uniform_cubic(t, y, t0, h, num_points)
    order = np.argsort(t)
    knots = fit.spline.to_scipy().t
    # Normal equations lose accuracy as eps * cond(A)^2; nearly square problems (4 points, 4
    # samples) reach cond ~1e4, where 1e-8 alone is too tight (seed 3635: 1.9e-8).
    condition = np.linalg.cond(dense_design(t, t0, h, num_points))
    tolerance = max(1e-8, 10 * np.finfo(float).eps * condition**2)
    for method in ("qr", "norm-eq"):
        reference = make_lsq_spline(t[order], y[order], knots, k=3, method=method).c
        relative = np.max(np.abs(fit.spline.control_points - reference)) / np.max(np.abs(reference))
        assert relative <= tolerance, (method, relative, condition)


@SETTINGS
@given(
    coefficients=st.lists(st.floats(-3, 3), min_size=4, max_size=4),
    num_points=st.integers(4, 30),
    seed=st.integers(0, 1000),
)
def test_fit_reproduces_a_cubic_polynomial_exactly(coefficients, num_points, seed):
    rng = np.random.default_rng(seed)
    h, t0 = 0.1, -0.3
    t = rng.uniform(t0 + h, t0 + (num_points - 2) * h, 8 * num_points)
    y = np.polynomial.polynomial.polyval(t, coefficients)
    fit = fit_uniform_cubic(t, y, t0, h, num_points)
    assert np.all(fit.max_abs < 1e-9)
    grid = np.linspace(*fit.spline.time_range, 50)
    poly = np.polynomial.polynomial
    np.testing.assert_allclose(fit.spline(grid)[:, 0], poly.polyval(grid, coefficients), atol=1e-9)
    np.testing.assert_allclose(
        fit.spline(grid, 2)[:, 0], poly.polyval(grid, poly.polyder(coefficients, 2)), atol=1e-6
    )


def test_smoothing_and_tied_start_match_dense_references():
    t, y, t0, h = random_problem(7, 25, 3, 2)
    num_points, smoothing = 25, 0.7
    design = dense_design(t, t0, h, num_points)
    second = np.diff(np.eye(num_points), 2, axis=0)
    dense = np.linalg.solve(design.T @ design + smoothing * second.T @ second, design.T @ y)
    fit = fit_uniform_cubic(t, y, t0, h, num_points, smoothing=smoothing)
    np.testing.assert_allclose(fit.spline.control_points, dense, rtol=1e-9, atol=1e-10)
    # Smoothing trades residual for smaller second differences.
    plain = fit_uniform_cubic(t, y, t0, h, num_points)
    assert np.all(fit.rms > plain.rms)
    assert np.sum(np.diff(fit.spline.control_points, 2, axis=0) ** 2) < np.sum(
        np.diff(plain.spline.control_points, 2, axis=0) ** 2
    )
    # Tied start: the first q control points share one unknown (merge their design columns).
    q = 3
    merged = np.column_stack([design[:, :q].sum(axis=1), design[:, q:]])
    tied, *_ = np.linalg.lstsq(merged, y, rcond=None)
    fit = fit_uniform_cubic(t, y, t0, h, num_points, equal_start_points=q)
    expected = np.vstack([np.repeat(tied[:1], q, axis=0), tied[1:]])
    np.testing.assert_allclose(fit.spline.control_points, expected, rtol=1e-9, atol=1e-10)


def test_residual_report_is_per_dimension():
    t, y, t0, h = random_problem(3, 12, 6, 3)
    y[:, 1] *= 10.0
    fit = fit_uniform_cubic(t, y, t0, h, 12, return_residuals=True)
    residuals = y - fit.spline(t)
    np.testing.assert_allclose(fit.residuals, residuals, atol=1e-12)
    np.testing.assert_allclose(fit.rms, np.sqrt(np.mean(residuals**2, axis=0)), rtol=1e-12)
    np.testing.assert_allclose(fit.max_abs, np.max(np.abs(residuals), axis=0), rtol=1e-12)
    assert fit.rms[1] > 5 * fit.rms[0]
    assert fit_uniform_cubic(t, y, t0, h, 12).residuals is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"y": np.zeros((10, 2, 2))}, r"shape \(N, D\)"),
        ({"t": np.linspace(0.1, 0.4, 9)}, "same N"),
        ({"y": np.full((10, 2), np.nan)}, "finite"),
        ({"h": 0.0}, "positive"),
        ({"h": -0.1}, "positive"),
        ({"num_points": 3}, ">= 4"),
        ({"num_points": 12}, "too few samples"),
        ({"t": np.linspace(0.0, 0.4, 10)}, "must lie in"),
        ({"smoothing": -1.0}, "smoothing"),
        ({"equal_start_points": 0}, "equal_start_points"),
    ],
)
def test_bad_input_is_rejected_with_a_clear_message(kwargs, message):
    arguments = {"t": np.linspace(0.1, 0.4, 10), "y": np.zeros((10, 2)), "t0": 0.0, "h": 0.1, "num_points": 5}
    arguments.update(kwargs)
    with pytest.raises(ValueError, match=message):
        fit_uniform_cubic(**arguments)


def test_unsupported_control_points_report_a_singular_fit():
    t = np.r_[np.linspace(0.1, 0.3, 30), np.linspace(1.5, 1.7, 30)]  # nothing near 0.9 s
    with pytest.raises(ValueError, match="singular"):
        fit_uniform_cubic(t, np.sin(t), 0.0, 0.1, 19)
    fit = fit_uniform_cubic(t, np.sin(t), 0.0, 0.1, 19, smoothing=1e-3)  # the regulariser fixes it
    assert np.all(np.isfinite(fit.spline.control_points))


def test_pose_fit_unwraps_rotation_through_pi_and_keeps_its_own_gripper_rule():
    t = np.linspace(0.0, 2.0, 1001)
    angle = np.pi - 0.5 + 0.6 * t  # crosses pi at t = 0.83 s
    rotations = Rotation.from_rotvec(angle[:, None] * np.array([0.0, 0.0, 1.0]))
    poses = np.column_stack([0.1 * t, np.zeros_like(t), 0.3 + 0 * t, rotations.as_rotvec()])
    gripper = (t > 1.0).astype(float)
    grid = episode_knot_grid(np.arange(0.0, 2.0 + 1e-9, 0.05))
    fit = fit_pose_trajectory(t, poses, grid.h, t0=grid.t0, num_points=grid.num_points, gripper=gripper)
    points = fit.control_points
    assert points.shape == (grid.num_points, 7)
    assert np.max(np.abs(np.diff(points[:, 5]))) < 0.1  # no 2 pi jump in the control points
    fitted = fit.pose.spline(t)
    np.testing.assert_allclose(rotvec_difference(fitted[:, 3:], poses[:, 3:]), 0.0, atol=1e-9)
    np.testing.assert_allclose(fit.pose.spline(t, 1)[:, 5], 0.6, atol=1e-8)
    # Gripper: samples at the knot times (linear interpolation, held past the ends), no overshoot.
    np.testing.assert_allclose(fit.gripper_points, np.interp(fit.pose.spline.knot_times(), t, gripper))
    assert fit.gripper_points.min() >= 0.0 and fit.gripper_points.max() <= 1.0


def test_episode_labels_decode_to_the_fitted_curve():
    fps, num_frames = 30.0, 45
    frames = 12.5 + np.arange(num_frames) / fps
    grid = episode_knot_grid(frames)
    assert grid.num_points == num_frames + 2
    assert grid.time_range == pytest.approx((frames[0], frames[-1]))
    t = np.linspace(frames[0], frames[-1], 700)  # e.g. a 500 Hz telemetry reference
    poses = np.column_stack(
        [
            0.4 + 0.1 * np.sin(2 * t),
            0.05 * t,
            0.3 + 0 * t,
            np.pi - 0.2 + 0.3 * np.sin(t),
            0.1 * np.cos(t),
            0 * t,
        ]
    )
    lookahead = 2
    fit = fit_pose_trajectory(
        t, poses, grid.h, t0=grid.t0, num_points=grid.num_points, equal_start_points=lookahead + 1
    )
    points = fit.control_points
    np.testing.assert_array_equal(points[0], points[lookahead])  # starts at rest
    labels = spline_action_labels(points, num_frames, lookahead)
    np.testing.assert_array_equal(labels[0], points[lookahead + 1])
    np.testing.assert_array_equal(labels[-1], points[-1])
    stream = StreamingBSpline(grid.h, 6, lookahead)
    stream.reset(points[0], frames[0])
    for k in range(num_frames):
        stream.push(labels[k])
        fractions = (0.0, 0.4, 0.8) if k < num_frames - 1 else (0.0,)
        for fraction in fractions:
            time = frames[k] + fraction * grid.h
            for got, want in zip(stream.sample(time), fit.pose.spline.evaluate(time), strict=True):
                np.testing.assert_allclose(got, want, atol=1e-9)


def test_episode_helpers_reject_bad_input():
    with pytest.raises(ValueError, match="uniform"):
        episode_knot_grid(np.array([0.0, 0.1, 0.3, 0.4]))
    with pytest.raises(ValueError, match="F >= 2"):
        episode_knot_grid(np.array([0.0]))
    with pytest.raises(ValueError, match="num_frames \\+ 2"):
        spline_action_labels(np.zeros((10, 6)), 10)
    with pytest.raises(ValueError, match=r"\(N, 6\)"):
        fit_pose_trajectory(np.arange(5.0), np.zeros((5, 3)), 0.1, t0=0.0, num_points=4)
