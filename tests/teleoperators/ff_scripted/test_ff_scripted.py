"""``ff_scripted`` as a LeRobot teleoperator driving ``ur_ff`` on the MuJoCo backend, in lock-step."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from lerobot.teleoperators.utils import make_teleoperator_from_config  # noqa: E402

from lerobot_ff import rendezvous  # noqa: E402
from lerobot_ff.robots.ur_ff import UrFf  # noqa: E402
from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig  # noqa: E402
from lerobot_ff.teleoperators.ff_scripted.operator import DECISION_PERIOD_S, ScriptedOperator  # noqa: E402
from tests.helpers.robots import operator_robot  # noqa: E402


def run_trial(robot: UrFf, teleop: FfScripted, max_actions: int) -> dict:
    """What lerobot-record does per frame: observe, ask the operator, act (one action period of sim)."""
    for _ in range(max_actions):
        robot.get_observation()
        robot.send_action(teleop.get_action())
        state = robot.driver.task_state()
        if state["success"]:
            break
    return state


def test_made_by_lerobots_factory_with_ur_ffs_action_keys():
    teleop = make_teleoperator_from_config(FfScriptedConfig(id="op"))
    assert isinstance(teleop, FfScripted)
    assert teleop.action_features == operator_robot("position", 15.0).action_features
    assert teleop.feedback_features == {}


def test_without_a_simulation_it_says_what_it_needs():
    assert not rendezvous.robots()  # no robot, so no simulation, is connected in this process
    teleop = FfScripted(FfScriptedConfig(id="op"))
    teleop.connect()
    try:
        with pytest.raises(RuntimeError, match="--robot.backend=mujoco"):
            teleop.get_action()
    finally:
        teleop.disconnect()


def test_config_refuses_bad_values():
    with pytest.raises(ValueError, match="rate_hz"):
        FfScriptedConfig(rate_hz=-5.0)
    with pytest.raises(ValueError, match="action_space"):
        FfScriptedConfig(action_space="joints")
    with pytest.raises(ValueError, match="perception_error_m"):
        FfScriptedConfig(perception_error_m=-0.001)


@pytest.mark.parametrize(
    ("mode", "space", "seed"), [("finite_difference", "pose", 0), ("spline", "bspline", 3)]
)
def test_operator_picks_and_inserts_the_cube_through_ur_ff(connected, mode, space, seed):
    robot, teleop = connected(
        operator_robot(mode, 15.0, seed),
        FfScripted(FfScriptedConfig(rate_hz=15.0, action_space=space, id="op")),
    )
    action = teleop.get_action()
    assert set(action) == set(robot.action_features) and all(np.isfinite(list(action.values())))
    state = run_trial(robot, teleop, max_actions=15 * 12)
    assert state["success"], f"no success in 12 s (phase {teleop.operator.phase})"
    assert state["completion_time_s"] < 10.0
    assert state["insertion_force_peak_n"] < 0.5 * robot.config.force_threshold_n  # compliant insertion


def test_operator_waits_for_a_lagging_robot(connected):
    """Position-only references lag (D v / K): the operator waits for the robot, so the baseline
    takes longer than finite-difference feedforward on the same cube."""
    times = {}
    for mode in ("position", "finite_difference"):
        robot, teleop = connected(
            operator_robot(mode, 15.0, seed=1), FfScripted(FfScriptedConfig(rate_hz=15.0, id="op"))
        )
        state = run_trial(robot, teleop, max_actions=15 * 14)
        assert state["success"]
        times[mode] = state["completion_time_s"]
        robot.disconnect()
        teleop.disconnect()
    assert times["finite_difference"] < 0.9 * times["position"]


def test_the_operator_looks_and_decides_between_actions(connected, monkeypatch):
    """The simulation's period hook lets the operator look and decide every 10 ms of simulated
    time, not only when it is asked for an action (every 67 ms at 15 Hz)."""
    decisions = []
    decide = ScriptedOperator._decide
    monkeypatch.setattr(ScriptedOperator, "_decide", lambda self, t: (decisions.append(t), decide(self, t)))
    robot, teleop = connected(
        operator_robot("finite_difference", 15.0), FfScripted(FfScriptedConfig(rate_hz=15.0, id="op"))
    )
    for _ in range(15):
        robot.send_action(teleop.get_action())
    gaps = np.diff(decisions)
    assert len(decisions) >= 95  # ~1 s
    assert gaps.min() >= DECISION_PERIOD_S - 1e-9
    assert gaps.max() <= DECISION_PERIOD_S + robot.driver.period_s + 1e-9
    teleop.disconnect()
    assert teleop._on_period not in robot.driver.period_hooks


def test_a_new_scene_restarts_the_operator(connected):
    robot, teleop = connected(
        operator_robot("finite_difference", 15.0), FfScripted(FfScriptedConfig(rate_hz=15.0, id="op"))
    )
    for _ in range(20):
        robot.send_action(teleop.get_action())
    first = teleop.operator
    robot.driver.reset_scene(7)
    robot.loop.reset()
    teleop.get_action()
    assert teleop.operator is not first
    np.testing.assert_allclose(teleop.operator._segment.start, robot.driver.read_state().tcp_pose)


def test_stream_feeds_the_robot_every_control_period(connected):
    robot = operator_robot("stream", 30.0)
    teleop = FfScripted(FfScriptedConfig(rate_hz=None, id="op"))
    robot, teleop = connected(robot, teleop)  # the rendezvous links the operator as a stream source
    fed = []
    feed = robot.feed_stream
    robot.feed_stream = lambda t, pose, gripper=None: (fed.append(t), feed(t, pose, gripper))
    state = run_trial(robot, teleop, max_actions=30 * 10)
    assert state["success"]
    np.testing.assert_allclose(np.diff(fed), robot.driver.period_s, atol=1e-9)  # 500 Hz, not 30 Hz
    assert robot.loop.reference.last_update_time == pytest.approx(fed[-1])
    teleop.attach(None)
    assert teleop._on_period not in robot.driver.period_hooks


def test_an_operator_connected_after_the_robot_watches_its_simulation(connected):
    robot = operator_robot("finite_difference", 15.0)
    teleop = FfScripted(FfScriptedConfig(rate_hz=15.0, id="op"))
    robot.connect()
    teleop.connect()  # the rendezvous attaches the robot that is already connected
    try:
        assert teleop._on_period in robot.driver.period_hooks
        assert run_trial(robot, teleop, max_actions=15 * 20)["success"]
    finally:
        teleop.disconnect()
        robot.disconnect()
    assert teleop not in rendezvous.teleoperators() and robot not in rendezvous.robots()
