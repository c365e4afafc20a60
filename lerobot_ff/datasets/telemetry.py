"""Read the control-rate reference log the robot writes beside a dataset (docs/ARCHITECTURE.md)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_ff.datasets.errors import DatasetConversionError


@dataclass(frozen=True)
class ReferenceLog:
    """The reference pose the controller tracked during one episode.

    Attributes:
        t: ``(N,)`` seconds since the episode's first frame, non-decreasing.
        x_d: ``(N, 6)`` reference poses (m, rotation vector rad).
    """

    t: np.ndarray
    x_d: np.ndarray


def load_reference_log(path: Path, duration_s: float, tolerance_s: float) -> ReferenceLog:
    """Load and validate ``t`` and ``x_d`` of a telemetry file covering ``[0, duration_s]``.

    Raises:
        DatasetConversionError: the file lacks ``t``/``x_d``, has the wrong shapes, non-finite
            values, decreasing time, or does not cover the episode within ``tolerance_s``.
    """
    with np.load(path) as data:
        missing = [key for key in ("t", "x_d") if key not in data.files]
        if missing:
            raise DatasetConversionError(f"{path} lacks the arrays {missing} (has {data.files})")
        t = np.asarray(data["t"], dtype=np.float64)
        x_d = np.asarray(data["x_d"], dtype=np.float64)
    if t.ndim != 1 or x_d.shape != (len(t), 6) or len(t) < 2:
        raise DatasetConversionError(
            f"{path}: t has shape {t.shape} and x_d {x_d.shape}; expected (N,) and (N, 6) with N >= 2"
        )
    bad = np.flatnonzero(~(np.isfinite(t) & np.isfinite(x_d).all(axis=1)))
    if len(bad):
        raise DatasetConversionError(
            f"{path}: {len(bad)} sample(s) with NaN/inf t or x_d, the first is sample {bad[0]} at t = {t[bad[0]]}"
        )
    if np.any(np.diff(t) < 0):
        sample = int(np.argmax(np.diff(t) < 0)) + 1
        raise DatasetConversionError(
            f"{path}: t decreases at sample {sample} ({t[sample - 1]} -> {t[sample]} s)"
        )
    if t[0] > tolerance_s or t[-1] < duration_s - tolerance_s:
        raise DatasetConversionError(
            f"{path} covers {t[0]:.4f} .. {t[-1]:.4f} s; expected it to cover the episode's frames "
            f"0 .. {duration_s:.4f} s (within {tolerance_s} s)"
        )
    return ReferenceLog(t=t, x_d=x_d)
