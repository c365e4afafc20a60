"""``ff_bspline``: streamed B-spline control points -> pose, velocity (and acceleration) features."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import ProcessorStep, ProcessorStepRegistry

from lerobot_ff.contracts import ACCELERATION_KEYS, ACTION_KEYS, POSE_KEYS, VELOCITY_KEYS
from lerobot_ff.processors.action_io import read_columns, transform_action_features, write_columns
from lerobot_ff.trajectory import SplineReference


def decode_control_points(
    reference: SplineReference, points: np.ndarray, first_frame: int, period_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Push ``points`` ``(T, 6)`` (frames ``first_frame ..``) and sample the curve at each frame time.

    Frame ``k`` is at ``k * period_s`` (s) on the reference's clock; its control point is pushed,
    then the curve is sampled at that time (the start of segment ``k``, complete with lookahead 2).

    Returns:
        Pose ``(T, 6)`` (m, rotation vector rad), twist ``(T, 6)`` (m/s, base-frame rad/s) and
        acceleration ``(T, 6)`` (m/s², rad/s²; zero unless the reference has acceleration
        feedforward).
    """
    samples = []
    for k, point in enumerate(points, start=first_frame):
        reference.update(k * period_s, point)
        samples.append(reference.sample(k * period_s))
    pose, velocity, acceleration = (np.array(values) for values in zip(*samples, strict=True))
    return pose, velocity, acceleration


@ProcessorStepRegistry.register("ff_bspline")
@dataclass
class BSplineProcessorStep(ProcessorStep):
    """Decodes streamed cubic B-spline control points into pose, velocity and acceleration.

    Each action is the next control point of a uniform cubic B-spline with knots ``1 / fps``
    apart, under the pose keys ``x.pos ... rz.pos`` (as written by ``lerobot-ff convert``: frame
    ``k`` carries ``P_{k+lookahead}``). The step replaces the pose keys by the pose the spline
    evaluates at the action's frame time and adds its velocity ``x.vel ... rz.vel`` (m/s and true
    base-frame angular velocity, rad/s) and, with ``acceleration=True``, ``x.acc ... rz.acc``
    (m/s², rad/s²). It runs :class:`lerobot_ff.trajectory.SplineReference`, the evaluator the
    robot uses, so its output equals what ``ur_ff`` tracks in spline mode at the frame times.

    Streaming state persists across calls: frame ``k`` (counted from construction or
    :meth:`reset`) is at ``k / fps`` s. The first call starts the curve at rest at the pose
    in the transition's observation (``x.pos ... rz.pos``, as a Robot reports it), or, when the
    observation carries no pose, at the first control point; then every control point is pushed,
    never revised. A chunk ``(B, T, A)`` is ``T`` consecutive frames of each of ``B`` streams; a
    call with a different batch size starts all streams afresh. The gripper and all other keys
    pass through unchanged (degree-0 rule: no feedforward).

    Call :meth:`reset` (``pipeline.reset()``) at every episode start: lerobot-rollout 0.6.1 resets
    the policy pre/post-processors per episode but not a ``robot_action_processor`` pipeline.

    ``*.acc`` is off by default: lerobot-rollout passes only ``*.pos`` / ``*.vel`` keys on to the
    robot. Tensors/arrays gain the new columns appended (``*.vel`` then ``*.acc``). A ``None``
    action passes through.

    Attributes:
        fps: control-point rate (Hz); knot spacing ``1 / fps`` s.
        action_names: column names of tensor actions (must contain the six pose keys).
        lookahead: knots between a control point's frame and its knot (2 for converted datasets).
        acceleration: also output ``x.acc ... rz.acc``.
        max_point_step: rate limit on a control point's change from the previous one (m, rad;
            one value or six), see :class:`lerobot_ff.trajectory.StreamingBSpline`; None: off.
    """

    fps: float = 30.0
    action_names: list[str] = field(default_factory=lambda: list(ACTION_KEYS))
    lookahead: int = 2
    acceleration: bool = False
    max_point_step: float | list[float] | None = None
    _references: list[SplineReference] = field(default_factory=list, init=False, repr=False)
    _next_frame: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.fps > 0:
            raise ValueError(f"fps must be positive (Hz), got {self.fps}")
        # Builds one reference to validate lookahead and max_point_step at construction.
        self._new_reference()

    def _new_reference(self) -> SplineReference:
        return SplineReference(
            1.0 / self.fps,
            lookahead=self.lookahead,
            acceleration_feedforward=self.acceleration,
            max_point_step=self.max_point_step,
        )

    def _start_streams(self, points: np.ndarray, observation: Any) -> None:
        rest_poses = points[:, 0]
        if isinstance(observation, dict) and all(key in observation for key in POSE_KEYS):
            rest_poses = np.broadcast_to(
                read_columns(observation, POSE_KEYS, POSE_KEYS)[0, 0], rest_poses.shape
            )
        self._references = [self._new_reference() for _ in rest_poses]
        for reference, pose in zip(self._references, rest_poses, strict=True):
            reference.reset(pose, 0.0)
        self._next_frame = 0

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        if action is None:
            return transition
        points = read_columns(action, self.action_names, POSE_KEYS)
        if len(self._references) != len(points):
            self._start_streams(points, transition.get(TransitionKey.OBSERVATION))
        decoded = [
            decode_control_points(reference, row, self._next_frame, 1.0 / self.fps)
            for reference, row in zip(self._references, points, strict=True)
        ]
        self._next_frame += points.shape[1]
        pose, velocity, acceleration = (np.stack(values) for values in zip(*decoded, strict=True))
        columns = {key: pose[..., i] for i, key in enumerate(POSE_KEYS)}
        columns.update({key: velocity[..., i] for i, key in enumerate(VELOCITY_KEYS)})
        if self.acceleration:
            columns.update({key: acceleration[..., i] for i, key in enumerate(ACCELERATION_KEYS)})
        new_transition = transition.copy()
        new_transition[TransitionKey.ACTION] = write_columns(action, self.action_names, columns)
        return new_transition

    def reset(self) -> None:
        self._references = []
        self._next_frame = 0

    def get_config(self) -> dict[str, Any]:
        return {
            "fps": self.fps,
            "action_names": list(self.action_names),
            "lookahead": self.lookahead,
            "acceleration": self.acceleration,
            "max_point_step": self.max_point_step,
        }

    def _added_keys(self) -> tuple[str, ...]:
        return VELOCITY_KEYS + (ACCELERATION_KEYS if self.acceleration else ())

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return transform_action_features(features, self.action_names, self._added_keys())
