"""``ff_delta_to_velocity``: pose actions -> pose + finite-difference velocity features."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import EnvTransition, TransitionKey
from lerobot.processor import ProcessorStep, ProcessorStepRegistry

from lerobot_ff.contracts import ACTION_KEYS, POSE_KEYS, VELOCITY_KEYS
from lerobot_ff.processors.action_io import read_columns, transform_action_features, write_columns
from lerobot_ff.trajectory import pose_velocity


def chunk_velocity(poses: np.ndarray, period_s: float, previous: np.ndarray | None) -> np.ndarray:
    """Backward-difference twists of consecutive poses one period apart.

    Args:
        poses: ``(T, 6)`` poses (m, rotation vector rad) at times ``k * period_s``.
        period_s: time between consecutive poses (s).
        previous: ``(6,)`` pose one period before ``poses[0]``, or ``None``.

    Returns:
        ``(T, 6)`` twists (m/s, base-frame rad/s): element ``k`` is ``(x_k - x_{k-1}) / period_s``
        with the angular part from the relative rotation; element 0 differs against ``previous``
        and is zero when ``previous`` is ``None``.
    """
    stream = poses if previous is None else np.vstack([previous, poses])
    return pose_velocity(stream, np.arange(len(stream)) * period_s)[len(stream) - len(poses) :]


@ProcessorStepRegistry.register("ff_delta_to_velocity")
@dataclass
class DeltaToVelocityProcessorStep(ProcessorStep):
    """Adds finite-difference velocity features to a stream of pose actions.

    Each action carries a TCP pose (keys ``x.pos y.pos z.pos rx.pos ry.pos rz.pos``: metres and a
    rotation vector in radians). The step adds ``x.vel ... rz.vel``: the backward difference
    ``(x_k - x_{k-1}) / (1 / fps)`` in m/s, and the base-frame angular velocity
    ``log(R_k R_{k-1}^T) * fps`` in rad/s (:func:`lerobot_ff.trajectory.pose_velocity`). Poses,
    the gripper and every other key pass through unchanged.

    ``x_{k-1}`` is the previous action of the same stream: for a chunk ``(B, T, A)`` the previous
    element of the chunk, for a chunk's first element (or a single action) the last action of the
    previous call; after construction or :meth:`reset` the first action gets zero velocity. Each
    batch row is its own stream; a call with a different batch size starts all streams afresh.

    Call :meth:`reset` (``pipeline.reset()``) at every episode start: lerobot-rollout 0.6.1 resets
    the policy pre/post-processors per episode but not a ``robot_action_processor`` pipeline.

    Dicts gain the ``*.vel`` keys; tensors/arrays, whose columns follow ``action_names``, gain six
    columns appended in the order ``x.vel ... rz.vel``. A ``None`` action passes through.

    Attributes:
        fps: action rate (Hz); consecutive actions are ``1 / fps`` seconds apart.
        action_names: column names of tensor actions (must contain the six pose keys).
    """

    fps: float = 30.0
    action_names: list[str] = field(default_factory=lambda: list(ACTION_KEYS))
    _previous: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.fps > 0:
            raise ValueError(f"fps must be positive (Hz), got {self.fps}")

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        action = transition.get(TransitionKey.ACTION)
        if action is None:
            return transition
        poses = read_columns(action, self.action_names, POSE_KEYS)
        if self._previous is not None and len(self._previous) != len(poses):
            self._previous = None
        velocity = np.stack(
            [
                chunk_velocity(row, 1.0 / self.fps, None if self._previous is None else self._previous[b])
                for b, row in enumerate(poses)
            ]
        )
        self._previous = poses[:, -1].copy()
        new_transition = transition.copy()
        new_transition[TransitionKey.ACTION] = write_columns(
            action, self.action_names, {key: velocity[..., i] for i, key in enumerate(VELOCITY_KEYS)}
        )
        return new_transition

    def reset(self) -> None:
        self._previous = None

    def get_config(self) -> dict[str, Any]:
        return {"fps": self.fps, "action_names": list(self.action_names)}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return transform_action_features(features, self.action_names, VELOCITY_KEYS)
