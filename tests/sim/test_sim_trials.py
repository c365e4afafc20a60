"""Trials in a row without a reset, in lock-step with real physics: the scripted operator
(``ff_scripted``) drives ``ur_ff`` (MuJoCo backend), inserts the cube, the cone drops it at a random
place beside the fixture, and the operator picks it from there and inserts it again."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig  # noqa: E402
from lerobot_ff.teleoperators.ff_scripted.planner import Phase  # noqa: E402
from tests.helpers.robots import operator_robot  # noqa: E402

RATE_HZ = 15.0
TRIALS = 3


def run_trials(mode: str, action_space: str, seed: int, max_s: float) -> dict:
    """Run ``TRIALS`` insertions without resetting the scene; what happened, per drop."""
    robot = operator_robot(mode, RATE_HZ, seed)
    teleop = FfScripted(FfScriptedConfig(rate_hz=RATE_HZ, action_space=action_space, seed=seed, id="op"))
    teleop.connect()
    robot.connect()
    try:
        driver = robot.driver
        robot.start_episode(0)  # keep the whole control-rate log
        aims, rests, phase = [], [], None
        for _ in range(int(max_s * RATE_HZ)):
            robot.get_observation()
            robot.send_action(teleop.get_action())  # raises if the safety layer stopped the robot
            if teleop.operator.phase is not phase:
                if phase is Phase.WAIT:  # the cube has come to rest: the operator goes for it
                    rests.append(driver.cube_pose())
                phase = teleop.operator.phase
            state = driver.task_state()
            if state["insertions"] > len(aims):
                aims.append(driver.cone_direction)
            if state["insertions"] == TRIALS:
                break
        wrench = robot.loop.telemetry.arrays()["wrench"]
        return {
            "state": state,
            "aims": aims,
            "rests": np.array(rests),
            "force_peak_n": float(np.linalg.norm(wrench[:, :3], axis=1).max()),
            "force_threshold_n": robot.config.force_threshold_n,
            "hole": driver.hole,
            "trials_seen": teleop.operator.machine.trials_completed,
        }
    finally:
        robot.disconnect()
        teleop.disconnect()


@pytest.mark.parametrize(
    ("mode", "action_space", "seed"), [("finite_difference", "pose", 0), ("spline", "bspline", 1)]
)
def test_trials_in_a_row_pick_the_cube_wherever_the_cone_dropped_it(mode, action_space, seed):
    run = run_trials(mode, action_space, seed, max_s=12.0 * TRIALS)
    hole = run["hole"]
    assert run["state"]["insertions"] == TRIALS, f"only {run['state']['insertions']} insertions"
    assert run["trials_seen"] == TRIALS - 1  # the operator watched each earlier drop come to rest
    # the hand never hit the fixture: the largest push is the chamfer's, far below the safety stop
    assert run["force_peak_n"] < 0.25 * run["force_threshold_n"]
    rests = run["rests"]
    assert len(rests) == TRIALS - 1
    for rest, aim in zip(rests, run["aims"], strict=False):
        offset = rest[:2] - hole.centre
        assert rest[2] == pytest.approx(hole.cube_half, abs=1e-3)  # flat on the table
        assert np.abs(offset).max() > hole.plate_half + 2 * hole.cube_half  # beside the fixture
        assert abs(np.angle(np.exp(1j * (np.arctan2(offset[1], offset[0]) - aim)))) < np.radians(20)
    assert np.linalg.norm(rests[0, :2] - rests[1, :2]) > 0.01  # a different place each time
