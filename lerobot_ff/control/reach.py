"""Can the arm follow the commands everywhere in the workspace box?

The safety layer brakes towards each wall of the box so that a robot that *follows* the commanded
twist stops inside it. An arm follows a Cartesian twist only where its inverse kinematics has a
solution and the joint speeds that twist needs stay within the joints' limits: near the edge of the
reach (elbow nearly straight) the TCP Jacobian is nearly singular, the joints saturate, and the arm
leaves the commanded path, out of the box too. :func:`check_box` samples the box and names where
that happens, for the robot to refuse or warn about at connect.

Pure numpy: a backend answers :data:`Solver` (its own inverse kinematics, and the Jacobian where it
has one).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

Solver = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray | None] | None"]
"""pose (6,) base frame (m, rotation vector rad) -> (joint positions (6,) rad, TCP Jacobian (6, 6)
with rows [v m/s; w rad/s] per joint rate, or None where the backend has none), or None where the
pose has no inverse-kinematics solution."""


def box_points(low, high, per_axis: int = 3) -> np.ndarray:
    """(per_axis**3, 3) m: a grid over the box from ``low`` to ``high`` (corners included)."""
    if per_axis < 2:
        raise ValueError(f"per_axis must be at least 2 (the corners), got {per_axis}")
    axes = [np.linspace(lo, hi, per_axis) for lo, hi in zip(low, high, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def joint_speed_demand(
    jacobian: np.ndarray, linear_speed_mps: float, angular_speed_radps: float
) -> np.ndarray:
    """(6,) rad/s: the fastest each joint must turn for any twist within both speed limits,
    ``|v| <= linear_speed_mps`` and ``|w| <= angular_speed_radps``. Joint rates are ``J^-1 [v; w]``;
    the largest of row i is ``linear * |J^-1[i, :3]| + angular * |J^-1[i, 3:]|``. inf where
    ``jacobian`` is singular."""
    try:
        inverse = np.linalg.inv(np.asarray(jacobian, dtype=float))
    except np.linalg.LinAlgError:
        return np.full(6, np.inf)
    return linear_speed_mps * np.linalg.norm(inverse[:, :3], axis=1) + angular_speed_radps * np.linalg.norm(
        inverse[:, 3:], axis=1
    )


@dataclass
class ReachReport:
    """What :func:`check_box` found: positions (m) with no IK solution, and positions where a joint
    would have to exceed its speed limit (joint index, rad/s needed)."""

    checked: int
    unreachable: list[np.ndarray] = field(default_factory=list)
    too_fast: list[tuple[np.ndarray, int, float]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.unreachable and not self.too_fast

    def describe(self) -> str:
        """One line naming the worst cases (m, rad/s)."""
        parts = []
        if self.unreachable:
            listed = ", ".join(_fmt(p) for p in self.unreachable[:4])
            more = f" and {len(self.unreachable) - 4} more" if len(self.unreachable) > 4 else ""
            parts.append(f"{len(self.unreachable)} of {self.checked} points out of reach ({listed}{more})")
        if self.too_fast:
            position, joint, speed = max(self.too_fast, key=lambda case: case[2])
            parts.append(
                f"{len(self.too_fast)} points where a joint would exceed its speed limit at the linear "
                f"speed limit (worst: joint {joint} needs {speed:.2f} rad/s at {_fmt(position)})"
            )
        return "; ".join(parts) if parts else f"all {self.checked} points reachable and followable"


def check_box(
    solve: Solver,
    low,
    high,
    rotvec,
    linear_speed_mps: float,
    joint_speed_limit_radps: float | None,
    per_axis: int = 3,
) -> ReachReport:
    """Sample the box (``per_axis`` points per axis) with the tool at ``rotvec`` (rad): each point
    must have an IK solution and, where ``solve`` gives a Jacobian and ``joint_speed_limit_radps``
    is set, need no joint faster than that to translate at ``linear_speed_mps`` in any direction
    (what braking at the walls relies on; a rotation at the same time asks more of the joints)."""
    points = box_points(low, high, per_axis)
    report = ReachReport(checked=len(points))
    rotvec = np.asarray(rotvec, dtype=float)
    for position in points:
        solution = solve(np.concatenate([position, rotvec]))
        if solution is None:
            report.unreachable.append(position)
            continue
        _, jacobian = solution
        if jacobian is None or joint_speed_limit_radps is None:
            continue
        demand = joint_speed_demand(jacobian, linear_speed_mps, 0.0)
        joint = int(np.argmax(demand))
        if demand[joint] > joint_speed_limit_radps:
            report.too_fast.append((position, joint, float(demand[joint])))
    return report


def _fmt(position: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in position) + ") m"
