"""The seam of DART-style noise in LeRobot's ``record()``: a ``robot_action_processor`` that hands
the robot the connected ``ff_scripted`` operator's executed action (its action plus the offset),
while ``teleop_action_processor`` (identity) gives the dataset the operator's own action.

LeRobot 0.6.1's ``record_loop`` records ``teleop_action_processor((action, obs))`` and sends
``robot.send_action(robot_action_processor((action, obs)))``; ``record(cfg, robot_action_processor=
executed_action_processor())`` keeps the stock recorder. Imported on its own (not from the package):
LeRobot's processor package imports torch.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.processor import RobotActionProcessorStep, RobotProcessorPipeline
from lerobot.processor.converters import robot_action_observation_to_transition, transition_to_robot_action

from lerobot_ff import rendezvous
from lerobot_ff.teleoperators.ff_scripted.ff_scripted import FfScripted


@dataclass
class ExecutedActionStep(RobotActionProcessorStep):
    """The action to send: the connected ``ff_scripted`` operator's ``executed_action`` of it."""

    def action(self, action):
        operators = [t for t in rendezvous.teleoperators() if isinstance(t, FfScripted)]
        if len(operators) != 1:
            raise RuntimeError(
                f"ExecutedActionStep needs exactly one connected ff_scripted operator, found {len(operators)}"
            )
        return operators[0].executed_action(action)

    def transform_features(self, features):
        return features


def executed_action_processor() -> RobotProcessorPipeline:
    """``record()``'s ``robot_action_processor`` for ``ff_scripted`` with ``dart_noise_m`` > 0."""
    return RobotProcessorPipeline(
        steps=[ExecutedActionStep()],
        to_transition=robot_action_observation_to_transition,
        to_output=transition_to_robot_action,
    )
