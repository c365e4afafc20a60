"""Conditioning of the measured wrench into ``F_ext`` for the admittance law.

Order per sample: subtract the payload (hook) and the bias (both in the sensor frame), rotate to
the base frame (tool-frame sensors) -- that is :attr:`WrenchConditioner.measured`, what the force
and torque thresholds act on -- then low-pass and dead band: the output, ``F_ext`` for the law.
Both are the wrench the environment applies to the tool, [N; N m], base frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from lerobot_ff.trajectory.so3 import rotation_matrix

# Payload hook: pose (6,) -> wrench (6,) the payload alone produces, in the sensor frame.
PayloadModel = Callable[[np.ndarray], np.ndarray]


def payload_gravity(
    mass_kg: float, cog_m, frame: str = "tool", gravity_mps2=(0.0, 0.0, -9.81)
) -> PayloadModel:
    """Payload hook: the wrench a point mass (kg) at ``cog_m`` (m, tool frame) exerts under gravity
    (m/s^2, base frame) at a TCP pose, in the sensor ``frame`` ("tool" or "base"; torque about the TCP)."""
    if frame not in ("base", "tool"):
        raise ValueError(f"frame must be 'base' or 'tool', got {frame!r}")
    cog = np.asarray(cog_m, dtype=float).reshape(3)
    weight = mass_kg * np.asarray(gravity_mps2, dtype=float).reshape(3)
    rotation = np.zeros((3, 3))

    def wrench(pose: np.ndarray) -> np.ndarray:
        rotation_matrix(pose[3:], rotation)
        if frame == "tool":
            force = rotation.T @ weight
            return np.concatenate([force, np.cross(cog, force)])
        return np.concatenate([weight, np.cross(rotation @ cog, weight)])

    return wrench


class WrenchConditioner:
    """Bias zeroing, payload compensation, sensor-to-base transform, low-pass and dead band.

    After each call :attr:`measured` holds the sample after bias, payload and frame, before the
    low-pass and the dead band (zero while the bias is estimated): the safety thresholds read it,
    so a short spike or a slow rise is seen at its true size; the law gets the filtered output.

    Args:
        frame: "base" or "tool", the frame the sensor reports in (the driver's ``wrench_frame``).
        deadband: force (N) and torque (N m) dead band, scalar pair or (6,); components inside are
            zeroed and the rest shifted towards zero by the band (continuous).
        cutoff_hz: first-order low-pass cutoff, Hz (None: no filter). Delay ~ 1/(2 pi f_c).
        bias_samples: number of samples averaged into the bias after :meth:`reset` (0: no zeroing).
        payload: optional hook ``pose -> wrench`` of the payload in the sensor frame.
    """

    def __init__(
        self,
        frame: str = "base",
        deadband=(0.0, 0.0),
        cutoff_hz: float | None = None,
        bias_samples: int = 0,
        payload: PayloadModel | None = None,
    ):
        if frame not in ("base", "tool"):
            raise ValueError(f"frame must be 'base' or 'tool', got {frame!r}")
        band = np.asarray(deadband, dtype=float)
        self.deadband = np.repeat(band, 3) if band.shape == (2,) else np.broadcast_to(band, (6,)).copy()
        if np.any(self.deadband < 0) or not np.all(np.isfinite(self.deadband)):
            raise ValueError(f"deadband must be finite and >= 0, got {deadband}")
        if cutoff_hz is not None and not cutoff_hz > 0:
            raise ValueError(f"cutoff_hz must be > 0 Hz or None, got {cutoff_hz}")
        if bias_samples < 0:
            raise ValueError(f"bias_samples must be >= 0, got {bias_samples}")
        self.frame = frame
        self.cutoff_hz = cutoff_hz
        self.bias_samples = int(bias_samples)
        self.payload = payload
        self.bias = np.zeros(6)
        self.output = np.zeros(6)
        self._bias_sum = np.zeros(6)
        self._bias_count = 0
        self._band = self.deadband.tolist()
        self._no_band = not any(self._band)
        self._filtered = [0.0] * 6  # low-pass state, plain floats
        self._primed = False
        self.measured = np.zeros(6)  # N, N m: compensated, unfiltered (see the class docstring)
        self._rotation = np.zeros((3, 3))

    def reset(self) -> None:
        """Forget the filter state and, with ``bias_samples > 0``, re-estimate the bias from the next samples."""
        self._bias_sum[:] = 0.0
        self._bias_count = 0
        self._primed = False
        if self.bias_samples:
            self.bias[:] = 0.0

    def _passthrough(self) -> bool:
        """True when a sample only needs its bias removed: base frame, no payload, filter or band."""
        return (
            self._bias_count >= self.bias_samples
            and self.payload is None
            and self.cutoff_hz is None
            and self._no_band
            and self.frame == "base"
        )

    @property
    def zeroing(self) -> bool:
        """True while the bias is still being estimated (output is zero then)."""
        return self._bias_count < self.bias_samples

    def __call__(self, wrench: np.ndarray, pose: np.ndarray, dt: float) -> np.ndarray:
        """Conditioned base-frame wrench (6,) from a raw sample (6,) at TCP pose (6,); dt in s.

        Returns an output buffer (overwritten by the next call; without filter and dead band it is
        :attr:`measured` itself).
        """
        if self._passthrough():
            # Nothing but the bias to apply: one subtraction instead of the general path (500 Hz).
            measured = np.subtract(wrench, self.bias, out=self.measured)
            if math.isfinite(sum(measured.tolist())):
                return measured
            # Non-finite samples take the general path, whose dead band maps NaN to 0.
        raw = self.measured
        raw[:] = wrench
        if self.payload is not None:
            raw -= self.payload(pose)
        if self.zeroing:
            self._bias_sum += raw
            self._bias_count += 1
            self.bias[:] = self._bias_sum / self._bias_count
            raw[:] = 0.0
            self.output[:] = 0.0
            return self.output
        raw -= self.bias
        if self.frame == "tool":
            rotation = rotation_matrix(pose[3:], self._rotation)
            raw[:3] = rotation @ raw[:3]
            raw[3:] = rotation @ raw[3:]
        values = raw.tolist()
        if self.cutoff_hz is not None and self._primed:
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
            previous = self._filtered
            values = [f + alpha * (r - f) for f, r in zip(previous, values, strict=True)]
        self._filtered, self._primed = values, True
        self.output[:] = [
            (v - band if v > band else v + band if v < -band else 0.0)
            for v, band in zip(values, self._band, strict=True)
        ]
        return self.output
