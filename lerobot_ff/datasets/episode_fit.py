"""Fit one episode with the streaming B-spline and label its frames (lookahead 2).

The knot grid, the fit and the labels are :mod:`lerobot_ff.trajectory.fit`'s: for ``F`` frames at
``k h`` (s since the first frame, ``h = 1 / fps``) there are ``F + 2`` control points, the knot of
point ``j`` at frame ``j - 1``; the first three are tied (the curve starts at rest at
``start_pose``) and frame ``k`` is labelled with the point whose knot is frame ``k + 2``.

Decoding replays what the robot does: ``SplineReference(h).reset(start_pose, 0)``, then at frame
``k`` ``update(k h, label_k)`` and ``sample(t)`` for ``t`` in ``[k h, (k + 1) h)``; this reproduces
the fitted curve on the whole episode.

Columns other than the six pose keys (the gripper) keep their source values: frame ``k`` keeps
the command of frame ``k`` (degree 0, no lookahead, no feedforward), which is what ``ff_bspline``
passes through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.datasets.defaults import TELEMETRY_SMOOTHING
from lerobot_ff.datasets.telemetry import ReferenceLog
from lerobot_ff.trajectory import UniformCubicBSpline
from lerobot_ff.trajectory.fit import episode_knot_grid, fit_pose_trajectory, spline_action_labels

LOOKAHEAD = 2
MIN_FRAMES = LOOKAHEAD + 2
"""The tied start (``lookahead + 1`` points) must leave three more of the ``F + 2`` control points."""


@dataclass(frozen=True)
class EpisodeFit:
    """The spline labels of one episode.

    Attributes:
        labels: ``(F, D)`` action vectors: control points under the pose keys (m, rotation
            vector rad, unwrapped along the episode so ``|r|`` may exceed pi), other columns as in
            the source.
        start_pose: ``(6,)`` rest pose of the decoder (the tied first control points).
        spline: the fitted pose curve (``episode_knot_grid``).
        rms: ``(D,)`` RMS residual per action column at the fitted samples (m, rad; 0 off the pose).
        max_abs: ``(D,)`` largest absolute residual per action column.
        fit_source: ``"telemetry"`` (control-rate ``x_d``) or ``"actions"`` (frame-rate actions).
        smoothing: the second-difference penalty used.
    """

    labels: np.ndarray
    start_pose: np.ndarray
    spline: UniformCubicBSpline
    rms: np.ndarray
    max_abs: np.ndarray
    fit_source: str
    smoothing: float


def fit_episode(
    actions: np.ndarray,
    action_names: list[str],
    fps: float,
    smoothing: float,
    reference_log: ReferenceLog | None = None,
) -> EpisodeFit:
    """Fit the pose of one episode over its whole length and label its frames.

    Args:
        actions: ``(F, D)`` frame-rate actions, columns named ``action_names``.
        action_names: must contain the six pose keys.
        fps: frame rate (Hz); knots are ``1 / fps`` apart.
        smoothing: penalty for a fit on ``actions`` (> 0, see :data:`lerobot_ff.datasets.defaults.DEFAULT_SMOOTHING`).
        reference_log: the episode's control-rate reference; when given the pose is fitted on its
            samples inside the episode instead of on ``actions``.

    Raises:
        ValueError: the fit is impossible (too short, singular), with the reason.
    """
    num_frames = len(actions)
    if num_frames < MIN_FRAMES:
        raise ValueError(f"{num_frames} frames; the spline fit needs at least {MIN_FRAMES}")
    pose_columns = [action_names.index(key) for key in POSE_KEYS]
    grid = episode_knot_grid(np.arange(num_frames) / fps)
    if reference_log is None:
        fit_source, t, poses = "actions", np.arange(num_frames) / fps, actions[:, pose_columns]
    else:
        start, end = grid.time_range
        inside = (reference_log.t >= start) & (reference_log.t <= end)
        fit_source, t, poses = "telemetry", reference_log.t[inside], reference_log.x_d[inside]
        smoothing = TELEMETRY_SMOOTHING
    fit = fit_pose_trajectory(
        t,
        poses,
        grid.h,
        t0=grid.t0,
        num_points=grid.num_points,
        smoothing=smoothing,
        equal_start_points=LOOKAHEAD + 1,
    )
    labels = actions.astype(np.float64).copy()
    labels[:, pose_columns] = spline_action_labels(fit.control_points, num_frames, LOOKAHEAD)
    rms, max_abs = np.zeros(actions.shape[1]), np.zeros(actions.shape[1])
    rms[pose_columns], max_abs[pose_columns] = fit.pose.rms, fit.pose.max_abs
    return EpisodeFit(
        labels=labels,
        start_pose=fit.control_points[0].copy(),
        spline=fit.pose.spline,
        rms=rms,
        max_abs=max_abs,
        fit_source=fit_source,
        smoothing=float(smoothing),
    )
