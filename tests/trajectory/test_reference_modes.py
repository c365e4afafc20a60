"""Reference modes behind one interface: what the controller samples at 500 Hz."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_ff.trajectory import (
    MODES,
    FiniteDifferenceReference,
    PositionReference,
    Reference,
    SplineReference,
    StreamReference,
    episode_knot_grid,
    fit_pose_trajectory,
    make_reference,
    rotvec_difference,
    spline_action_labels,
)

V = np.array([0.2, -0.1, 0.05])  # m/s
OMEGA = np.array([0.0, 0.0, 2.0])  # rad/s, base frame
START = np.array([0.4, 0.0, 0.3, 0.0, 0.0, np.pi - 0.4])  # the rotation crosses pi at 0.2 s


def constant_twist_pose(t):
    rotation = Rotation.from_rotvec(OMEGA * t) * Rotation.from_rotvec(START[3:])
    return np.r_[START[:3] + V * t, rotation.as_rotvec()]


def test_every_mode_implements_the_interface_and_bad_modes_are_named():
    for mode in MODES:
        reference = make_reference(mode, period_s=0.1)
        assert isinstance(reference, Reference)
        reference.reset(START, 0.0)
        assert reference.last_update_time is None
        pose, twist, acceleration = reference.sample(0.0)
        np.testing.assert_allclose(pose, START)
        np.testing.assert_allclose(twist, 0.0, atol=1e-12)
        np.testing.assert_allclose(acceleration, 0.0, atol=1e-9)
    assert isinstance(
        make_reference("finite_difference", period_s=0.1, interpolation="linear"), FiniteDifferenceReference
    )
    assert (
        make_reference("spline", period_s=0.1, acceleration_feedforward=False).acceleration_feedforward
        is False
    )
    with pytest.raises(ValueError, match="position, finite_difference, spline, stream"):
        make_reference("velocity", period_s=0.1)
    with pytest.raises(ValueError, match="interpolation"):
        FiniteDifferenceReference(0.1, "cubic")
    with pytest.raises(ValueError, match="period_s"):
        SplineReference(0.0)


def test_position_reference_holds_the_latest_target():
    reference = PositionReference()
    reference.reset(START, 0.0)
    target = constant_twist_pose(0.5)
    reference.update(0.5, target)
    assert reference.last_update_time == 0.5
    pose, twist, acceleration = reference.sample(0.9)
    assert np.allclose(rotvec_difference(pose[3:], target[3:]), 0.0) and np.allclose(pose[:3], target[:3])
    assert not twist.any() and not acceleration.any()


@pytest.mark.parametrize("interpolation", ["hold", "linear"])
def test_finite_difference_velocity_of_a_constant_velocity_target_stream(interpolation):
    period = 1 / 30
    reference = FiniteDifferenceReference(period, interpolation)
    reference.reset(constant_twist_pose(0.0), 0.0)
    for k in range(1, 15):  # through the rotation-vector wrap at pi
        reference.update(k * period, constant_twist_pose(k * period))
        for fraction in (0.0, 0.5, 0.99):
            pose, twist, acceleration = reference.sample((k + fraction) * period)
            np.testing.assert_allclose(twist, np.r_[V, OMEGA], atol=1e-9)
            assert not acceleration.any()
            # hold: the latest target; linear: one period behind, moving along the relative rotation
            expected = constant_twist_pose(
                k * period if interpolation == "hold" else (k - 1 + fraction) * period
            )
            np.testing.assert_allclose(pose[:3], expected[:3], atol=1e-12)
            np.testing.assert_allclose(rotvec_difference(pose[3:], expected[3:]), 0.0, atol=1e-9)
    # No new target for more than one period: the motion has stopped.
    pose, twist, _ = reference.sample(16 * period)
    assert not twist.any()
    np.testing.assert_allclose(pose[:3], constant_twist_pose(14 * period)[:3])


def test_spline_reference_reproduces_a_fitted_smooth_trajectory():
    fps = 30.0
    frames = np.arange(40) / fps
    grid = episode_knot_grid(frames)
    t = np.linspace(frames[0], frames[-1], 600)
    ramp = np.clip(t / 0.5, 0.0, 1.0) ** 3 * (
        10 - 15 * np.clip(t / 0.5, 0, 1) + 6 * np.clip(t / 0.5, 0, 1) ** 2
    )
    poses = np.array([constant_twist_pose(x) for x in 0.4 * t + 0.2 * ramp])
    fit = fit_pose_trajectory(t, poses, grid.h, t0=grid.t0, num_points=grid.num_points, equal_start_points=3)
    labels = spline_action_labels(fit.control_points, len(frames), lookahead=2)
    # Wrap the labels' rotation vectors the way a policy would emit them: the reference unwraps.
    labels[:, 3:] = Rotation.from_rotvec(labels[:, 3:]).as_rotvec()
    reference = SplineReference(1 / fps)
    reference.reset(fit.control_points[0], frames[0])
    spline = fit.pose.spline
    eps = 1e-5
    for k, label in enumerate(labels[:-1]):
        reference.update(frames[k], label)
        for fraction in (0.0, 0.3, 0.7):
            time = frames[k] + fraction * grid.h
            pose, twist, acceleration = reference.sample(time)
            expected_pose, expected_rate, expected_acc = spline.evaluate(time)
            np.testing.assert_allclose(pose, expected_pose, atol=1e-9)
            np.testing.assert_allclose(twist[:3], expected_rate[:3], atol=1e-8)
            np.testing.assert_allclose(acceleration[:3], expected_acc[:3], atol=1e-6)

            if fraction == 0.0:
                continue  # numerical derivatives would straddle a knot, where the jerk jumps

            # Angular velocity and acceleration are those of the rotation curve R(phi(t)).
            def omega(s):
                return rotvec_difference(spline(s + eps)[3:], spline(s - eps)[3:]) / (2 * eps)

            np.testing.assert_allclose(twist[3:], omega(time), atol=1e-6)
            numeric = (omega(time + eps) - omega(time - eps)) / (2 * eps)
            np.testing.assert_allclose(acceleration[3:], numeric, atol=1e-4)
    # It also tracks the trajectory it was fitted to.
    pose, twist, _ = reference.sample(frames[-2])
    np.testing.assert_allclose(pose[:3], poses[np.argmin(np.abs(t - frames[-2]))][:3], atol=2e-3)


def test_spline_reference_without_acceleration_feedforward_and_with_a_rate_limit():
    reference = SplineReference(0.1, acceleration_feedforward=False, max_point_step=0.05)
    reference.reset(np.zeros(6), 0.0)
    reference.update(0.0, np.r_[1.0, 0, 0, 0, 0, 0])
    assert reference.spline.num_clipped == 1
    pose, twist, acceleration = reference.sample(0.05)
    assert not acceleration.any()
    assert 0 < twist[0] < 0.05 / 0.1


def test_stream_reference_velocity_of_a_constant_velocity_device_stream():
    reference = StreamReference(cutoff_hz=None, max_gap_s=0.05)
    reference.reset(START, 0.0)
    t = np.arange(1, 200) * 0.004  # a 250 Hz device, through the rotation wrap at pi
    for time in t:
        reference.update(time, constant_twist_pose(time))
        pose, twist, acceleration = reference.sample(time + 0.001)
        np.testing.assert_allclose(pose[:3], constant_twist_pose(time)[:3])
        if time > t[0]:
            np.testing.assert_allclose(twist, np.r_[V, OMEGA], atol=1e-8)
        assert not acceleration.any()
    assert not reference.sample(t[-1] + 0.06)[1].any()  # stale device: zero velocity
    filtered = StreamReference(cutoff_hz=10.0)
    filtered.reset(START, 0.0)
    for time in t:
        filtered.update(time, constant_twist_pose(time))
    np.testing.assert_allclose(filtered.sample(t[-1])[1], np.r_[V, OMEGA], atol=1e-5)


@pytest.mark.parametrize("mode", MODES)
def test_bad_updates_raise_and_change_nothing(mode):
    reference = make_reference(mode, period_s=0.1)
    reference.reset(START, 0.0)
    reference.update(0.0, constant_twist_pose(0.1))
    reference.update(0.1, constant_twist_pose(0.2))
    before = reference.sample(0.15)
    for bad in (np.r_[np.nan, START[1:]], np.zeros(7), np.zeros(3)):
        with pytest.raises(ValueError, match="pose"):
            reference.update(0.12, bad)
    with pytest.raises(ValueError, match="pose"):
        reference.reset(np.zeros(5), 0.0)
    assert reference.last_update_time == 0.1
    after = reference.sample(0.15)
    for got, want in zip(after, before, strict=True):
        np.testing.assert_array_equal(got, want)
    # Returned arrays belong to the caller.
    after[0][:] = 1e3
    np.testing.assert_array_equal(reference.sample(0.15)[0], before[0])


@pytest.mark.parametrize("mode", MODES)
def test_rest_time_is_when_the_reference_stops_moving(mode):
    """After reset the reference rests at once; after an update it moves until ``rest_time`` (a
    finite difference for one period, a spline until its last point's padding, a stream for its
    gap timeout; a position step not at all) and is at rest with zero twist from then on."""
    period = 0.1
    reference = make_reference(mode, period_s=period, interpolation="linear")
    reference.reset(START, 1.0)
    assert reference.rest_time <= 1.0
    target = START.copy()
    target[:3] += 0.05
    reference.offer(1.01, START)  # a stream differentiates two samples
    accepted = reference.offer(1.02, target)
    np.testing.assert_array_equal(accepted.pose, target)
    assert accepted.replaced == (mode == "spline") and not accepted.restarted  # two points in one knot
    rest = reference.rest_time
    expected = {"position": 1.02, "finite_difference": 1.12, "spline": 1.0 + 3 * period, "stream": 1.12}
    assert rest == pytest.approx(expected[mode])
    pose, twist, _ = reference.sample(rest + 1e-6)
    np.testing.assert_allclose(twist, 0.0, atol=1e-9)
    np.testing.assert_allclose(pose, target, atol=1e-9)
    if mode != "position":
        assert np.linalg.norm(reference.sample((1.02 + rest) / 2)[1]) > 0.01  # moving before
