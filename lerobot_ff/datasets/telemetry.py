"""Read the control-rate reference log the robot writes beside a dataset (docs/ARCHITECTURE.md)."""

from __future__ import annotations

import zipfile
import zlib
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

    The file is read as a numpy ``.npz`` archive without pickle (telemetry holds numeric arrays).

    Raises:
        DatasetConversionError: the file is not a readable ``.npz`` (truncated, garbage, a pickle),
            lacks ``t``/``x_d``, has the wrong shapes, non-finite values, decreasing time, or does
            not cover the episode within ``tolerance_s``.
    """
    if not zipfile.is_zipfile(path):
        raise DatasetConversionError(
            f"{path} is not a readable .npz telemetry file (not a zip archive: truncated or not numpy's savez)"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [key for key in ("t", "x_d") if key not in data.files]
            if missing:
                raise DatasetConversionError(f"{path} lacks the arrays {missing} (has {data.files})")
            t = np.asarray(data["t"], dtype=np.float64)
            x_d = np.asarray(data["x_d"], dtype=np.float64)
    except DatasetConversionError:
        raise
    except ValueError as error:
        if "pickle" not in str(error):
            raise DatasetConversionError(f"{path} is not a readable .npz telemetry file ({error})") from None
        raise DatasetConversionError(
            f"{path} holds Python objects (pickled arrays); telemetry is numeric arrays and is read "
            "without unpickling"
        ) from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        raise DatasetConversionError(
            f"{path} is not a readable .npz telemetry file ({type(error).__name__}: {error})"
        ) from None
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
