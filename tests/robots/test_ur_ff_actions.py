"""parse_action: what a ur_ff action may hold, value by value (no robot needed)."""

from fractions import Fraction

import numpy as np
import pytest
import torch

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS
from lerobot_ff.robots.ur_ff.actions import parse_action

HOME = [0.4, -0.1, 0.3, 0.0, 3.1, 0.2]


def action(**values):
    out = dict(zip(POSE_KEYS, HOME, strict=True))
    out[GRIPPER_KEY] = 0.5
    out.update(values)
    return out


REAL = {
    "int": 1,
    "float": 0.25,
    "numpy float32": np.float32(0.25),
    "numpy int64": np.int64(1),
    "0-d array": np.array(0.25),
    "1-element array": np.array([0.25]),
    "0-d tensor": torch.tensor(0.25),
    "1-element tensor": torch.tensor([0.25], dtype=torch.float64),
    "int tensor": torch.tensor(1),
}


@pytest.mark.parametrize("kind", list(REAL))
@pytest.mark.parametrize("key", ["x.pos", GRIPPER_KEY])
def test_real_numbers_are_accepted_as_floats(kind, key):
    pose, gripper = parse_action(action(**{key: REAL[kind]}))
    value = pose[0] if key == "x.pos" else gripper
    assert value == pytest.approx(np.asarray(REAL[kind], dtype=float).item())
    assert type(gripper) is float and pose.dtype == np.float64


NOT_REAL = {
    "huge int": (10**400, "int"),
    "numeric string": ("1_0", "str"),
    "float string": ("0.3", "str"),
    "bytes": (b"0.3", "bytes"),
    "numpy string": (np.str_("0.3"), "str_"),
    "complex": (0.3 + 0j, "complex"),
    "numpy complex": (np.complex128(0.3), "complex128"),
    "bool": (True, "bool"),
    "numpy bool": (np.bool_(True), "bool"),
    "None": (None, "NoneType"),
    "list": ([0.3], "list"),
    "fraction": (Fraction(3, 10), "Fraction"),
    "2-element array": (np.array([0.3, 0.4]), "ndarray"),
    "string array": (np.array("0.3"), "ndarray"),
    "bool tensor": (torch.tensor(True), "Tensor"),
    "complex tensor": (torch.tensor(0.3 + 0j), "Tensor"),
    "2-element tensor": (torch.tensor([0.3, 0.4]), "Tensor"),
}


@pytest.mark.parametrize("kind", list(NOT_REAL))
@pytest.mark.parametrize("key", ["ry.pos", GRIPPER_KEY, "elbow.pos", "x.vel"])
def test_anything_but_a_real_number_is_a_value_error_naming_key_and_type(kind, key):
    """Pose keys, the gripper and the extra *.pos / *.vel keys lerobot-rollout sends follow one rule."""
    value, type_name = NOT_REAL[kind]
    with pytest.raises(ValueError, match=rf"action\[{key!r}\].*\b{type_name}\b"):
        parse_action(action(**{key: value}))


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf"), np.float32("nan"), 1e400])
@pytest.mark.parametrize("key", ["z.pos", GRIPPER_KEY, "elbow.pos"])
def test_non_finite_values_are_refused(value, key):
    with pytest.raises(ValueError, match=rf"action\[{key!r}\] is (nan|inf|-inf); it must be finite"):
        parse_action(action(**{key: value}))


def test_extra_observation_keys_are_validated_then_ignored():
    pose, gripper = parse_action(action(**{"elbow.pos": 1.0, "x.vel": np.float32(0.0)}))
    np.testing.assert_array_equal(pose, HOME)
    assert gripper == 0.5


@pytest.mark.parametrize(
    "bad, message",
    [
        ({"torque": 1.0}, r"unknown action keys \['torque'\]"),
        ({3: 1.0}, r"unknown action keys \[3\]"),
        ({"rx.pos": 61.0, "ry.pos": 80.0}, r"rotation vector .* norm 101 rad; expected at most 100 rad"),
    ],
)
def test_unknown_keys_and_absurd_rotations_are_refused(bad, message):
    if "rx.pos" in bad:
        bad = {**bad, "rz.pos": 0.0}
    with pytest.raises(ValueError, match=message):
        parse_action({**action(), **bad})


def test_missing_pose_key_and_non_mapping():
    incomplete = action()
    del incomplete["rz.pos"]
    with pytest.raises(ValueError, match=r"missing \['rz.pos'\]"):
        parse_action(incomplete)
    assert parse_action(incomplete, require_pose=False) == (None, 0.5)
    with pytest.raises(ValueError, match="must be a dict .* got list"):
        parse_action(list(HOME))
