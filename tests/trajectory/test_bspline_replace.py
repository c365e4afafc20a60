"""Replacing the newest streamed control point while no sample has used it (points faster than knots)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from lerobot_ff.trajectory import SplineReference, StreamingBSpline
from lerobot_ff.trajectory.bspline import KNOT_TOLERANCE
from tests.helpers.splines import received_so_far

H = 0.1  # s, knot spacing
OPERATIONS = st.lists(
    st.tuples(
        st.sampled_from(["push", "replace", "sample"]),
        arrays(np.float64, 2, elements=st.floats(-5.0, 5.0)),
        st.floats(0.0, 0.7),  # knots the clock advances before a sample
    ),
    min_size=1,
    max_size=40,
)


@settings(max_examples=60, deadline=None)
@given(operations=OPERATIONS, lookahead=st.integers(1, 3))
def test_a_replaced_point_acts_as_if_it_had_been_pushed_instead(operations, lookahead):
    """Any mix of pushes, replacements and samples at increasing times: every sample equals the
    batch spline of the points kept so far, and a replacement changes the curve at no time sampled."""
    reset_point = np.zeros(2)
    stream = StreamingBSpline(H, 2, lookahead=lookahead)
    stream.reset(reset_point, 0.0)
    kept, sampled, t, latest_segment = [], [], 0.0, -math.inf
    for operation, point, advance in operations:
        if operation == "push" and stream.last_index < math.floor(t / H) + lookahead + 3:
            kept.append(stream.push(point))
        elif operation == "replace":
            assert stream.can_replace_last == (bool(kept) and stream.last_index > latest_segment + 2)
            if stream.can_replace_last:
                before = [stream.sample_array(time) for time in sampled]
                kept[-1] = stream.replace_last(point)
                for time, values in zip(sampled, before, strict=True):
                    np.testing.assert_array_equal(stream.sample_array(time), values)
            else:
                newest = stream.point(stream.last_index)
                with pytest.raises(ValueError, match="cannot be replaced"):
                    stream.replace_last(point)
                np.testing.assert_array_equal(stream.point(stream.last_index), newest)
        else:
            t += advance * H
            batch = received_so_far(reset_point, np.reshape(kept, (-1, 2)), 0.0, H, lookahead)
            for got, want, nu in zip(stream.sample_array(t), batch.evaluate(t), range(3), strict=True):
                np.testing.assert_allclose(got, want, atol=1e-9 * 6.0 / H**nu)
            # The times a replacement must leave alone, as far back as the ring buffer reaches.
            sampled = [time for time in sampled if time >= t - H] + [t]
            latest_segment = max(latest_segment, math.floor(t / H + KNOT_TOLERANCE))


def test_replace_refuses_reset_points_and_points_in_use_and_changes_nothing():
    stream = StreamingBSpline(H, 3)
    with pytest.raises(RuntimeError, match="reset"):
        stream.replace_last(np.ones(3))
    stream.reset(np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="reset set it"):
        stream.replace_last(np.ones(3))  # P_1 is a reset point: the curve starts at rest there
    stream.push(np.ones(3))  # P_2: segment 0 uses it
    assert stream.can_replace_last
    stream.sample(0.01)
    assert not stream.can_replace_last
    with pytest.raises(ValueError, match="segment 0 has been sampled and uses it"):
        stream.replace_last(np.full(3, 2.0))
    stream.push(np.full(3, 2.0))  # P_3: first used by segment 1
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        stream.replace_last(np.ones(4))
    with pytest.raises(ValueError, match="finite"):
        stream.replace_last(np.array([0.0, np.nan, 0.0]))
    assert stream.last_index == 3 and stream.can_replace_last
    np.testing.assert_array_equal(stream.point(3), np.full(3, 2.0))
    np.testing.assert_array_equal(stream.replace_last(np.full(3, 3.0)), np.full(3, 3.0))
    assert stream.last_index == 3
    stream.sample(0.1)  # segment 1 now uses P_3
    with pytest.raises(ValueError, match="segment 1"):
        stream.replace_last(np.full(3, 4.0))
    np.testing.assert_array_equal(stream.point(3), np.full(3, 3.0))


def test_replace_clips_against_the_point_before_the_replaced_one():
    stream = StreamingBSpline(H, 2, max_point_step=0.1)
    stream.reset(np.zeros(2), 0.0)
    stream.push([0.1, 0.0])
    stream.push([0.2, 0.0])
    np.testing.assert_allclose(stream.replace_last([1.0, -1.0]), [0.2, -0.1])  # P_2 + max step
    np.testing.assert_allclose(stream.replace_last([0.15, 0.05]), [0.15, 0.05])
    assert stream.num_clipped == 1


def test_spline_reference_replace_unwraps_against_the_point_before():
    reference = SplineReference(H)
    start = np.array([0.4, 0.0, 0.3, 0.0, 0.0, np.pi - 0.05])
    reference.reset(start, 0.0)
    near_pi = start.copy()
    near_pi[5] = np.pi - 0.02
    reference.update(0.0, near_pi)
    reference.update(0.02, start)
    across = start.copy()
    across[5] = np.pi + 0.03  # the same rotation as the wrapped vector UR reports
    wrapped = np.r_[across[:3], Rotation.from_rotvec(across[3:]).as_rotvec()]
    reference.replace_last(0.04, wrapped)
    np.testing.assert_allclose(reference.spline.point(reference.spline.last_index), across, atol=1e-12)
    assert reference.last_update_time == 0.04
    reference.sample(0.1)  # segment 1 uses P_3, the replaced point
    with pytest.raises(ValueError, match="cannot be replaced"):
        reference.replace_last(0.12, start)
    assert reference.last_update_time == 0.04


@pytest.mark.parametrize("knot_rate_hz", [15.0, 30.0])
def test_a_50_hz_stream_on_slower_knots_is_one_c2_curve_through_the_latest_points(knot_rate_hz):
    """lerobot-rollout's return home: 50 Hz poses to a spline reference with knots at 15 or 30 Hz,
    sampled at 500 Hz; each pose replaces the newest point while no sample has used it."""
    h, dt = 1.0 / knot_rate_hz, 0.002
    start, goal = np.array([0.5, 0.1, 0.3, 0.0, 3.1, 0.0]), np.array([0.4, 0.0, 0.35, 0.1, 3.0, 0.0])
    reference = SplineReference(h)
    reference.reset(start, 0.0)  # at the first pose's arrival, as the robot restarts its reference
    sent, kept, samples = [], [], []
    for tick in range(int(3.6 / dt)):
        t = tick * dt
        if tick % 10 == 0 and len(sent) < 150:  # every 20 ms for 3 s, linear from start to goal
            pose = start + (goal - start) * (len(sent) + 1) / 150
            sent.append(pose)
            accepted = reference.offer(t, pose)  # the point stored: the pose, unwrapped
            if accepted.replaced:
                kept[-1] = accepted.pose
            else:
                kept.append(accepted.pose)
            np.testing.assert_allclose(accepted.pose, pose, rtol=0, atol=1e-15)
            assert not accepted.restarted
            assert reference.spline.last_index <= math.floor(t / h) + 3  # at most one point ahead
        samples.append((t, reference.sample(t)))
    assert len(kept) == pytest.approx(3.0 / h, abs=2)  # one point per knot
    np.testing.assert_allclose(kept[-1], goal, rtol=0, atol=1e-15)
    batch = received_so_far(start, np.array(kept), 0.0, h, 2)
    times = np.array([t for t, _ in samples])
    poses, twists, accelerations = (np.array([s[k] for _, s in samples]) for k in range(3))
    want_pose, want_velocity, want_acceleration = batch.evaluate(times)
    # What the controller tracked is the one B-spline of the kept points: C2 by construction.
    np.testing.assert_allclose(poses, want_pose, atol=1e-12)
    np.testing.assert_allclose(twists[:, :3], want_velocity[:, :3], atol=1e-10)
    np.testing.assert_allclose(accelerations[:, :3], want_acceleration[:, :3], atol=1e-8)
    np.testing.assert_allclose(poses[-1], goal, atol=1e-12)  # it came to rest at the last pose sent
    speed = np.linalg.norm(goal[:3] - start[:3]) / 3.0  # m/s
    moving = np.linalg.norm(twists[(times > 0.5) & (times < 2.5), :3], axis=1)
    # The velocity feedforward is the return's speed on average; the kept points lie 3 or 4 sends
    # apart at 15 Hz (1 or 2 at 30 Hz), so it ripples: 0.90-1.13x at 15 Hz, 0.75-1.20x at 30 Hz.
    assert np.mean(moving) == pytest.approx(speed, rel=0.01)
    np.testing.assert_allclose(moving, speed, rtol=0.3)


def test_one_point_per_knot_on_a_float_clock_is_appended_every_time():
    """Knots at the control rate (500 Hz), the clock a float sum of 2 ms periods as a driver's is, one
    offer and one sample per tick: all 3,000 points are appended (a time a few ulp before its knot
    is on the knot)."""
    dt = 0.002
    reference = SplineReference(dt)
    t = 1.0
    reference.reset(np.zeros(6), t)
    for k in range(3000):
        accepted = reference.offer(t, np.full(6, 1e-4 * k))
        assert not accepted.replaced and not accepted.restarted, f"point {k}"
        reference.sample(t)
        t += dt
    assert reference.spline.last_index == reference.spline.lookahead - 1 + 3000


def test_knot_index_counts_a_time_a_hair_before_a_knot_as_on_it():
    stream = StreamingBSpline(H, 1)
    stream.reset(np.zeros(1), 2.0)
    assert stream.knot_index(2.0 + 3 * H) == 3
    assert stream.knot_index(2.0 + 3 * H - 1e-12) == 3  # float rounding
    assert stream.knot_index(2.0 + 3 * H - 1e-3 * H) == 2  # a real time before the knot
    assert stream.knot_index(2.0 - 0.5 * H) == -1


def test_offer_restarts_the_knot_grid_once_the_curve_has_come_to_rest():
    reference = SplineReference(H)
    reference.reset(np.zeros(6), 0.0)
    first = reference.offer(0.0, np.full(6, 0.01))
    assert not (first.replaced or first.restarted) and reference.spline.last_index == 2
    assert reference.rest_time == pytest.approx(3 * H)  # the knot of P_3: padded with P_2 from there
    late = 4 * H + 0.01  # a whole knot after the curve came to rest at P_2
    rest_pose = reference.sample(late)[0]
    np.testing.assert_allclose(rest_pose, 0.01)
    again = reference.offer(late, np.full(6, 0.02))
    assert again.restarted and not again.replaced
    assert reference.spline.t0 == late and reference.spline.last_index == 2
    np.testing.assert_allclose(reference.spline.point(1), rest_pose)  # restarted at rest where it was
    np.testing.assert_allclose(reference.sample(late)[1], 0.0, atol=1e-12)
