"""Read the control-rate reference log the robot writes beside a dataset, and tell whether it is the
log of a given episode (docs/ARCHITECTURE.md, "Which episode a log belongs to")."""

from __future__ import annotations

import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_ff.contracts import TELEMETRY_FRAME_FIELDS
from lerobot_ff.datasets.errors import DatasetConversionError

DURATION_TOLERANCE_FRAMES = 2
"""How far (frame periods) an older log's span may differ from its episode's ``F / fps`` s: it ends
one period after the last frame's observation, which lags its timestamp when the record loop falls
behind."""
REFERENCE_TOLERANCE_M = 0.002
"""How far (m, median over the frames) an older log's reference may pass from the commanded positions beyond what its
reference mode explains (:func:`reference_action_mismatch`): safety clamping and float noise."""
REFERENCE_WINDOW_FRAMES = 3
"""Frame periods after frame ``k`` by which the reference has passed frame ``k``'s command."""


@dataclass(frozen=True)
class ReferenceLog:
    """The reference pose the controller tracked during one episode.

    Attributes:
        t: ``(N,)`` seconds since the episode's first frame, non-decreasing.
        x_d: ``(N, 6)`` reference poses (m, rotation vector rad).
        frame_t, frame_action, frame_state: the identity of the episode the log was recorded with
            (:data:`lerobot_ff.contracts.TELEMETRY_FRAME_FIELDS`); None in a log written before
            lerobot-ff kept them, or by a script.
    """

    t: np.ndarray
    x_d: np.ndarray
    frame_t: np.ndarray | None = None
    frame_action: np.ndarray | None = None
    frame_state: np.ndarray | None = None


def load_reference_log(path: Path, duration_s: float | None = None, tolerance_s: float = 0.0) -> ReferenceLog:
    """Load and validate ``t`` and ``x_d`` (and the ``frame_*`` identity, if any) of a telemetry file
    covering ``[0, duration_s]`` (not checked when None).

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
            frames = {name: data[name] for name in TELEMETRY_FRAME_FIELDS if name in data.files}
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
    log = ReferenceLog(t=t, x_d=x_d, **_frame_arrays(path, frames))
    if duration_s is not None:
        check_coverage(log, path, duration_s, tolerance_s)
    return log


def check_coverage(log: ReferenceLog, path: Path, duration_s: float, tolerance_s: float) -> None:
    """DatasetConversionError unless ``log`` covers the frames ``0 .. duration_s`` s within ``tolerance_s``."""
    if log.t[0] > tolerance_s or log.t[-1] < duration_s - tolerance_s:
        raise DatasetConversionError(
            f"{path} covers {log.t[0]:.4f} .. {log.t[-1]:.4f} s; expected it to cover the episode's frames "
            f"0 .. {duration_s:.4f} s (within {tolerance_s} s)"
        )


def _frame_arrays(path: Path, frames: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The validated ``frame_*`` arrays of a log (all three or ``frame_t`` and ``frame_action``)."""
    if not frames:
        return {}
    if "frame_t" not in frames or "frame_action" not in frames:
        raise DatasetConversionError(
            f"{path} has {sorted(frames)} but not both frame_t and frame_action (the episode's identity)"
        )
    count = len(frames["frame_t"])
    for name, values in frames.items():
        expected_ndim = 1 if name == "frame_t" else 2
        if values.ndim != expected_ndim or len(values) != count or values.dtype.kind != "f":
            raise DatasetConversionError(
                f"{path}: {name} has shape {values.shape} and dtype {values.dtype}; expected a float array "
                f"of {count} rows ({expected_ndim}-d), one per frame"
            )
    return {
        "frame_t": frames["frame_t"].astype(np.float64),
        "frame_action": frames["frame_action"].astype(np.float32),
        **({"frame_state": frames["frame_state"].astype(np.float32)} if "frame_state" in frames else {}),
    }


def episode_mismatch(
    log: ReferenceLog,
    actions: np.ndarray,
    states: np.ndarray | None,
    fps: float,
    pose_columns: list[int],
) -> str | None:
    """Why ``log`` is not the log of the episode whose frames stored ``actions`` ``(F, D)`` and
    ``states`` ``(F, S)`` (or None) at ``fps`` Hz; None when it is.

    A log that carries its episode's identity (``frame_action``) matches exactly: the same number of
    frames and, bit for bit in float32, the same actions and observation states. An older log is
    judged on what it recorded: it must span the episode's ``F / fps`` s within
    :data:`DURATION_TOLERANCE_FRAMES` frame periods, and its reference must pass by every frame's
    commanded position (:func:`reference_action_mismatch`).
    """
    frames = len(actions)
    if log.frame_action is None:
        span, expected = float(log.t[-1]), frames / fps
        if abs(span - expected) > DURATION_TOLERANCE_FRAMES / fps:
            return (
                f"the log runs {span:.3f} s; the episode's {frames} frames span {expected:.3f} s "
                f"(within {DURATION_TOLERANCE_FRAMES} frame periods)"
            )
        return reference_action_mismatch(log, actions[:, pose_columns[:3]], fps)
    if len(log.frame_action) != frames:
        return f"the log was recorded with {len(log.frame_action)} frames; the episode has {frames}"
    stored = actions.astype(np.float32)
    if log.frame_action.shape != stored.shape:
        return f"the log's actions have {log.frame_action.shape[1]} entries; the episode's have {stored.shape[1]}"
    differ = np.flatnonzero((log.frame_action != stored).any(axis=1))
    if len(differ):
        largest = float(np.max(np.abs(log.frame_action - stored)))
        return (
            f"{len(differ)} of its {frames} frames' actions differ from the episode's (the first is frame "
            f"{differ[0]}, largest difference {largest:.3g})"
        )
    if log.frame_state is not None and states is not None:
        recorded = states.astype(np.float32)
        if log.frame_state.shape != recorded.shape or np.any(log.frame_state != recorded):
            return "its frames' actions are the episode's but their observation.state differs"
    return None


def reference_action_mismatch(log: ReferenceLog, positions: np.ndarray, fps: float) -> str | None:
    """Why the reference of ``log`` does not follow the commanded ``positions`` ``(F, 3)`` (m) of an
    episode at ``fps`` Hz; None when it does.

    Every reference mode passes by frame ``k``'s commanded position within a few frame periods of
    frame ``k``: ``position`` and a held finite difference at once, a linear finite difference one
    period later, the spline (lookahead 2) within two knots and by at most a sixth of the commands'
    second difference (the curve at a knot is ``(P[k-1] + 4 P[k] + P[k+1]) / 6``). So for each frame
    the closest reference position within ``[k - 1, k + REFERENCE_WINDOW_FRAMES]`` periods, less that
    sixth, is the frame's excess; the median excess over the frames must stay within
    :data:`REFERENCE_TOLERANCE_M` (a median: safety clamping may hold the reference off a few frames'
    commands, while another episode's log is centimetres off most of them).
    """
    h = 1.0 / fps
    frames = len(positions)
    curvature = np.zeros(frames)
    if frames >= 3:
        curvature[1:-1] = np.linalg.norm(positions[2:] - 2 * positions[1:-1] + positions[:-2], axis=1) / 6
    excess = []
    for k, position in enumerate(positions):
        window = (log.t >= (k - 1) * h) & (log.t <= (k + REFERENCE_WINDOW_FRAMES) * h)
        if window.any():
            distance = float(np.min(np.linalg.norm(log.x_d[window, :3] - position, axis=1)))
            excess.append(max(distance - curvature[k], 0.0))
    if not excess:
        return "its reference has no sample near any of the episode's frames"
    median = float(np.median(excess))
    if median <= REFERENCE_TOLERANCE_M:
        return None
    return (
        f"its reference passes the episode's commanded positions {median * 1000:.1f} mm away (median over "
        f"{len(excess)} frames; allowed {REFERENCE_TOLERANCE_M * 1000:.1f} mm): it follows another episode's actions"
    )
