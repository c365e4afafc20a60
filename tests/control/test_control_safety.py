"""SafetyLayer: whatever the controller asks for, what leaves the layer is within the limits."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_ff.control import Limit, SafetyLayer, SafetyLimits

LIMITS = SafetyLimits(
    workspace_min_m=(-0.5, -0.5, 0.0),
    workspace_max_m=(0.5, 0.5, 0.8),
    max_linear_speed_mps=0.4,
    max_angular_speed_radps=1.0,
    max_linear_accel_mps2=4.0,
    max_angular_accel_radps2=10.0,
    max_step_m=0.0006,  # 0.3 m/s at 2 ms: tighter than the speed limit
    max_step_rad=0.006,
)
DT = 0.002
EPS = 1e-9

wild = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.floats(min_value=-1.0, max_value=1.0),
)
twists = st.lists(wild, min_size=6, max_size=6).map(np.array)
positions = st.lists(st.floats(min_value=-0.7, max_value=1.0), min_size=3, max_size=3).map(np.array)


def norm(v):
    return float(np.linalg.norm(v))


@settings(max_examples=300, deadline=None)
@given(st.lists(twists, min_size=1, max_size=40), positions)
def test_commands_never_exceed_limits(targets, start):
    """Arbitrary (NaN, inf, huge) controller outputs: every command is finite and within the
    speed, step and acceleration limits, and a robot that follows it never leaves the box."""
    safety = SafetyLayer(LIMITS)
    previous = np.zeros(6)
    position = np.clip(start, LIMITS.workspace_min_m, LIMITS.workspace_max_m)
    for target in targets:
        safety.begin()
        command = safety.limit(target, previous, position, DT, rest=False).copy()
        assert np.all(np.isfinite(command))
        assert norm(command[:3]) <= min(LIMITS.max_linear_speed_mps, LIMITS.max_step_m / DT) + EPS
        assert norm(command[3:]) <= min(LIMITS.max_angular_speed_radps, LIMITS.max_step_rad / DT) + EPS
        if not safety.flags & Limit.WORKSPACE:
            assert norm(command[:3] - previous[:3]) <= LIMITS.max_linear_accel_mps2 * DT + EPS
        assert norm(command[3:] - previous[3:]) <= LIMITS.max_angular_accel_radps2 * DT + EPS
        if not np.all(np.isfinite(target)):
            assert safety.flags & Limit.NONFINITE
        position = position + command[:3] * DT
        assert np.all(position >= np.array(LIMITS.workspace_min_m) - 1e-9)
        assert np.all(position <= np.array(LIMITS.workspace_max_m) + 1e-9)
        previous = command


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(twists, positions), min_size=1, max_size=20))
def test_skipping_the_workspace_pass_changes_nothing(ticks):
    """The per-axis workspace pass is skipped when the fastest axis is within the bound of the
    nearest wall; running it on every tick gives the same commands and flags, bit for bit."""
    skipping, always = SafetyLayer(LIMITS), SafetyLayer(LIMITS)
    always._free_speeds = lambda p, dt: (-1.0, -1.0)  # every speed exceeds -1: never skip
    previous = np.zeros(6)
    for target, position in ticks:
        outputs = []
        for safety in (skipping, always):
            safety.begin()
            outputs.append(safety.limit(target, previous, position, DT, rest=False).copy())
        np.testing.assert_array_equal(outputs[0], outputs[1])
        assert skipping.flags == always.flags
        previous = outputs[0]
    assert skipping.counts == always.counts


def test_braking_curve_stops_at_the_wall():
    """Driving at the wall at full speed: the layer decelerates in time and stops on it."""
    safety = SafetyLayer(LIMITS)
    position, previous = np.array([0.3, 0.0, 0.4]), np.zeros(6)
    target = np.array([1.0, 0, 0, 0, 0, 0])
    for _ in range(2000):
        safety.begin()
        previous = safety.limit(target, previous, position, DT, rest=False).copy()
        position = position + previous[:3] * DT
        assert position[0] <= 0.5 + 1e-12
    assert position[0] == pytest.approx(0.5, abs=2e-3)
    assert previous[0] == pytest.approx(0.0, abs=0.01)


def test_outside_the_box_only_inward_motion():
    safety = SafetyLayer(LIMITS)
    position = np.array([0.6, 0.0, -0.1])  # beyond +x and below z
    safety.begin()
    command = safety.limit(
        np.array([0.1, 0.0, -0.1, 0, 0, 0]), np.array([0.1, 0, -0.1, 0, 0, 0]), position, DT, False
    )
    assert command[0] <= 0 and command[2] >= 0
    assert safety.flags & Limit.WORKSPACE
    safety.begin()
    inward = safety.limit(np.array([-0.1, 0.0, 0.1, 0, 0, 0]), np.zeros(6), position, DT, False)
    assert inward[0] < 0 and inward[2] > 0


def test_rest_decelerates_within_the_acceleration_limit():
    safety = SafetyLayer(LIMITS)
    previous = np.array([0.3, 0, 0, 0, 0, 0.5])
    speeds = []
    for _ in range(200):
        safety.begin()
        previous = safety.limit(np.full(6, np.nan), previous, np.zeros(3) + 0.1, DT, rest=True).copy()
        speeds.append(previous[0])
    assert speeds[0] == pytest.approx(0.3 - LIMITS.max_linear_accel_mps2 * DT)
    assert speeds[-1] == 0.0
    assert np.all(np.diff(speeds) <= 0)


def test_stale_reference_flags():
    safety = SafetyLayer(SafetyLimits(stale_timeout_s=0.5))
    safety.begin()
    assert safety.is_stale(10.0, None)
    assert safety.flags & Limit.STALE
    safety.begin()
    assert not safety.is_stale(10.4, 10.0)
    assert safety.is_stale(10.6, 10.0)
    assert safety.counts["STALE"] == 2
    assert not SafetyLayer(SafetyLimits(stale_timeout_s=None)).is_stale(100.0, None)


def test_force_threshold_latches_with_reason():
    safety = SafetyLayer(SafetyLimits(force_threshold_n=50.0, torque_threshold_nm=5.0))
    safety.begin()
    assert not safety.check_force(np.array([30.0, 30.0, 0, 1, 1, 1]))  # 42 N
    assert safety.check_force(np.array([40.0, 40.0, 0, 0, 0, 0]))  # 57 N
    assert "56.6 N exceeds force_threshold_n = 50.0 N" in safety.stop_reason
    assert safety.flags & Limit.FORCE
    safety.begin()
    safety.check_force(np.zeros(6))
    assert safety.stop_reason is not None  # latched until reset
    safety.reset()
    assert safety.stop_reason is None
    assert safety.check_force(np.array([0, 0, 0, 6.0, 0, 0]))
    assert "torque" in safety.stop_reason


def test_reference_error_clipping_is_off_by_default_and_clips_when_on():
    error = np.array([0.2, 0.0, 0.0, 0.0, 0.5, 0.0])
    off = SafetyLayer(SafetyLimits())
    off.begin()
    clipped = error.copy()
    off.clip_reference_error(clipped)
    np.testing.assert_array_equal(clipped, error)
    on = SafetyLayer(SafetyLimits(reference_error_m=0.01, reference_error_rad=0.1))
    on.begin()
    on.clip_reference_error(clipped)
    assert norm(clipped[:3]) == pytest.approx(0.01) and norm(clipped[3:]) == pytest.approx(0.1)
    assert on.flags & Limit.REFERENCE_ERROR


def test_nonfinite_inputs_are_flagged():
    safety = SafetyLayer()
    safety.begin()
    assert safety.check_inputs(np.zeros(6), np.ones(6))
    assert not safety.check_inputs(np.zeros(6), np.array([0, 0, math.inf, 0, 0, 0]))
    assert safety.flags == Limit.NONFINITE


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"workspace_min_m": (0, 0, 1), "workspace_max_m": (1, 1, 0)}, "min < max"),
        ({"max_linear_speed_mps": 0.0}, "max_linear_speed_mps"),
        ({"max_step_m": math.nan}, "max_step_m"),
        ({"stale_timeout_s": -1.0}, "stale_timeout_s"),
    ],
)
def test_bad_limits_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SafetyLimits(**kwargs)
