"""docs/DESIGN.md's 1-DoF study with the real reference classes: what each mode costs in tracking error.

K = 500 N/m, M = 5 kg, critical damping, a 0.4 m minimum-jerk move in 0.8 s, 500 Hz control,
30 Hz actions, RMS error over 2 s. The plant is the admittance law itself (a perfect velocity
loop): xdd = xdd_d + (D (xd_d - xd) + K (x_d - x)) / M.

Measured here (mm RMS): position 72.8, finite difference hold 19.7, finite difference linear 21.7
(11.2 when each target is the pose one frame ahead), spline velocity FF 11.4, spline velocity and
acceleration FF 0.23 (the table in docs/DESIGN.md). The linear mode interpolates towards a target
after receiving it, so it runs one period late unless targets lead by a frame.
"""

import numpy as np
import pytest

from lerobot_ff.trajectory import (
    episode_knot_grid,
    fit_pose_trajectory,
    make_reference,
    spline_action_labels,
)

STIFFNESS, MASS = 500.0, 5.0  # N/m, kg
DAMPING = 2.0 * np.sqrt(STIFFNESS * MASS)  # N s/m, critical
DT, FPS, DURATION = 0.002, 30.0, 2.0  # s, Hz, s
MOVE_START, MOVE_TIME, DISTANCE = 0.2, 0.8, 0.4  # s, s, m


def minimum_jerk(t):
    s = np.clip((t - MOVE_START) / MOVE_TIME, 0.0, 1.0)
    return DISTANCE * (10 * s**3 - 15 * s**4 + 6 * s**5)


def rms_error_mm(reference, actions) -> float:
    """Run the closed loop, one action per frame (received at the first tick at or after it)."""
    x = v = 0.0
    reference.reset(np.zeros(6), 0.0)
    errors, k = [], 0
    for i in range(int(round(DURATION / DT))):
        t = i * DT
        while k < len(actions) and k / FPS <= t + 1e-9:
            reference.update(t, np.r_[actions[k], 0.0, 0.0, 0.0, 0.0, 0.0])
            k += 1
        x_d, xd_d, xdd_d = reference.sample(t)
        acceleration = xdd_d[0] + (DAMPING * (xd_d[0] - v) + STIFFNESS * (x_d[0] - x)) / MASS
        v += acceleration * DT
        x += v * DT
        errors.append(x - minimum_jerk(t + DT))
    return 1e3 * float(np.sqrt(np.mean(np.square(errors))))


@pytest.fixture(scope="module")
def frames():
    return np.arange(int(DURATION * FPS) + 1) / FPS


@pytest.fixture(scope="module")
def spline_labels(frames):
    grid = episode_knot_grid(frames)
    t = np.linspace(frames[0], frames[-1], 4000)
    poses = np.zeros((len(t), 6))
    poses[:, 0] = minimum_jerk(t)
    fit = fit_pose_trajectory(t, poses, grid.h, t0=grid.t0, num_points=grid.num_points, equal_start_points=3)
    assert fit.pose.rms[0] < 1e-5  # the spline space holds a minimum-jerk move to ~0.3 um
    return spline_action_labels(fit.control_points, len(frames), lookahead=2)[:, 0]


def test_feedforward_study_reproduces_design_numbers(frames, spline_labels):
    period = 1 / FPS
    targets = minimum_jerk(frames)
    errors = {
        "position": rms_error_mm(make_reference("position", period_s=period), targets),
        "fd_hold": rms_error_mm(make_reference("finite_difference", period_s=period), targets),
        "fd_linear": rms_error_mm(
            make_reference("finite_difference", period_s=period, interpolation="linear"), targets
        ),
        "fd_linear_leading": rms_error_mm(
            make_reference("finite_difference", period_s=period, interpolation="linear"),
            minimum_jerk(frames + period),
        ),
        "spline_vel": rms_error_mm(
            make_reference("spline", period_s=period, acceleration_feedforward=False), spline_labels
        ),
        "spline_vel_acc": rms_error_mm(make_reference("spline", period_s=period), spline_labels),
    }
    assert errors["position"] == pytest.approx(72.0, rel=0.1)
    assert errors["fd_hold"] == pytest.approx(19.0, rel=0.1)
    assert errors["fd_linear"] == pytest.approx(21.7, rel=0.1)
    assert errors["fd_linear_leading"] == pytest.approx(11.0, rel=0.1)
    assert errors["spline_vel"] == pytest.approx(11.0, rel=0.1)
    assert errors["spline_vel_acc"] < 1.0
    assert errors["spline_vel_acc"] < errors["spline_vel"] / 10
