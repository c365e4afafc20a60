"""One pose validator (lerobot_ff.contracts.check_pose) for every place a pose enters."""

import numpy as np
import pytest
import torch

from lerobot_ff.contracts import POSE_KEYS, check_pose, pose_from_keys, real_number
from lerobot_ff.robots.ur_ff.actions import parse_action
from lerobot_ff.teleoperators.omy_l100.mapping import check_engage
from lerobot_ff.trajectory.reference import MODES, make_reference

POSE = [0.4, -0.1, 0.3, 0.0, 3.1, 0.2]


@pytest.mark.parametrize(
    "value",
    [POSE, tuple(POSE), np.array(POSE, np.float32), torch.tensor(POSE), [0, 0, 1, 0, 0, 0], np.arange(6)],
    ids=["list", "tuple", "float32 array", "tensor", "ints", "int array"],
)
def test_real_poses_become_new_float64_arrays(value):
    pose = check_pose(value)
    assert pose.dtype == np.float64 and pose.shape == (6,)
    np.testing.assert_allclose(pose, np.asarray(value, dtype=float), rtol=1e-6)
    pose[0] = 99.0
    assert np.asarray(value)[0] != 99.0  # a copy


BAD_POSES = {
    "strings": (["0.4"] * 6, r"pose\[0\] must be a real number, got str"),
    "string array": (np.array(["0.4"] * 6), r"pose must be 6 real numbers .* got ndarray"),
    "bool array": (np.ones(6, bool), r"pose must be 6 real numbers .* got ndarray"),
    "complex array": (np.ones(6, complex), r"pose must be 6 real numbers .* got ndarray"),
    "bools in a list": ([True, 0.0, 0.3, 0.0, 0.0, 0.0], r"pose\[0\] must be a real number, got bool"),
    "five numbers": (POSE[:5], r"pose must be 6 numbers .* got 5"),
    "matrix": (np.zeros((2, 6)), r"pose must have shape \(6,\)"),
    "nan": ([0.4, np.nan, 0.3, 0, 0, 0], r"pose\[1\] is nan; it must be finite"),
    "inf array": (np.array([0.4, 0.1, np.inf, 0, 0, 0]), r"pose must be finite"),
    "huge rotation": ([0, 0, 0, 1e3, 0, 0], r"rotation vector .* norm 1e\+03 rad"),
    "dict": (dict.fromkeys("abcdef", 0.0), r"pose must be 6 real numbers .* got dict"),
    "None": (None, r"pose must be 6 real numbers .* got NoneType"),
}


def _reference_update(mode):
    def update(pose):
        reference = make_reference(mode, period_s=1 / 30)
        reference.reset(POSE, 0.0)
        reference.update(0.1, pose)

    return update


ENTRY_POINTS = {
    **{f"{mode} reference": _reference_update(mode) for mode in MODES},
    "reference reset": lambda pose: make_reference("position", period_s=0.1).reset(pose, 0.0),
    "OMY engage check": lambda pose: check_engage(pose, np.array(POSE), 0.05, 0.2),
}


@pytest.mark.parametrize("case", list(BAD_POSES))
@pytest.mark.parametrize("entry", list(ENTRY_POINTS))
def test_every_entry_point_refuses_what_check_pose_refuses(entry, case):
    value, message = BAD_POSES[case]
    with pytest.raises(ValueError, match=message):  # a search: "mapped leader pose ..." matches "pose ..."
        ENTRY_POINTS[entry](value)


def test_action_dicts_share_the_scalar_rule():
    """parse_action and pose_from_keys (the OMY leader's feedback) read a pose from keys the same way."""
    action = dict(zip(POSE_KEYS, POSE, strict=True))
    np.testing.assert_array_equal(pose_from_keys(action, "feedback"), parse_action(action)[0])
    for bad, message in [
        ("0.4", "got str"),
        (True, "got bool"),
        (10**400, "of 401 digits"),
        (np.nan, "is nan"),
    ]:
        broken = {**action, "y.pos": bad}
        for parse in (lambda a: pose_from_keys(a, "action"), lambda a: parse_action(a)[0]):
            with pytest.raises(ValueError, match=rf"action\['y.pos'\] .*{message}"):
                parse(broken)


def test_real_number_names_the_value():
    assert real_number(np.float16(0.5), "x") == 0.5
    with pytest.raises(ValueError, match=r"gripper must be a real number, got str_ np.str_\('1'\)"):
        real_number(np.str_("1"), "gripper")
