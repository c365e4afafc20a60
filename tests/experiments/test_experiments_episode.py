"""The lock-step episode runner: metric definitions on known arrays, and one real episode."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lerobot_ff.experiments.episode import (
    CONTROLLERS,
    EpisodeConfig,
    phase_intervals,
    run_episode,
    tracking_rms_m,
)


def test_phase_intervals_from_the_phase_log():
    phases = [(0.0, "approach"), (1.0, "transfer"), (2.5, "align"), (3.0, "transfer"), (3.5, "release")]
    assert phase_intervals(phases, "transfer", end_s=9.0) == [(1.0, 2.5), (3.0, 3.5)]
    assert phase_intervals(phases, "release", end_s=9.0) == [(3.5, 9.0)]
    assert phase_intervals(phases, "insert", end_s=9.0) == []


def test_tracking_rms_is_over_the_ticks_inside_the_intervals_only():
    t = np.arange(10) * 0.5  # 0 .. 4.5 s
    x_d = np.zeros((10, 6))
    x = np.zeros((10, 6))
    x[:, 0] = 100.0  # huge error outside the window
    x[2:4, :3] = [0.03, 0.04, 0.0]  # 5 cm error at t = 1.0 and 1.5 s
    assert tracking_rms_m({"t": t, "x_d": x_d, "x": x}, [(1.0, 2.0)]) == pytest.approx(0.05)
    assert math.isnan(tracking_rms_m({"t": t, "x_d": x_d, "x": x}, []))


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("controller", "pid", "controller must be one of"),
        ("rate_hz", 0.0, "rate_hz must be a positive"),
        ("stiffness_n_per_m", float("nan"), "stiffness_n_per_m must be a positive"),
        ("timeout_s", -1.0, "timeout_s must be a positive"),
    ],
)
def test_config_refuses_bad_values(field, value, match):
    with pytest.raises(ValueError, match=match):
        EpisodeConfig(**{field: value})


def test_an_episode_runs_the_real_robot_and_operator_to_success():
    config = EpisodeConfig(controller="finite_difference", rate_hz=15.0, seed=0, keep_telemetry=True)
    result = run_episode(config)
    assert result.success, f"no success in {config.timeout_s} s (phases {result.phases})"
    assert result.error is None
    assert 2.0 < result.completion_time_s < config.timeout_s
    assert result.sim_time_s == pytest.approx(result.completion_time_s, abs=1.5 / config.rate_hz)
    log = result.telemetry
    assert len(log["t"]) == pytest.approx(result.sim_time_s * 500, abs=2)  # every 500 Hz tick logged
    names = [phase for _, phase in result.phases]
    assert names[0] == "approach" and "transfer" in names and names.index("transfer") < names.index("insert")
    # The transfer window is the operator's TRANSFER phase, and the metric is recomputable from the log.
    (start, end), *_ = phase_intervals(result.phases, "transfer", result.sim_time_s)
    assert result.transfer_duration_s == pytest.approx(end - start)
    inside = (log["t"] >= start) & (log["t"] < end)
    rms = np.sqrt(np.mean(np.sum((log["x_d"][inside, :3] - log["x"][inside, :3]) ** 2, axis=1)))
    assert result.transfer_rms_error_m == pytest.approx(rms)
    assert 0.0 < result.transfer_rms_error_m < 0.05
    # The cube moved a long way during the transfer: the reference really travelled.
    assert np.ptp(log["x_d"][inside, :2], axis=0).max() > 0.1
    record = result.to_dict()
    assert record["controller"] == "finite_difference" and record["success"] is True
    assert "telemetry" not in record and "keep_telemetry" not in record


def test_controllers_cover_the_papers_modes_at_one_stiffness():
    modes = {(c.reference_mode, c.acceleration_feedforward, c.action_space) for c in CONTROLLERS.values()}
    assert modes == {
        ("position", False, "pose"),
        ("finite_difference", False, "pose"),
        ("spline", False, "bspline"),
        ("spline", True, "bspline"),
    }


def test_run_episodes_refuses_no_workers():
    from lerobot_ff.experiments.batch import run_episodes

    with pytest.raises(ValueError, match="workers must be >= 1"):
        run_episodes([EpisodeConfig(controller="position")], workers=0)
