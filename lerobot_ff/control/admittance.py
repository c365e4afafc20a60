"""Cartesian admittance law with velocity and acceleration feedforward (6 DoF).

docs/DESIGN.md, "Control law" (the sign matters)::

    e      = x_d - x               (rotation: rotation vector of R_d R^T)
    e_dot  = xd_d - xd
    xdd_cmd = xdd_d + Lambda^-1 (D e_dot + K e + F_ext)

``F_ext`` is the wrench the environment applies to the tool (base frame), so a constant push
displaces the tool by ``K^-1 F_ext`` in the push's direction. ``xdd_cmd`` is integrated to the
commanded twist (speedL) and pose (servoL); the integrator starts from the measured twist and
continues from the last command the safety layer let through (:meth:`AdmittanceController.sync`).
"""

from __future__ import annotations

import numpy as np

# so3's plain-float kernels: no validation or array per call at 500 Hz.
from lerobot_ff.trajectory.so3 import compose_rotvec_floats, rotvec_difference_floats


def gain_matrix(value, name: str) -> np.ndarray:
    """A (6, 6) gain from a scalar, a (2,) [translation, rotation] pair, a (6,) diagonal or a (6, 6) matrix."""
    array = np.asarray(value, dtype=float)
    if array.shape == ():
        matrix = np.eye(6) * float(array)
    elif array.shape == (2,):
        matrix = np.diag(np.repeat(array, 3))
    elif array.shape == (6,):
        matrix = np.diag(array)
    elif array.shape == (6, 6):
        matrix = array.copy()
    else:
        raise ValueError(f"{name} must be a scalar, (2,), (6,) or (6, 6), got shape {array.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ValueError(f"{name} contains non-finite values")
    if not np.allclose(matrix, matrix.T, rtol=1e-9, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    return matrix


def _spd_sqrt(matrix: np.ndarray, name: str, allow_zero: bool = False) -> np.ndarray:
    """Symmetric square root of a symmetric positive (semi-)definite matrix."""
    eigenvalues, vectors = np.linalg.eigh(matrix)
    if eigenvalues.min() < (-1e-12 if allow_zero else 1e-12) * max(1.0, eigenvalues.max()):
        kind = "positive semi-definite" if allow_zero else "positive definite"
        raise ValueError(f"{name} must be {kind}, its eigenvalues are {eigenvalues}")
    return (vectors * np.sqrt(np.clip(eigenvalues, 0.0, None))) @ vectors.T


def critical_damping(stiffness: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Damping (6, 6) that makes ``M xdd + D xd + K x = 0`` critically damped in every mode.

    ``D = 2 M^1/2 (M^-1/2 K M^-1/2)^1/2 M^1/2``; for diagonal (or commuting) K and M this is
    ``2 sqrt(K M)`` element-wise. Units: N s/m (translation), N m s/rad (rotation).
    """
    mass_sqrt = _spd_sqrt(mass, "mass")
    mass_isqrt = np.linalg.inv(mass_sqrt)
    inner = _spd_sqrt(mass_isqrt @ stiffness @ mass_isqrt, "stiffness", allow_zero=True)
    damping = 2.0 * mass_sqrt @ inner @ mass_sqrt
    return 0.5 * (damping + damping.T)


def pose_error(x_d: np.ndarray, x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out = [p_d - p; rotvec(R_d R^T)]`` (m, rad) for poses (6,)."""
    d, m = x_d.tolist(), x.tolist()
    ex, ey, ez = rotvec_difference_floats(d[3:], m[3:])
    out[...] = (d[0] - m[0], d[1] - m[1], d[2] - m[2], ex, ey, ez)
    return out


def integrate_pose(pose: np.ndarray, twist: np.ndarray, dt: float, out: np.ndarray) -> np.ndarray:
    """Pose after moving with base-frame twist (6,) for dt s: ``p + v dt``, ``R <- exp(w dt) R``."""
    x, y, z, rx, ry, rz = pose.tolist()
    vx, vy, vz, wx, wy, wz = twist.tolist()
    qx, qy, qz = compose_rotvec_floats((wx * dt, wy * dt, wz * dt), (rx, ry, rz))
    out[...] = (x + vx * dt, y + vy * dt, z + vz * dt, qx, qy, qz)
    return out


class AdmittanceController:
    """The admittance law and its integrator.

    Args:
        stiffness: K, N/m and N m/rad; scalar, (2,) [translation, rotation], (6,) diagonal or (6, 6).
        mass: Lambda, the virtual inertia, kg and kg m^2; same forms.
        damping: D, N s/m and N m s/rad; None = critical damping from K and Lambda.
        acceleration_feedforward: add the reference acceleration ``xdd_d`` (True) or not.
    """

    def __init__(self, stiffness, mass, damping=None, acceleration_feedforward: bool = True):
        self.stiffness = gain_matrix(stiffness, "stiffness")
        self.mass = gain_matrix(mass, "mass")
        _spd_sqrt(self.mass, "mass")
        _spd_sqrt(self.stiffness, "stiffness", allow_zero=True)
        self.damping = (
            critical_damping(self.stiffness, self.mass)
            if damping is None
            else gain_matrix(damping, "damping")
        )
        _spd_sqrt(self.damping, "damping", allow_zero=True)
        self.acceleration_feedforward = bool(acceleration_feedforward)
        mass_inv = np.linalg.inv(self.mass)
        # [Lambda^-1 K, Lambda^-1 D, Lambda^-1] once, so a tick is one (6, 18) product.
        self._gains = np.hstack([mass_inv @ self.stiffness, mass_inv @ self.damping, mass_inv])
        self._stacked = np.zeros(18)  # [e; e_dot; F_ext]
        # Views made once: slicing costs as much as the copy into it at 500 Hz.
        self._stacked_error, self._stacked_rate, self._stacked_wrench = np.split(self._stacked, 3)
        self.twist = np.zeros(6)  # commanded twist, m/s and rad/s (integrator state)
        self.pose = np.zeros(6)  # commanded pose, m and rad (integrator state)
        self.acceleration = np.zeros(6)  # last xdd_cmd, m/s^2 and rad/s^2
        self._tmp = np.zeros(6)

    def reset(self, pose: np.ndarray, twist: np.ndarray | None = None) -> None:
        """Start the integrator at the measured pose (6,) and twist (6,) (default at rest)."""
        self.pose[:] = pose
        self.twist[:] = 0.0 if twist is None else twist
        self.acceleration[:] = 0.0

    def compute_acceleration(
        self,
        error: np.ndarray,
        xd_d: np.ndarray,
        xdd_d: np.ndarray,
        xd: np.ndarray,
        wrench: np.ndarray,
    ) -> np.ndarray:
        """``xdd_cmd = xdd_d + Lambda^-1 (D (xd_d - xd) + K error + F_ext)`` (error from :func:`pose_error`)."""
        self._stacked_error[...] = error
        np.subtract(xd_d, xd, self._stacked_rate)
        self._stacked_wrench[...] = wrench
        acc = self.acceleration
        self._gains.dot(self._stacked, acc)  # ndarray.dot(b, out): cheaper than np.dot here
        if self.acceleration_feedforward:
            np.add(acc, xdd_d, acc)
        return acc

    def integrate(self, dt: float) -> np.ndarray:
        """twist += xdd_cmd dt (s); returns the twist state buffer (the raw command before limits)."""
        np.multiply(self.acceleration, dt, self._tmp)
        np.add(self.twist, self._tmp, self.twist)
        return self.twist

    def commit(self, twist: np.ndarray, dt: float, base_pose: np.ndarray | None = None) -> np.ndarray:
        """Adopt the twist actually sent (after the safety layer) and advance the commanded pose.

        The pose moves for dt s from ``base_pose`` (speedL: the measured pose) or, when None,
        from the previous commanded pose (servoL: the integrated virtual pose). Returns the pose
        state buffer.
        """
        self.twist[...] = twist
        integrate_pose(self.pose if base_pose is None else base_pose, self.twist, dt, self.pose)
        return self.pose
