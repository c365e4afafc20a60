"""Spline-mode seams: a control point that arrives after the 500 Hz samples have padded its slot.

An RTC seam replaces the queue's leftover by a new chunk whose first points differ from the ones
they replace, and any action can arrive a tick late. Points are streamed one per knot with the
newest padded into the segments that need points not received yet, so a late point's slot has
already been sampled (with the padding). Pushing it there would revise what the controller was
given; :meth:`StreamingBSpline.push_unsampled` (what :meth:`SplineReference.offer` uses) puts it
into the first slot no sample has used instead. The check: every sample taken while the points
arrived equals the final curve (a cubic B-spline of the points stored, hence C2) at that time.
"""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_ff.trajectory import SplineReference, StreamingBSpline
from lerobot_ff.trajectory.bspline import UniformCubicBSpline

FPS = 15.0  # Hz, knots (actions) per second
H = 1.0 / FPS  # s, knot spacing
TICK = 0.002  # s, 500 Hz control period
LOOKAHEAD = 2


def chunk_points(seed: int, start: np.ndarray, rows: int) -> np.ndarray:
    """A smooth 3-D path of control points (m) starting near ``start``, one row per knot."""
    rng = np.random.default_rng(seed)
    steps = 0.004 * np.cumsum(rng.normal(size=(rows, 3)), axis=0)  # m per knot
    return start + steps


def rtc_stream(seed: int, chunks: int = 3, rows: int = 50, seam_every: int = 12) -> np.ndarray:
    """The points a robot receives from an RTC queue: ``seam_every`` rows of each chunk, then the next
    chunk, which starts beside (not on) where the previous one was going."""
    rng = np.random.default_rng(seed + 1000)
    received, start = [], np.array([0.5, 0.0, 0.3])
    for number in range(chunks):
        points = chunk_points(seed * 10 + number, start, rows)
        received.append(points[:seam_every])
        start = points[seam_every] + rng.normal(scale=0.01, size=3)  # the revised first point
    return np.vstack(received)


def stream_with_late_arrivals(append: str, seed: int):
    """Offer ``rtc_stream`` at its knot times plus 0-3 ticks of jitter while sampling at 500 Hz.

    Returns (sample times, samples (n, 3, 3), the batch spline of the points finally stored, knots
    held). ``append``: ``"push"`` (into the next slot, whether sampled or not) or ``"push_unsampled"``.
    """
    rng = np.random.default_rng(seed)
    points = rtc_stream(seed)
    reset_point = points[0]
    stream = StreamingBSpline(H, 3, lookahead=LOOKAHEAD)
    stream.reset(reset_point, 0.0)
    stored = {j: reset_point for j in range(-1, LOOKAHEAD)}
    arrivals = np.arange(len(points)) * H + rng.integers(0, 4, size=len(points)) * TICK
    arrivals[0] = 0.0  # the first point arrives with the reset
    times, samples, held, next_point = [], [], 0, 0
    for tick in range(int((len(points) + 4) * H / TICK)):
        t = tick * TICK
        while next_point < len(points) and arrivals[next_point] <= t:
            if append == "push":
                stream.push(points[next_point])
            else:
                held += stream.push_unsampled(points[next_point])[1]
            for j in range(max(stored) + 1, stream.last_index + 1):
                stored[j] = stream.point(j)
            next_point += 1
        times.append(t)
        samples.append(stream.sample_array(t))
    control = np.array([stored[j] for j in range(-1, max(stored) + 1)])
    control = np.vstack([control, np.repeat(control[-1:], 4, axis=0)])  # the stream's padding
    return np.array(times), np.array(samples), UniformCubicBSpline(-H, H, control), held


@pytest.mark.parametrize(
    "append",
    [
        pytest.param(
            "push",
            marks=pytest.mark.xfail(
                strict=True, reason="a late point pushed into a sampled slot revises the sampled curve"
            ),
        ),
        "push_unsampled",
    ],
)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_late_points_never_revise_the_sampled_curve(append, seed):
    """Every 500 Hz sample equals the final curve: position, velocity and acceleration are those of one
    cubic B-spline, so continuous across every seam and late arrival (C2)."""
    times, samples, final, held = stream_with_late_arrivals(append, seed)
    want = np.stack(final.evaluate(times), axis=1)
    for nu, name in enumerate(("position (m)", "velocity (m/s)", "acceleration (m/s^2)")):
        np.testing.assert_allclose(samples[:, nu], want[:, nu], atol=1e-9 / H**nu, err_msg=name)
    if append == "push_unsampled":
        assert held > 0, "no point arrived late: the test exercises nothing"


def test_push_unsampled_holds_the_padded_slots_and_keeps_a_timely_point_in_place():
    stream = StreamingBSpline(H, 1, lookahead=LOOKAHEAD)
    stream.reset([0.0], 0.0)
    assert stream.push_unsampled([1.0]) == (pytest.approx([1.0]), 0)  # P_2, with the reset
    stream.sample_array(0.5 * H)  # segment 0: P_-1..P_2
    assert stream.first_unsampled_index == 3
    assert stream.push_unsampled([2.0])[1] == 0  # P_3, before segment 1 began: on time
    stream.sample_array(1.5 * H)  # segment 1 uses P_3; segment 2 would pad P_4 with P_3
    stream.sample_array(2.0 * H)  # ...and now it has
    assert stream.first_unsampled_index == 5
    before = stream.sample_array(2.0 * H)
    assert stream.push_unsampled([3.0])[1] == 1  # P_4 held at P_3, the new point is P_5
    assert [stream.point(j)[0] for j in (3, 4, 5)] == [2.0, 2.0, 3.0]
    np.testing.assert_array_equal(stream.sample_array(2.0 * H), before)


def test_spline_reference_offer_reports_a_late_point_and_leaves_the_past_alone():
    """Through the reference the robot uses: a point offered after its slot was sampled is held one
    knot (``Accepted.held``), and the samples taken before are unchanged."""
    reference = SplineReference(H, lookahead=LOOKAHEAD)
    start = np.array([0.5, 0.0, 0.3, 0.0, 0.0, 0.0])
    reference.reset(start, 0.0)
    assert reference.offer(0.0, start + [0.01, 0, 0, 0, 0, 0]).held == 0
    reference.sample(0.5 * H)
    assert reference.offer(H, start + [0.02, 0, 0, 0, 0, 0]).held == 0
    reference.sample(1.5 * H)
    late = H * 2 + 3 * TICK
    sampled = [(t, reference.sample(t)) for t in (2 * H, 2 * H + TICK, late)]
    accepted = reference.offer(late, start + [0.03, 0, 0, 0, 0, 0])
    assert accepted.held == 1 and not accepted.replaced and not accepted.restarted
    for t, values in sampled:
        for got, want in zip(reference.sample(t), values, strict=True):
            np.testing.assert_array_equal(got, want)
