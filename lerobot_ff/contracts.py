"""The contracts every layer shares: action/observation keys, the files lerobot-ff writes beside a
dataset (docs/ARCHITECTURE.md) and the LeRobot release whose internals it wraps. The bottom layer:
it imports nothing of lerobot_ff or LeRobot."""

from __future__ import annotations

from importlib import metadata
from pathlib import Path

# --- action and observation keys ------------------------------------------------------------------

POSE_KEYS: tuple[str, ...] = ("x.pos", "y.pos", "z.pos", "rx.pos", "ry.pos", "rz.pos")
"""TCP pose in the robot base frame: position (m) and rotation vector (rad)."""

VELOCITY_KEYS: tuple[str, ...] = ("x.vel", "y.vel", "z.vel", "rx.vel", "ry.vel", "rz.vel")
"""Twist: linear velocity (m/s) and base-frame angular velocity (rad/s)."""

ACCELERATION_KEYS: tuple[str, ...] = ("x.acc", "y.acc", "z.acc", "rx.acc", "ry.acc", "rz.acc")
"""Linear (m/s²) and base-frame angular (rad/s²) acceleration."""

GRIPPER_KEY = "gripper.pos"
"""Gripper command in [0, 1] (0 open, 1 closed); never gets feedforward."""

ACTION_KEYS: tuple[str, ...] = (*POSE_KEYS, GRIPPER_KEY)
"""Default layout of a flat action tensor."""

# --- the control-rate telemetry log ---------------------------------------------------------------

TELEMETRY_DIR = "meta/ff_telemetry"
"""Where a recorded dataset keeps its episodes' control-rate logs, relative to the dataset root."""

TELEMETRY_VECTOR_FIELDS: tuple[str, ...] = ("x_d", "xd_d", "xdd_d", "x", "xd", "wrench", "command")
"""The ``(N, 6)`` arrays of a log: reference pose, twist, acceleration; measured pose, twist; wrench;
commanded twist. Beside them: ``t`` (N,) s, ``limit_flags`` (N,) int, ``gripper_d`` (N,)."""


def telemetry_file_name(episode_index: int) -> str:
    """``episode_XXXXXX.npz``: the log of one episode."""
    return f"episode_{episode_index:06d}.npz"


def telemetry_path(root: str | Path, episode_index: int) -> Path:
    """``<root>/meta/ff_telemetry/episode_XXXXXX.npz`` of one episode."""
    return Path(root) / TELEMETRY_DIR / telemetry_file_name(episode_index)


# --- provenance -----------------------------------------------------------------------------------

PROVENANCE_PATH = "meta/lerobot_ff.json"
"""A converted dataset's provenance sidecar, relative to the dataset root."""


# --- the LeRobot release ----------------------------------------------------------------------------

LEROBOT_VERSION = "0.6.1"
"""The LeRobot release lerobot-ff is built on (pinned in pyproject.toml). What wraps LeRobot's
internals checks it (:func:`require_lerobot_version`) and pins the wrapped signatures in a test."""


def require_lerobot_version(what: str) -> None:
    """RuntimeError naming ``what`` unless the installed LeRobot is :data:`LEROBOT_VERSION`."""
    installed = metadata.version("lerobot")
    if installed != LEROBOT_VERSION:
        raise RuntimeError(
            f"lerobot-ff {what} wraps internals of LeRobot {LEROBOT_VERSION}, and LeRobot {installed} is "
            f"installed: install lerobot=={LEROBOT_VERSION} (pyproject.toml pins it), or port the wrapper "
            "and its pinned signatures (tests) to the new release"
        )
