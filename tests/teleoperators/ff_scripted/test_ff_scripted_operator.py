"""The scripted operator's clocks: it looks and decides on its own clock, publishes at its rate,
and counts a move as ended only once the device has published its end (no LeRobot, no MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_ff.teleoperators.ff_scripted.operator import DECISION_PERIOD_S, ScriptedOperator
from lerobot_ff.teleoperators.ff_scripted.planner import Perception, Phase
from tests.helpers.operator import CUBE, HOLE, HOME

LOOK_S = 0.01  # s between the calls that let the operator look and decide


def run(operator: ScriptedOperator, rate_hz: float, duration_s: float, robot_at_goal: bool = False):
    """Step every LOOK_S s, publishing every 1 / rate_hz s; returns (decision times, publication
    times, {phase: time entered}). With ``robot_at_goal`` the robot is seen at the hand's goal."""
    decisions, publications, entered = [], [], {}
    every = round(1.0 / (rate_hz * LOOK_S))
    decide = operator._decide

    def recording_decide(t):
        decisions.append(t)
        decide(t)

    operator._decide = recording_decide
    for k in range(round(duration_s / LOOK_S)):
        t = k * LOOK_S
        goal = operator.machine._goal
        tcp = goal if robot_at_goal and goal is not None else HOME
        operator.observe(Perception(t, tcp, CUBE, 0.0))
        if operator.step(t, publish=k % every == 0):
            publications.append(t)
        entered.setdefault(operator.phase, t)
    return np.array(decisions), np.array(publications), entered


def test_pose_operator_decides_between_publications():
    operator = ScriptedOperator(HOLE, rate_hz=5.0, reaction_delay_s=0.2)
    decisions, publications, _ = run(operator, 5.0, 1.0)
    np.testing.assert_allclose(np.diff(publications), 0.2, atol=1e-9)
    np.testing.assert_allclose(np.diff(decisions), DECISION_PERIOD_S, atol=1e-9)


def test_bspline_operator_decides_on_the_knot_grid_only():
    operator = ScriptedOperator(HOLE, rate_hz=5.0, reaction_delay_s=0.2, action_space="bspline")
    decisions, publications, _ = run(operator, 5.0, 1.0)
    np.testing.assert_allclose(decisions, publications, atol=1e-9)


@pytest.mark.parametrize("rate_hz", [5.0, 15.0])
def test_a_move_ends_only_once_an_output_has_shown_its_end(rate_hz):
    """The robot is seen at the goal all along, so only the device's publication of the move's end
    holds the operator back: it descends at the first look after that publication."""
    operator = ScriptedOperator(HOLE, rate_hz=rate_hz, reaction_delay_s=0.0)
    first_move_end = []
    step = operator.step

    def step_and_note(t, publish=True):
        published = step(t, publish)
        if not first_move_end and operator.phase is Phase.APPROACH and operator._segment.duration > 0.3:
            first_move_end.append(operator._segment.t_end)
        return published

    operator.step = step_and_note
    _, publications, entered = run(operator, rate_hz, 3.0, robot_at_goal=True)
    t_end = first_move_end[0]
    sent = publications[publications >= t_end - 1e-9][0]
    assert sent - t_end < 1.0 / rate_hz + 1e-9
    assert entered[Phase.DESCEND] == pytest.approx(sent + LOOK_S)
