"""Lock-step trials of the scripted operator on the MuJoCo ``ur_ff``, frame by frame as LeRobot's
``record_loop`` runs them."""

from __future__ import annotations

import numpy as np

from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig
from tests.helpers.robots import operator_robot


def dart_trial(sigma_m: float, seed: int = 0, max_actions: int = 15 * 14) -> dict:
    """A lock-step trial as record_loop runs it with the executed-action processor: per frame the
    observation, the operator's action (recorded) and the executed one (sent). Arrays per frame."""
    robot = operator_robot("finite_difference", 15.0, seed)
    teleop = FfScripted(FfScriptedConfig(rate_hz=15.0, seed=seed, dart_noise_m=sigma_m, id="op"))
    teleop.connect()
    robot.connect()
    try:
        return _frames(robot, teleop, max_actions)
    finally:
        robot.disconnect()
        teleop.disconnect()


def _frames(robot, teleop, max_actions: int) -> dict:
    rows = {"tcp": [], "cube": [], "action": [], "executed": [], "phase": []}
    for _ in range(max_actions):
        observation = robot.get_observation()
        action = teleop.get_action()
        executed = teleop.executed_action(action)
        rows["tcp"].append([observation[key] for key in POSE_KEYS[:2]])
        rows["cube"].append(robot.driver.cube_pose()[:2])
        rows["action"].append([action[key] for key in POSE_KEYS[:2]])
        rows["executed"].append([executed[key] for key in POSE_KEYS[:2]])
        rows["phase"].append(teleop.operator.phase.value)
        robot.send_action(executed)
        if robot.driver.task_state()["success"]:
            break
    trial = {key: np.array(value) for key, value in rows.items()}
    trial["hole"] = np.asarray(robot.driver.hole.centre)
    trial["success"] = bool(robot.driver.task_state()["success"])
    return trial
