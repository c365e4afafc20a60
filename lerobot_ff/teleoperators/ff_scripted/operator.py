"""The scripted operator without LeRobot: reaction delay, decisions, the hand, the update rate.

:class:`ScriptedOperator` is fed what it sees (``observe``) and asked for its output (``step``) on
the driver's clock. It decides on what it saw ``reaction_delay_s`` ago (at most every
``DECISION_PERIOD_S``), moves its "hand" along the planner's minimum-jerk segments, and publishes
the hand's pose at its reference update rate (held in between), like a teleoperation device
bottlenecked to 5, 15, 60 or 500 Hz. Looking and deciding are not tied to that rate (a person's
eyes are not bottlenecked by the device): ``step(t, publish=False)`` between outputs lets it look
and decide on its own clock. A move counts as ended only once an output showing its end has been
published: before that the robot cannot have been told where the move ends. For the B-spline
action space it publishes control points instead: the hand's pose ``lookahead`` knots ahead,
corrected by ``-h^2/6`` times its acceleration (a uniform cubic B-spline passes through
``(P_{i-1} + 4 P_i + P_{i+1}) / 6``), and decides on the knot grid.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from lerobot_ff.sim.scene import HoleGeometry
from lerobot_ff.teleoperators.ff_scripted.planner import (
    Perception,
    Phase,
    PhaseMachine,
    Segment,
    Skill,
    move_duration,
)

ACTION_SPACES = ("pose", "bspline")
# the phases in which the operator holds the cube above the plate on its way into the hole
BOTTLENECK_PHASES = (Phase.TRANSFER, Phase.ALIGN)
DECISION_PERIOD_S = 0.01  # s: the operator re-decides at most this often
TIME_TOLERANCE_S = 1e-9  # s: clock readings this close count as equal (lock-step sums of periods)


class ScriptedOperator:
    """A closed-loop expert for the cube-in-hole task.

    hole: the fixture's geometry. skill: how it moves. rate_hz: reference update rate (Hz; None:
    every call, a stream). reaction_delay_s: how old what it acts on is (s).
    fingertip_offset_m: fingertips beyond the TCP along the tool axis (m). action_space: "pose"
    (pose targets) or "bspline" (control points on knots 1 / rate_hz apart, ``lookahead`` ahead).
    seed: seeds the operator's misjudgements of where the cube is (``Skill.perception_error_m``,
    redrawn at every phase change), which make it touch the chamfer now and then as people do.
    """

    def __init__(
        self,
        hole: HoleGeometry,
        skill: Skill | None = None,
        rate_hz: float | None = 15.0,
        reaction_delay_s: float = 0.2,
        fingertip_offset_m: float = 0.0,
        action_space: str = "pose",
        lookahead: int = 2,
        seed: int | Sequence[int] | None = 0,
    ):
        if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a positive number of Hz or None (stream), got {rate_hz!r}")
        if not (math.isfinite(reaction_delay_s) and reaction_delay_s >= 0):
            raise ValueError(
                f"reaction_delay_s must be a non-negative number of seconds, got {reaction_delay_s!r}"
            )
        if action_space not in ACTION_SPACES:
            raise ValueError(f"action_space must be one of {ACTION_SPACES}, got {action_space!r}")
        if action_space == "bspline" and rate_hz is None:
            raise ValueError("action_space 'bspline' needs a rate_hz (the knot spacing is 1 / rate_hz)")
        self.machine = PhaseMachine(hole, skill, fingertip_offset_m)
        self.skill = skill or Skill()
        self.rate_hz = rate_hz
        self.reaction_delay_s = float(reaction_delay_s)
        self.action_space = action_space
        self.lookahead = int(lookahead)
        self._seen: deque[Perception] = deque()
        self._segment: Segment | None = None
        self._next_output = 0.0
        self._next_decision = -math.inf
        self._published_through = -math.inf  # s: the time on the hand's path the latest output shows
        self.output_pose: np.ndarray | None = None  # (6,) the published pose target / control point
        self.gripper = 0.0  # the published gripper command, 0 open .. 1 closed
        self._rng = np.random.default_rng(seed)
        self._misjudged = self._misjudgement()

    @property
    def phase(self) -> Phase:
        return self.machine.phase

    def near_hole(self, radius_m: float) -> bool:
        """The bottleneck: the operator carries or aligns the cube above the plate, before inserting,
        and its published pose lies within ``radius_m`` m of the hole axis laterally."""
        if self.output_pose is None or self.machine.phase not in BOTTLENECK_PHASES:
            return False
        lateral = self.output_pose[:2] - np.asarray(self.machine.hole.centre)
        return float(np.linalg.norm(lateral)) <= radius_m

    def observe(self, seen: Perception) -> None:
        """Remember what was seen, as the operator judges it (the cube's position off by its current
        misjudgement); older perceptions than the reaction delay needs are dropped."""
        cube = seen.cube_pose.copy()
        cube[:2] += self._misjudged
        self._seen.append(Perception(seen.t, seen.tcp_pose, cube, seen.gripper))
        while len(self._seen) > 1 and self._seen[1].t <= seen.t - self.reaction_delay_s:
            self._seen.popleft()

    def decision_due(self, t: float, publish: bool = True) -> bool:
        """True when ``step(t, publish)`` will decide (so a fresh perception is worth taking first).

        Pose targets: every ``DECISION_PERIOD_S``. B-spline control points: only together with a
        publication, on the knot grid (what was published, the plan ``lookahead`` knots ahead, is
        never revised; deciding between knots lowered the 5 Hz success rate to one half)."""
        if self.action_space == "bspline" and not (publish and self._output_due(t)):
            return False
        return t >= self._next_decision - TIME_TOLERANCE_S

    def step(self, t: float, publish: bool = True) -> bool:
        """Advance to time ``t`` (s): decide if due and, with ``publish``, publish if due. True when
        a new output was published (``output_pose``, ``gripper``). Call it as often as the operator
        should look (e.g. every control period, ``publish=False``) and with ``publish`` whenever an
        output may be taken."""
        if not self._seen:
            raise RuntimeError("the operator has seen nothing yet: call observe() first")
        if self._segment is None:
            here = self._seen[-1].tcp_pose.copy()
            self._segment = Segment(t, self.skill.shortest_move_s, here, here)
            self._next_output = t
        if self.decision_due(t, publish):
            self._decide(t)
            self._next_decision = t + DECISION_PERIOD_S
        if not (publish and self._output_due(t)):
            return False
        self.output_pose = self._publish(t)
        if self.rate_hz is not None:
            self._next_output = max(self._next_output + 1.0 / self.rate_hz, t)
        return True

    def _decide(self, t: float) -> None:
        seen = self._seen[0]  # the latest perception at least reaction_delay_s old (or the oldest)
        phase = self.machine.phase
        step = self.machine.decide(seen, move_done=self._move_sent(t))
        if step.phase is not phase:
            self._misjudged = self._misjudgement()  # every new phase is a fresh look
        self.gripper = step.gripper
        if step.goal is not None:
            start = self._segment.sample(t)[0]
            speed = self.skill.speed_mps if step.speed_mps is None else step.speed_mps
            duration = move_duration(
                start, step.goal, speed, self.skill.angular_speed_radps, self.skill.shortest_move_s
            )
            self._segment = Segment(t, duration, start, step.goal)

    def _output_due(self, t: float) -> bool:
        return t >= self._next_output - TIME_TOLERANCE_S

    def _move_sent(self, t: float) -> bool:
        """The hand's move has ended by ``t`` (s) and the device has published its end."""
        end = self._segment.t_end - TIME_TOLERANCE_S
        return t >= end and self._published_through >= end

    def _misjudgement(self) -> np.ndarray:
        """m: how far off (x, y) the operator judges the cube's position during one look."""
        return self._rng.normal(0.0, self.skill.perception_error_m, 2)

    def _publish(self, t: float) -> np.ndarray:
        if self.action_space == "pose":
            self._published_through = t
            return self._segment.sample(t)[0]
        h = 1.0 / self.rate_hz
        self._published_through = t + self.lookahead * h
        pose, _, acceleration = self._segment.sample(t + self.lookahead * h)
        pose[:3] -= h * h / 6.0 * acceleration[:3]
        return pose
