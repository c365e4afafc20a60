"""B-spline test helpers."""

from __future__ import annotations

import numpy as np

from lerobot_ff.trajectory.bspline import UniformCubicBSpline


def received_so_far(reset_point, pushed, t0, h, lookahead):
    """The batch spline of what a stream holds: P_{-1}..P_{lookahead-1} = reset point, then the
    pushed points, then the last point repeated (the stream's padding)."""
    points = np.vstack([np.repeat(reset_point[None], lookahead + 1, axis=0), pushed])
    points = np.vstack([points, np.repeat(points[-1:], 4, axis=0)])
    return UniformCubicBSpline(t0 - h, h, points)
