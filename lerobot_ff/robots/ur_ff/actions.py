"""What a ``ur_ff`` action is: parsing and validation of the dict that ``send_action`` receives.

An action maps ``x.pos .. rz.pos`` (the TCP pose in the base frame, m and rotation vector rad; in
spline mode a B-spline control point) and optionally ``gripper.pos`` (in [0, 1]) to real numbers
(:func:`lerobot_ff.contracts.real_number`: Python int/float, numpy real scalars, one-element arrays
or tensors of a real dtype; never strings, bytes, bool, complex or None; always finite). Other keys
ending in ``.pos`` or ``.vel`` (lerobot-rollout sends the observation's keys when it returns home)
obey the same rule and are then ignored; any other key is refused. The rotation vector is at most
:data:`~lerobot_ff.contracts.MAX_ROTVEC_NORM` long. Every refusal is a ``ValueError`` naming the key.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS, check_pose, real_number

IGNORED_SUFFIXES = (".pos", ".vel")
"""Keys other than the action's own that are accepted (validated, then ignored)."""


def parse_action(action: Mapping, require_pose: bool = True) -> tuple[np.ndarray | None, float | None]:
    """(pose (6,) or None, gripper or None) from an action dict; ValueError naming what is wrong.

    Without ``require_pose`` (stream mode) the pose is None unless all six pose keys are present.
    """
    if not isinstance(action, Mapping):
        raise ValueError(
            f"an action must be a dict of {POSE_KEYS + (GRIPPER_KEY,)} -> float, got {type(action).__name__}"
        )
    unknown = [key for key in action if not (isinstance(key, str) and key.endswith(IGNORED_SUFFIXES))]
    if unknown:
        raise ValueError(
            f"unknown action keys {unknown}; expected {list(POSE_KEYS) + [GRIPPER_KEY]} "
            "(other '*.pos' / '*.vel' keys must be real numbers too and are ignored)"
        )
    missing = [key for key in POSE_KEYS if key not in action]
    if require_pose and missing:
        raise ValueError(
            f"action is missing {missing}; expected all of {list(POSE_KEYS)} and optionally {GRIPPER_KEY!r}"
        )
    values = {key: real_number(value, f"action[{key!r}]") for key, value in action.items()}
    pose = None if missing else check_pose([values[key] for key in POSE_KEYS], "action pose")
    return pose, values.get(GRIPPER_KEY)
