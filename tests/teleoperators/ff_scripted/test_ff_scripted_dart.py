"""DART-style noise near the hole: the robot executes the operator's action plus a lateral offset,
the operator's (recorded) action stays its own and points from the perturbed state to the axis."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig  # noqa: E402
from lerobot_ff.teleoperators.ff_scripted.perturbation import LIMIT_SIGMAS, LateralNoise  # noqa: E402
from tests.helpers.operator_trials import dart_trial  # noqa: E402
from tests.helpers.robots import operator_robot  # noqa: E402

SIGMA_M = 0.002  # the offset's standard deviation in these trials


@pytest.fixture(scope="module")
def trials():
    """The same seed with the noise on (twice) and off."""
    return {name: dart_trial(sigma) for name, sigma in (("on", SIGMA_M), ("again", SIGMA_M), ("off", 0.0))}


def test_the_robot_executes_the_offset_near_the_hole_only(trials):
    trial = trials["on"]
    offset = trial["executed"] - trial["action"]
    perturbed = np.abs(offset).sum(axis=1) > 0
    assert perturbed.sum() > 15  # more than a second of frames near the hole
    assert set(trial["phase"][perturbed]) <= {"transfer", "align"}
    assert np.all(np.abs(offset) <= LIMIT_SIGMAS * SIGMA_M + 1e-12)
    # the configured amount: the offset reaches the size of sigma (it starts from 0 at the entry)
    assert np.abs(offset).max() > 0.5 * SIGMA_M
    # the TCP follows the executed action: while it aligns (the plan at rest) it deviates from the
    # clean plan by the offset, where without the noise it sits on the plan
    aligning = perturbed & (trial["phase"] == "align")
    deviation = trial["tcp"][aligning] - trial["action"][aligning]
    size = np.median(np.linalg.norm(offset[aligning], axis=1))
    assert np.median(np.linalg.norm(deviation - offset[aligning], axis=1)) < 0.5 * size
    clean = trials["off"]["phase"] == "align"
    plain = np.median(np.linalg.norm(trials["off"]["tcp"][clean] - trials["off"]["action"][clean], axis=1))
    assert np.median(np.linalg.norm(deviation, axis=1)) > 3 * plain


def test_the_recorded_action_points_from_the_perturbed_state_to_the_axis(trials):
    trial = trials["on"]
    offset = trial["executed"] - trial["action"]
    to_axis = trial["hole"] - trial["cube"]  # where the TCP must still move for a centred cube
    off_axis = (np.abs(offset).sum(axis=1) > 0) & (np.linalg.norm(to_axis, axis=1) > 0.001)
    off_axis &= np.isin(trial["phase"], ["align"])
    assert off_axis.sum() > 5
    correction = trial["action"][off_axis] - trial["tcp"][off_axis]
    cosine = np.sum(correction * to_axis[off_axis], axis=1) / (
        np.linalg.norm(correction, axis=1) * np.linalg.norm(to_axis[off_axis], axis=1)
    )
    assert np.mean(cosine > 0.5) > 0.8, cosine


def test_seeded_noise_is_reproducible(trials):
    for key in ("action", "executed", "tcp"):
        np.testing.assert_array_equal(trials["on"][key], trials["again"][key])


def test_off_executes_the_operators_action_unchanged(trials):
    trial = trials["off"]
    np.testing.assert_array_equal(trial["executed"], trial["action"])
    assert trial["success"]


def test_an_unexecuted_offset_is_refused(connected):
    """The stock lerobot-record CLI sends get_action's action as it is: the operator says so."""
    robot, teleop = connected(
        operator_robot("finite_difference", 15.0),
        FfScripted(FfScriptedConfig(rate_hz=15.0, dart_noise_m=SIGMA_M, id="op")),
    )
    robot.send_action(teleop.get_action())
    with pytest.raises(RuntimeError, match="executed_action_processor"):
        teleop.get_action()


def test_config_refuses_bad_dart_values():
    with pytest.raises(ValueError, match="dart_noise_m"):
        FfScriptedConfig(dart_noise_m=-0.001)
    with pytest.raises(ValueError, match="dart_segment_s"):
        FfScriptedConfig(dart_segment_s=0.0)
    with pytest.raises(ValueError, match="rate_hz"):
        FfScriptedConfig(rate_hz=None, dart_noise_m=0.001)


def test_lateral_noise_is_bounded_and_seeded():
    a, b = LateralNoise(0.001, 1.0, [3, 0, 1]), LateralNoise(0.001, 1.0, [3, 0, 1])
    path = np.array([a.advance(1 / 15) for _ in range(3000)])
    np.testing.assert_array_equal(path, [b.advance(1 / 15) for _ in range(3000)])
    assert np.all(np.abs(path) <= LIMIT_SIGMAS * 0.001 + 1e-12)
    assert 0.6e-3 < path.std() < 1.0e-3  # sigma, less what the blend between draws and the clip take
    # smooth: a frame moves it at most the blend's peak speed (1.875 x the largest step per segment)
    peak_mps = 1.875 * 2 * LIMIT_SIGMAS * 0.001 / 1.0
    assert np.abs(np.diff(path, axis=0)).max() <= peak_mps / 15 + 1e-12
