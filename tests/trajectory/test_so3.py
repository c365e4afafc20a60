"""SO(3) helpers against scipy's Rotation and numerical differentiation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from lerobot_ff.trajectory import (
    angular_velocity,
    closest_rotvec,
    compose_rotvec,
    rotvec_acc_to_angular_acceleration,
    rotvec_difference,
    rotvec_rate_to_angular_velocity,
    unwrap_rotvec,
)
from lerobot_ff.trajectory.so3 import rotation_matrix

vec3 = arrays(np.float64, 3, elements=st.floats(-4.0, 4.0))
small_vec3 = arrays(np.float64, 3, elements=st.floats(-1.0, 1.0))
SETTINGS = settings(max_examples=60, deadline=None)


def same_rotation(a, b, atol=1e-9):
    relative = Rotation.from_rotvec(np.atleast_2d(a)) * Rotation.from_rotvec(np.atleast_2d(b)).inv()
    return np.all(relative.magnitude() < atol)


@SETTINGS
@given(rotvec=vec3, reference=arrays(np.float64, 3, elements=st.floats(-12.0, 12.0)))
def test_closest_rotvec_is_the_same_rotation_and_the_nearest_equivalent(rotvec, reference):
    out = closest_rotvec(rotvec, reference)
    assert same_rotation(out, rotvec)
    angle = np.linalg.norm(rotvec)
    if angle > 1e-6:
        axis = rotvec / angle
        candidates = [axis * (angle + 2 * np.pi * k) for k in range(-4, 5)]
        best = min(np.linalg.norm(c - reference) for c in candidates)
        assert np.linalg.norm(out - reference) <= best + 1e-9


def test_unwrap_rotvec_follows_a_rotation_through_pi_and_beyond():
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    angles = np.linspace(0.2, 3.5 * np.pi, 400)
    wrapped = Rotation.from_rotvec(angles[:, None] * axis).as_rotvec()  # jumps at pi, 3 pi
    assert np.max(np.linalg.norm(np.diff(wrapped, axis=0), axis=1)) > 1.0
    unwrapped = unwrap_rotvec(wrapped)
    np.testing.assert_allclose(unwrapped, angles[:, None] * axis, atol=1e-9)
    assert same_rotation(unwrapped, wrapped)


@SETTINGS
@given(
    start=arrays(np.float64, 3, elements=st.floats(-1.5, 1.5)),
    steps=arrays(np.float64, (30, 3), elements=st.floats(-0.05, 0.05)),
)
def test_unwrap_rotvec_keeps_rotations_and_takes_small_steps(start, steps):
    # Paths cross pi but stay away from |r| = 2 pi, where rotation vectors are singular (any axis
    # at angle 2 pi is the identity) and no unwrapping can keep the steps small.
    rotations = Rotation.from_rotvec(start)
    sequence = [rotations]
    for step in steps:
        sequence.append(Rotation.from_rotvec(step) * sequence[-1])
    wrapped = Rotation.concatenate(sequence).as_rotvec()
    unwrapped = unwrap_rotvec(wrapped)
    assert same_rotation(unwrapped, wrapped, atol=1e-8)
    np.testing.assert_array_equal(unwrapped[0], wrapped[0])
    # Relative rotations are small, so consecutive unwrapped vectors never jump by ~2 pi.
    assert np.max(np.linalg.norm(np.diff(unwrapped, axis=0), axis=1)) < 1.0


@SETTINGS
@given(a=vec3, b=vec3)
def test_rotvec_difference_and_compose_match_scipy_single_and_batch(a, b):
    expected = (Rotation.from_rotvec(a) * Rotation.from_rotvec(b).inv()).as_rotvec()
    np.testing.assert_allclose(rotvec_difference(a, b), expected, atol=1e-10)
    batch = rotvec_difference(np.stack([a, b]), b)
    np.testing.assert_allclose(batch[0], expected, atol=1e-10)
    np.testing.assert_allclose(batch[1], 0.0, atol=1e-10)
    composed = (Rotation.from_rotvec(a) * Rotation.from_rotvec(b)).as_rotvec()
    np.testing.assert_allclose(compose_rotvec(a, b), composed, atol=1e-10)
    np.testing.assert_allclose(compose_rotvec(a[None], b[None])[0], composed, atol=1e-10)


def test_orientation_error_convention_is_base_frame():
    rotvec = np.array([0.0, np.pi - 0.05, 0.0])
    small = np.array([0.0, 0.0, 0.02])  # desired = small base-frame turn about z after the current
    desired = (Rotation.from_rotvec(small) * Rotation.from_rotvec(rotvec)).as_rotvec()
    np.testing.assert_allclose(rotvec_difference(desired, rotvec), small, atol=1e-12)


@SETTINGS
@given(start=vec3, omega=arrays(np.float64, 3, elements=st.floats(-3.0, 3.0)), dt=st.floats(1e-3, 0.2))
def test_angular_velocity_of_a_constant_rate_rotation(start, omega, dt):
    nxt = (Rotation.from_rotvec(omega * dt) * Rotation.from_rotvec(start)).as_rotvec()
    np.testing.assert_allclose(angular_velocity(start, nxt, dt), omega, atol=1e-8)
    batch = angular_velocity(np.stack([start, start]), np.stack([nxt, nxt]), np.array([dt, dt]))
    np.testing.assert_allclose(batch, [omega, omega], atol=1e-8)


def rotation_curve(r0, v, a):
    return lambda t: r0 + v * t + 0.5 * a * t * t


@SETTINGS
@given(
    r0=vec3,
    v=small_vec3,
    a=small_vec3,
    scale=st.sampled_from([1.0, 1e-3, 1e-7]),  # exact formulas and their small-angle series
)
def test_rotvec_rates_map_to_true_angular_velocity_and_acceleration(r0, v, a, scale):
    r0 = r0 * scale
    curve = rotation_curve(r0, v, a)
    eps = 1e-5

    def omega_numeric(t):
        return rotvec_difference(curve(t + eps), curve(t - eps)) / (2 * eps)

    omega = rotvec_rate_to_angular_velocity(r0, v)
    np.testing.assert_allclose(omega, omega_numeric(0.0), atol=1e-7)
    omega_of_t = lambda t: rotvec_rate_to_angular_velocity(curve(t), v + a * t)  # noqa: E731
    alpha_numeric = (omega_of_t(eps) - omega_of_t(-eps)) / (2 * eps)
    alpha = rotvec_acc_to_angular_acceleration(r0, v, a)
    np.testing.assert_allclose(alpha, alpha_numeric, atol=1e-6)
    # The vectorised path agrees with the single-vector path.
    np.testing.assert_allclose(rotvec_rate_to_angular_velocity(r0[None], v[None])[0], omega, atol=1e-12)
    np.testing.assert_allclose(
        rotvec_acc_to_angular_acceleration(r0[None], v[None], a[None])[0], alpha, atol=1e-12
    )


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: rotvec_difference(np.zeros(2), np.zeros(3)), "shape"),
        (lambda: rotvec_difference(np.array([np.nan, 0, 0]), np.zeros(3)), "non-finite"),
        (lambda: rotvec_difference(np.zeros((4, 3)), np.full((4, 3), np.inf)), "non-finite"),
        (lambda: closest_rotvec(np.zeros((2, 3)), np.zeros(3)), "shape"),
        (lambda: unwrap_rotvec(np.zeros(3)), r"\(N, 3\)"),
        (lambda: angular_velocity(np.zeros(3), np.zeros(3), 0.0), "dt must be positive"),
        (lambda: rotvec_rate_to_angular_velocity(np.zeros(3), np.zeros(4)), "shape"),
    ],
)
def test_bad_input_is_rejected_with_a_clear_message(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_rotvec_unwrapper_keeps_a_stream_through_pi_continuous():
    from scipy.spatial.transform import Rotation

    from lerobot_ff.trajectory import RotvecUnwrapper

    # Tool pointing down (a half turn about x), tilting about the base x axis: the raw rotation
    # vectors flip sign as the angle crosses pi.
    angles = np.linspace(-0.6, 0.6, 121)
    raw = (
        Rotation.from_rotvec(np.outer(angles, [1.0, 0.0, 0.0])) * Rotation.from_rotvec([np.pi, 0.0, 0.0])
    ).as_rotvec()
    assert np.max(np.linalg.norm(np.diff(raw, axis=0), axis=1)) > 3.0  # the raw stream jumps
    unwrap = RotvecUnwrapper()
    out = np.array([unwrap(r) for r in raw])
    assert np.max(np.linalg.norm(np.diff(out, axis=0), axis=1)) < 0.05
    np.testing.assert_allclose(
        Rotation.from_rotvec(out).as_matrix(), Rotation.from_rotvec(raw).as_matrix(), atol=1e-9
    )
    unwrap.reset()
    np.testing.assert_array_equal(unwrap(raw[-1]), raw[-1])


@pytest.mark.parametrize(
    "rotvec",
    [np.zeros(3), np.array([1e-10, 0.0, 0.0]), np.array([0.3, -1.2, 2.5]), np.array([0.0, 0.0, np.pi])],
)
def test_rotation_matrix_matches_scipy_and_fills_out(rotvec):
    expected = Rotation.from_rotvec(rotvec).as_matrix()
    np.testing.assert_allclose(rotation_matrix(rotvec), expected, atol=1e-12)
    out = np.zeros((3, 3))
    assert rotation_matrix(list(rotvec), out) is out
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_rotation_matrix_refuses_what_is_not_one_rotation_vector():
    with pytest.raises(ValueError, match="shape"):
        rotation_matrix(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        rotation_matrix([0.0, np.nan, 0.0])
