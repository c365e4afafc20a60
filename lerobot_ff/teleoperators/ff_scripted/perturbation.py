"""DART-style noise near the hole (Laskey et al. 2017): a seeded, bounded, slowly varying lateral
offset the robot executes on top of the operator's action while the operator holds the cube above
the hole, so the recorded demonstrations visit off-axis states and label them with the operator's
own, on-axis action. Pure numpy (no LeRobot, no MuJoCo).

The offset moves smoothly between seeded random offsets: every ``segment_s`` s a fresh one is
drawn (normal, standard deviation ``sigma_m`` in x and in y, clipped to ``LIMIT_SIGMAS`` standard
deviations a side) and the offset blends to it from the last along a minimum-jerk profile; it starts
from zero at each entry to the bottleneck and is zero outside it. Smooth and slow on purpose: a
random walk redrawn every frame (an Ornstein-Uhlenbeck process of the same size, 1 s correlation)
jumped 0.7 mm per 15 Hz frame, which kept the TCP from ever coming to rest for the operator's
alignment (a trial with sigma 2 mm never inserted in 14 s); the blend's peak speed is
1.875 x the step / ``segment_s`` (about 5 mm/s for sigma 2 mm, 1 s), below the operator's 10 mm/s
"at rest". The offset's RMS over a segment is about 0.85 sigma (the blend spends time between draws).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

LIMIT_SIGMAS = 2.0  # the offset is clipped to this many standard deviations in x and in y


class LateralNoise:
    """A bounded, smoothly varying lateral offset (2,) in m, advanced one action at a time."""

    def __init__(self, sigma_m: float, segment_s: float, seed: int | Sequence[int] | None):
        if not (math.isfinite(sigma_m) and sigma_m >= 0):
            raise ValueError(f"sigma_m must be a non-negative number of m, got {sigma_m!r}")
        if not (math.isfinite(segment_s) and segment_s > 0):
            raise ValueError(f"segment_s must be a positive number of s, got {segment_s!r}")
        self.sigma_m = float(sigma_m)
        self.segment_s = float(segment_s)
        self._rng = np.random.default_rng(seed)
        self.reset()

    def reset(self) -> None:
        """Back to no offset (the operator left the bottleneck); the next segment starts at zero."""
        self.offset = np.zeros(2)  # m: the current offset (x, y)
        self._start, self._goal = np.zeros(2), np.zeros(2)
        self._elapsed = self.segment_s  # s into the current segment: a new draw on the next advance

    def advance(self, dt: float) -> np.ndarray:
        """The offset ``dt`` s later; returns a copy (2,) in m."""
        self._elapsed += max(dt, 0.0)
        if self._elapsed >= self.segment_s:
            self._elapsed -= self.segment_s * math.floor(self._elapsed / self.segment_s)
            limit = LIMIT_SIGMAS * self.sigma_m
            self._start, self._goal = (
                self._goal,
                np.clip(self._rng.normal(0.0, self.sigma_m, 2), -limit, limit),
            )
        tau = self._elapsed / self.segment_s
        blend = tau**3 * (10 - 15 * tau + 6 * tau**2)  # minimum jerk, at rest at both ends
        self.offset = self._start + blend * (self._goal - self._start)
        return self.offset.copy()
