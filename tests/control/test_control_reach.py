"""The workspace reach check's math (lerobot_ff.control.reach) on Jacobians and solvers made here."""

import numpy as np
import pytest

from lerobot_ff.control.reach import box_points, check_box, joint_speed_demand


def test_box_points_span_the_box_corners_included():
    points = box_points((-1.0, 0.0, 0.5), (1.0, 2.0, 1.5), per_axis=3)
    assert points.shape == (27, 3)
    np.testing.assert_allclose(points.min(axis=0), [-1.0, 0.0, 0.5])
    np.testing.assert_allclose(points.max(axis=0), [1.0, 2.0, 1.5])
    assert [1.0, 2.0, 1.5] in points.tolist() and [0.0, 1.0, 1.0] in points.tolist()
    with pytest.raises(ValueError, match="per_axis"):
        box_points((0, 0, 0), (1, 1, 1), per_axis=1)


def test_joint_speed_demand_is_the_worst_twist_within_both_limits():
    jacobian = np.diag([0.5, 0.25, 1.0, 2.0, 1.0, 0.5])  # joint i moves axis i of [v; w]
    np.testing.assert_allclose(joint_speed_demand(jacobian, 0.5, 0.0), [1.0, 2.0, 0.5, 0, 0, 0])
    np.testing.assert_allclose(joint_speed_demand(jacobian, 0.5, 1.0), [1.0, 2.0, 0.5, 0.5, 1.0, 2.0])
    # coupled joints: the bound is attained by the twist along the joint's row of J^-1
    rng = np.random.default_rng(0)
    coupled = rng.normal(size=(6, 6))
    demand = joint_speed_demand(coupled, 0.3, 0.0)
    row = np.linalg.inv(coupled)[1, :3]
    twist = np.concatenate([0.3 * row / np.linalg.norm(row), np.zeros(3)])
    assert abs(np.linalg.solve(coupled, twist)[1]) == pytest.approx(demand[1])
    assert np.all(np.isinf(joint_speed_demand(np.zeros((6, 6)), 0.5, 1.0)))


def test_check_box_names_unreachable_and_unfollowable_points():
    def solve(pose):  # a made-up arm: out of reach beyond x = 0.8 m, slow joints beyond x = 0.5 m
        x = pose[0]
        if x > 0.8:
            return None
        return np.zeros(6), np.eye(6) * (1.0 if x < 0.5 else 0.1)

    report = check_box(solve, (0.0, 0.0, 0.0), (1.0, 0.2, 0.2), np.zeros(3), 0.5, np.pi)
    assert report.checked == 27 and not report.ok
    assert {tuple(p) for p in report.unreachable} == {
        (1.0, y, z) for y in (0, 0.1, 0.2) for z in (0, 0.1, 0.2)
    }
    assert {p[0] for p, _, _ in report.too_fast} == {0.5}  # 0.5 m/s over 0.1 m/rad = 5 rad/s > pi
    assert "9 of 27 points out of reach" in report.describe() and "needs 5.00 rad/s" in report.describe()
    inside = check_box(solve, (0.0, 0.0, 0.0), (0.4, 0.2, 0.2), np.zeros(3), 0.5, np.pi)
    assert inside.ok and "all 27 points" in inside.describe()
    no_jacobian = check_box(lambda pose: (np.zeros(6), None), (0, 0, 0), (1, 1, 1), np.zeros(3), 0.5, np.pi)
    assert no_jacobian.ok  # reachability only, where the backend has no Jacobian
