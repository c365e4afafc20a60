"""SO(3) helpers for rotation vectors (axis * angle, rad), UR's orientation format.

Two sets of the same operations, on purpose:

- the array API (:func:`rotvec_difference`, :func:`compose_rotvec`, :func:`closest_rotvec`,
  ...) validates its input (shape ``(..., 3)``, finite) and works over leading axes with scipy's
  ``Rotation`` or vectorised numpy; use it everywhere by default (:func:`rotation_matrix`, the
  project's one Rodrigues, takes one vector);
- the ``*_floats`` kernels (:func:`rotvec_difference_floats`, :func:`compose_rotvec_floats`,
  :func:`closest_equivalent_floats`, :func:`angular_rates_floats`) take and return plain floats
  and validate nothing. They are the hot path: the control loop and the references call them at
  500 Hz, where numpy's per-call overhead on (3,) arrays costs more than the arithmetic. Use them
  only where the caller has validated the input already (``contracts.check_pose``). The array API
  sends single ``(3,)`` vectors through them too, so both sets give the same numbers.

Conventions: ``R(r) = exp([r]x)``; angular velocity and acceleration are in the base frame
(spatial), i.e. ``dR/dt = [w]x R``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

TWO_PI = 2.0 * math.pi
# Below this angle (rad) the Jacobian coefficients use their Taylor series (cancellation).
_SERIES_ANGLE = 0.1


def _as_rotvecs(value, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0 or array.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3) (rotation vectors in rad), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains non-finite values")
    return array


def _single(value, name: str) -> list[float] | None:
    """The three floats of a single ``(3,)`` vector (validated), or None for any other shape."""
    if isinstance(value, np.ndarray):
        if value.shape != (3,):
            return None
        floats = value.tolist()
    elif isinstance(value, list | tuple) and len(value) == 3 and not isinstance(value[0], list | tuple):
        floats = [float(v) for v in value]
    else:
        return None
    if not math.isfinite(floats[0] + floats[1] + floats[2]):
        raise ValueError(f"{name} contains non-finite values: {floats}")
    return floats


# --- plain-float kernels for single vectors ------------------------------------------------


def closest_equivalent_floats(rx: float, ry: float, rz: float, px: float, py: float, pz: float):
    """The equivalent of rotvec r (``r_hat * (|r| + 2 pi k)``) closest to p, as three floats."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        # Identity: its equivalents are 2 pi k u for any unit u; the closest lies along p.
        norm_p = math.sqrt(px * px + py * py + pz * pz)
        if norm_p < math.pi:
            return 0.0, 0.0, 0.0
        scale = TWO_PI * round(norm_p / TWO_PI) / norm_p
        return px * scale, py * scale, pz * scale
    ax, ay, az = rx / angle, ry / angle, rz / angle
    projection = ax * px + ay * py + az * pz
    s = angle + TWO_PI * round((projection - angle) / TWO_PI)
    return ax * s, ay * s, az * s


def _quat_from_rotvec(rx: float, ry: float, rz: float):
    """Unit quaternion (w, x, y, z) of a rotation vector."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    half = 0.5 * angle
    if angle < 1e-6:
        s = 0.5 - angle * angle / 48.0  # sin(a/2)/a
    else:
        s = math.sin(half) / angle
    return math.cos(half), rx * s, ry * s, rz * s


def _rotvec_from_quat(w: float, x: float, y: float, z: float):
    """Rotation vector (angle in [0, pi]) of a unit quaternion."""
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    sin_half = math.sqrt(x * x + y * y + z * z)
    angle = 2.0 * math.atan2(sin_half, w)
    if sin_half < 1e-12:
        scale = 2.0 / w  # angle / sin(angle/2) -> 2 as the angle -> 0
    else:
        scale = angle / sin_half
    return x * scale, y * scale, z * scale


def rotvec_difference_floats(a, b):
    """Rotation vector of R(a) R(b)^T for sequences of three floats (rad), as three floats; no validation (500 Hz hot path)."""
    aw, ax, ay, az = _quat_from_rotvec(a[0], a[1], a[2])
    bw, bx, by, bz = _quat_from_rotvec(b[0], b[1], b[2])
    # q_a * conj(q_b)
    w = aw * bw + ax * bx + ay * by + az * bz
    x = -aw * bx + ax * bw - ay * bz + az * by
    y = -aw * by + ax * bz + ay * bw - az * bx
    z = -aw * bz - ax * by + ay * bx + az * bw
    return _rotvec_from_quat(w, x, y, z)


def compose_rotvec_floats(a, b):
    """Rotation vector of R(a) R(b) for sequences of three floats (rad), as three floats; no validation (500 Hz hot path)."""
    aw, ax, ay, az = _quat_from_rotvec(a[0], a[1], a[2])
    bw, bx, by, bz = _quat_from_rotvec(b[0], b[1], b[2])
    w = aw * bw - ax * bx - ay * by - az * bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    return _rotvec_from_quat(w, x, y, z)


def _jacobian_coefficients(angle_sq: float):
    """(A, B, C, E) of the left Jacobian and its derivative for a rotation angle squared (rad^2).

    ``J_l = I + A [r]x + B [r]x^2``, ``dA/dt = C (r . r')``, ``dB/dt = E (r . r')``.
    """
    if angle_sq < _SERIES_ANGLE * _SERIES_ANGLE:
        x = angle_sq
        a = 0.5 - x / 24.0 + x * x / 720.0 - x * x * x / 40320.0
        b = 1.0 / 6.0 - x / 120.0 + x * x / 5040.0 - x * x * x / 362880.0
        c = -1.0 / 12.0 + x / 180.0 - x * x / 6720.0
        e = -1.0 / 60.0 + x / 1260.0 - x * x / 60480.0
        return a, b, c, e
    angle = math.sqrt(angle_sq)
    sin, one_minus_cos = math.sin(angle), 1.0 - math.cos(angle)
    a = one_minus_cos / angle_sq
    b = (angle - sin) / (angle_sq * angle)
    c = sin / (angle_sq * angle) - 2.0 * one_minus_cos / (angle_sq * angle_sq)
    e = one_minus_cos / (angle_sq * angle_sq) - 3.0 * (angle - sin) / (angle_sq * angle_sq * angle)
    return a, b, c, e


def _jacobian_coefficients_array(angle_sq: np.ndarray):
    """Vectorised :func:`_jacobian_coefficients`."""
    x = angle_sq
    small = x < _SERIES_ANGLE * _SERIES_ANGLE
    angle = np.sqrt(np.where(small, 1.0, x))
    xs = np.where(small, 1.0, x)
    sin, one_minus_cos = np.sin(angle), 1.0 - np.cos(angle)
    a = np.where(small, 0.5 - x / 24.0 + x * x / 720.0 - x**3 / 40320.0, one_minus_cos / xs)
    b = np.where(
        small, 1.0 / 6.0 - x / 120.0 + x * x / 5040.0 - x**3 / 362880.0, (angle - sin) / (xs * angle)
    )
    c = np.where(
        small,
        -1.0 / 12.0 + x / 180.0 - x * x / 6720.0,
        sin / (xs * angle) - 2.0 * one_minus_cos / (xs * xs),
    )
    e = np.where(
        small,
        -1.0 / 60.0 + x / 1260.0 - x * x / 60480.0,
        one_minus_cos / (xs * xs) - 3.0 * (angle - sin) / (xs * xs * angle),
    )
    return a, b, c, e


# --- public API ------------------------------------------------------------------------------


def rotation_matrix(rotvec, out: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrix (3, 3) of a rotation vector (3,) rad: Rodrigues' ``I + sin(a) K + (1 - cos a) K^2``
    with ``K = [r / a]x`` and ``a = |r|``, no scipy object per call; written into ``out`` (3, 3) when
    given. The one Rodrigues of the project (wrench frames, the leader's kinematics, the scripted
    operator's geometry)."""
    r = _single(rotvec, "rotvec")
    if r is None:
        raise ValueError(f"rotvec must have shape (3,) (rad), got {np.shape(rotvec)}")
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        matrix = np.eye(3)
    else:
        k = np.asarray(r, dtype=float) / angle
        K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        matrix = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    if out is None:
        return matrix
    out[...] = matrix
    return out


def closest_rotvec(rotvec, reference) -> np.ndarray:
    """The rotation vector equivalent to ``rotvec`` (same rotation) closest to ``reference`` (rad).

    Equivalents of ``r`` are ``r_hat * (|r| + 2 pi k)`` for integer k.
    """
    r, p = _single(rotvec, "rotvec"), _single(reference, "reference")
    if r is None or p is None:
        raise ValueError(
            f"rotvec and reference must both have shape (3,), got {np.shape(rotvec)} and {np.shape(reference)}"
        )
    return np.array(closest_equivalent_floats(*r, *p))


class RotvecUnwrapper:
    """Keeps a stream of rotation vectors continuous (rad): each output is the equivalent of its
    input closest to the previous output, so a tool pointing down (|r| near pi, where UR poses and
    quaternion conversions flip sign) reads as one smooth signal. The streaming form of
    :func:`unwrap_rotvec`; for observations and teleoperator actions that datasets record."""

    def __init__(self) -> None:
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        """The next input is passed through unchanged and starts a new stream."""
        self._previous = None

    def __call__(self, rotvec) -> np.ndarray:
        r = np.asarray(rotvec, dtype=float)
        if self._previous is not None:
            r = closest_rotvec(r, self._previous)
        elif r.shape != (3,):
            raise ValueError(f"rotvec must have shape (3,), got {r.shape}")
        self._previous = r.copy()
        return r


def unwrap_rotvec(rotvecs) -> np.ndarray:
    """Unwrap a rotation-vector trajectory ``(N, 3)`` (rad) for differences and fits.

    Sample 0 is kept; every later sample is replaced by its equivalent rotation vector closest to
    the previous *output* sample, so a rotation through pi no longer jumps. Each output sample
    represents the same rotation as its input. Near ``|r| = 2 pi k`` (k >= 1) the representation
    itself is singular (every axis at angle 2 pi is the identity), so a path that winds that far
    can still jump there.
    """
    r = _as_rotvecs(rotvecs, "rotvecs")
    if r.ndim != 2:
        raise ValueError(f"rotvecs must have shape (N, 3), got {r.shape}")
    out = np.empty_like(r)
    if len(r) == 0:
        return out
    values = r.tolist()
    px, py, pz = values[0]
    out_rows = [values[0]]
    for rx, ry, rz in values[1:]:
        px, py, pz = closest_equivalent_floats(rx, ry, rz, px, py, pz)
        out_rows.append((px, py, pz))
    out[:] = out_rows
    return out


def rotvec_difference(rotvec_a, rotvec_b) -> np.ndarray:
    """Rotation vector of ``R_a R_b^T`` (base frame, angle in [0, pi], rad), over leading axes.

    E.g. the orientation error ``e_R = rotvec_difference(rotvec_d, rotvec)``. Single ``(3,)``
    inputs take an allocation-light plain-float path (no scipy ``Rotation``).
    """
    a, b = _single(rotvec_a, "rotvec_a"), _single(rotvec_b, "rotvec_b")
    if a is not None and b is not None:
        return np.array(rotvec_difference_floats(a, b))
    a, b = _as_rotvecs(rotvec_a, "rotvec_a"), _as_rotvecs(rotvec_b, "rotvec_b")
    a, b = np.broadcast_arrays(a, b)
    shape = a.shape
    relative = Rotation.from_rotvec(a.reshape(-1, 3)) * Rotation.from_rotvec(b.reshape(-1, 3)).inv()
    return relative.as_rotvec().reshape(shape)


def compose_rotvec(rotvec_a, rotvec_b) -> np.ndarray:
    """Rotation vector of ``R_a R_b`` (rad, angle in [0, pi]), over leading axes."""
    a, b = _single(rotvec_a, "rotvec_a"), _single(rotvec_b, "rotvec_b")
    if a is not None and b is not None:
        return np.array(compose_rotvec_floats(a, b))
    a, b = _as_rotvecs(rotvec_a, "rotvec_a"), _as_rotvecs(rotvec_b, "rotvec_b")
    a, b = np.broadcast_arrays(a, b)
    shape = a.shape
    return (
        (Rotation.from_rotvec(a.reshape(-1, 3)) * Rotation.from_rotvec(b.reshape(-1, 3)))
        .as_rotvec()
        .reshape(shape)
    )


def angular_velocity(rotvec_prev, rotvec_next, dt) -> np.ndarray:
    """Base-frame angular velocity ``log(R_next R_prev^T) / dt`` (rad/s); ``dt`` in s, > 0."""
    dt = np.asarray(dt, dtype=float)
    if np.any(~(dt > 0)):
        raise ValueError(f"dt must be positive and finite (s), got {dt}")
    return rotvec_difference(rotvec_next, rotvec_prev) / (dt[..., None] if dt.ndim else dt)


def rotvec_rate_to_angular_velocity(rotvec, rotvec_rate) -> np.ndarray:
    """Base-frame angular velocity (rad/s) of a rotation-vector curve ``r(t)`` with rate ``r'``.

    ``w = J_l(r) r'`` with the SO(3) left Jacobian ``J_l = I + A [r]x + B [r]x^2``
    (``A = (1 - cos a)/a^2``, ``B = (a - sin a)/a^3``, ``a = |r|``). Exact.
    """
    r, rd = _single(rotvec, "rotvec"), _single(rotvec_rate, "rotvec_rate")
    if r is not None and rd is not None:
        return np.array(angular_rates_floats(r, rd)[0])
    r, rd = _as_rotvecs(rotvec, "rotvec"), _as_rotvecs(rotvec_rate, "rotvec_rate")
    a, b, _, _ = _jacobian_coefficients_array(np.sum(r * r, axis=-1))
    r_x_rd = np.cross(r, rd)
    return rd + a[..., None] * r_x_rd + b[..., None] * np.cross(r, r_x_rd)


def rotvec_acc_to_angular_acceleration(rotvec, rotvec_rate, rotvec_acc) -> np.ndarray:
    """Base-frame angular acceleration (rad/s^2) of a rotation-vector curve ``r(t)``.

    ``dw/dt = J_l(r) r'' + dJ_l/dt r'``, exactly:
    ``dJ_l/dt r' = (r . r') [C (r x r') + E r x (r x r')] + B r' x (r x r')`` with
    ``C = dA/da / a`` and ``E = dB/da / a``.
    """
    r, rd, rdd = (
        _single(rotvec, "rotvec"),
        _single(rotvec_rate, "rotvec_rate"),
        _single(rotvec_acc, "rotvec_acc"),
    )
    if r is not None and rd is not None and rdd is not None:
        return np.array(angular_rates_floats(r, rd, rdd)[1])
    r, rd = _as_rotvecs(rotvec, "rotvec"), _as_rotvecs(rotvec_rate, "rotvec_rate")
    rdd = _as_rotvecs(rotvec_acc, "rotvec_acc")
    a, b, c, e = _jacobian_coefficients_array(np.sum(r * r, axis=-1))
    r_dot_rd = np.sum(r * rd, axis=-1)
    r_x_rd = np.cross(r, rd)
    r_x_rdd = np.cross(r, rdd)
    return (
        rdd
        + a[..., None] * r_x_rdd
        + b[..., None] * np.cross(r, r_x_rdd)
        + (r_dot_rd * c)[..., None] * r_x_rd
        + (r_dot_rd * e)[..., None] * np.cross(r, r_x_rd)
        + b[..., None] * np.cross(rd, r_x_rd)
    )


def angular_rates_floats(r, rd, rdd=None):
    """Plain-float ``(J_l(r) r', J_l(r) r'' + dJ_l/dt r')`` for sequences of three floats.

    The acceleration is None when ``rdd`` is None. The cross products are written out: helper
    calls and generator expressions would cost more than the arithmetic at 500 Hz.
    """
    rx, ry, rz = r
    vx, vy, vz = rd
    a, b, c, e = _jacobian_coefficients(rx * rx + ry * ry + rz * rz)
    # u = r x r', w = r x (r x r')
    ux, uy, uz = ry * vz - rz * vy, rz * vx - rx * vz, rx * vy - ry * vx
    wx, wy, wz = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
    omega = (vx + a * ux + b * wx, vy + a * uy + b * wy, vz + a * uz + b * wz)
    if rdd is None:
        return omega, None
    qx, qy, qz = rdd
    r_dot_rd = rx * vx + ry * vy + rz * vz
    # f = r x r'', g = r x (r x r''), k = r' x (r x r')
    fx, fy, fz = ry * qz - rz * qy, rz * qx - rx * qz, rx * qy - ry * qx
    gx, gy, gz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
    kx, ky, kz = vy * uz - vz * uy, vz * ux - vx * uz, vx * uy - vy * ux
    cc, ee = r_dot_rd * c, r_dot_rd * e
    alpha = (
        qx + a * fx + b * gx + cc * ux + ee * wx + b * kx,
        qy + a * fy + b * gy + cc * uy + ee * wy + b * ky,
        qz + a * fz + b * gz + cc * uz + ee * wz + b * kz,
    )
    return omega, alpha
