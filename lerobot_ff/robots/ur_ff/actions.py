"""What a ``ur_ff`` action is: parsing and validation of the dict that ``send_action`` receives."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS

MAX_ROTVEC_NORM = 100.0  # rad: larger rotation vectors are nonsense (UR reports |r| <= pi)


def parse_action(action: Mapping, require_pose: bool = True) -> tuple[np.ndarray | None, float | None]:
    """(pose (6,) or None, gripper or None) from an action dict; ValueError naming what is wrong."""
    if not isinstance(action, Mapping):
        raise ValueError(
            f"an action must be a dict of {POSE_KEYS + (GRIPPER_KEY,)} -> float, got {type(action).__name__}"
        )
    unknown = [key for key in action if not (isinstance(key, str) and key.endswith((".pos", ".vel")))]
    if unknown:
        raise ValueError(
            f"unknown action keys {unknown}; expected {list(POSE_KEYS) + [GRIPPER_KEY]} "
            "(other '*.pos' / '*.vel' keys are ignored)"
        )
    missing = [key for key in POSE_KEYS if key not in action]
    if require_pose and missing:
        raise ValueError(
            f"action lacks {missing}; expected all of {list(POSE_KEYS)} and optionally {GRIPPER_KEY!r}"
        )
    values = {}
    for key in (*POSE_KEYS, GRIPPER_KEY):
        if key not in action:
            continue
        try:
            value = float(action[key])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action[{key!r}] must be a number, got {action[key]!r}") from exc
        if not math.isfinite(value):
            raise ValueError(f"action[{key!r}] is {value}; actions must be finite")
        values[key] = value
    pose = None if missing else np.array([values[key] for key in POSE_KEYS])
    if pose is not None and np.linalg.norm(pose[3:]) > MAX_ROTVEC_NORM:
        raise ValueError(
            f"the rotation vector {pose[3:].tolist()} has norm {np.linalg.norm(pose[3:]):.3g} rad; "
            f"expected at most {MAX_ROTVEC_NORM} rad (axis * angle)"
        )
    return pose, values.get(GRIPPER_KEY)
