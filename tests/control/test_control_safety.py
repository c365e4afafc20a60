"""SafetyLayer: whatever the controller asks for, what leaves the layer is within the limits."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lerobot_ff.control import Limit, SafetyLayer, SafetyLimits, audit_telemetry
from lerobot_ff.control.safety import RETURN_SPEED_MPS, RETURN_TIME_S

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


def follow_exactly(position, velocity, command, limits=LIMITS):
    """A robot whose velocity is the command for the whole tick: (position, velocity) after it."""
    return position + command[:3] * DT, command[:3]


def follow_speedl(position, velocity, command, limits=LIMITS):
    """speedL: the robot's velocity ramps towards the command at most at the acceleration limit and
    the robot moves with the mean velocity of the tick."""
    change = command[:3] - velocity
    budget = limits.max_linear_accel_mps2 * DT
    new = velocity + change * min(1.0, budget / max(norm(change), 1e-300))
    return position + 0.5 * (velocity + new) * DT, new


def follow_lagging(position, velocity, command, limits=LIMITS):
    """An arm whose velocity follows the command as a first-order lag of ``overshoot_time_s``: it runs
    on by that time its velocity after the command stops (the compliant arm's overshoot)."""
    new = velocity + (command[:3] - velocity) * (DT / limits.overshoot_time_s)
    return position + 0.5 * (velocity + new) * DT, new


FOLLOWERS = {"exact": follow_exactly, "speedL": follow_speedl, "lagging": follow_lagging}
RUNS_ON = {"lagging"}  # followers whose measured velocity the layer is given (speedL: the TCP's)
BOX_TOLERANCE_M = 1e-5
"""A robot that follows exactly can pass a wall by a few um (measured 2.7 um in 3,000 seeded runs):
the braking curves are exact for speedL's ramp, and following exactly differs by half a tick's
velocity change."""


def check_command(safety, target, previous, command, limits=LIMITS, dt=DT, rest=False):
    """Every limit on this tick, WORKSPACE-flagged or not."""
    assert np.all(np.isfinite(command))
    assert norm(command[:3]) <= min(limits.max_linear_speed_mps, limits.max_step_m / dt) + EPS
    assert norm(command[3:]) <= min(limits.max_angular_speed_radps, limits.max_step_rad / dt) + EPS
    assert norm(command[:3] - previous[:3]) <= limits.max_linear_accel_mps2 * dt + EPS
    assert norm(command[3:] - previous[3:]) <= limits.max_angular_accel_radps2 * dt + EPS
    if not rest and not np.all(np.isfinite(target)):
        assert safety.flags & Limit.NONFINITE


def check_not_outward(position, command, limits=LIMITS):
    """Beyond a wall the linear command never moves the robot further out on that axis."""
    beyond_high, beyond_low = (
        position > np.array(limits.workspace_max_m),
        position < np.array(limits.workspace_min_m),
    )
    assert np.all(command[:3][beyond_high] <= EPS) and np.all(command[:3][beyond_low] >= -EPS), (
        position,
        command,
    )


def check_in_box(position, limits=LIMITS, tolerance=BOX_TOLERANCE_M):
    assert np.all(position >= np.array(limits.workspace_min_m) - tolerance), position
    assert np.all(position <= np.array(limits.workspace_max_m) + tolerance), position


# Start positions near walls and corners as often as anywhere: per axis a fraction of the box,
# uniform or within 4 % of either wall.
box_fractions = st.one_of(st.floats(0.0, 1.0), st.floats(0.0, 0.04), st.floats(0.96, 1.0))
box_positions = st.lists(box_fractions, min_size=3, max_size=3).map(
    lambda f: (
        np.array(LIMITS.workspace_min_m)
        + np.array(f) * (np.array(LIMITS.workspace_max_m) - np.array(LIMITS.workspace_min_m))
    )
)
# Full-speed commands in any direction: after an approach they turn the motion along, away from and
# into walls and corners (the approach ends on the braking curve when a wall is close).
directions = st.tuples(st.floats(0.0, 2 * math.pi), st.floats(0.0, math.pi)).map(
    lambda a: np.array([math.cos(a[0]) * math.sin(a[1]), math.sin(a[0]) * math.sin(a[1]), math.cos(a[1])])
)
turning = st.tuples(directions, st.floats(0.0, 2.0)).map(
    lambda d: np.concatenate([d[0] * d[1] * LIMITS.max_linear_speed_mps, d[0] * 0.5])
)
commands = st.one_of(twists, turning, turning, turning)


@settings(max_examples=400, deadline=None, derandomize=True)
@given(
    start=box_positions,
    approach=directions,
    approach_ticks=st.integers(0, 250),
    targets=st.lists(st.tuples(commands, st.booleans()), min_size=1, max_size=60),
    follower=st.sampled_from(list(FOLLOWERS)),
)
def test_commands_never_exceed_limits(start, approach, approach_ticks, targets, follower):
    """Arbitrary (NaN, inf, huge) and turning controller outputs, and rest, near walls and corners: on every
    tick, flagged or not, the command is finite and within the speed, step and acceleration limits,
    and a robot that follows it (exactly, as speedL at the acceleration limit, or lagging behind it by
    up to ``overshoot_time_s`` with its velocity given to the layer) never leaves the box, nor is
    commanded further out beyond a wall."""
    safety, follow = SafetyLayer(LIMITS), FOLLOWERS[follower]
    previous, position, velocity = np.zeros(6), start, np.zeros(3)
    approach_target = np.concatenate([approach * 2.0, np.zeros(3)])
    for target, rest in [(approach_target, False)] * approach_ticks + targets:
        safety.begin()
        measured = velocity if follower in RUNS_ON else None
        command = safety.limit(target, previous, position, DT, rest=rest, velocity=measured).copy()
        check_command(safety, target, previous, command, rest=rest)
        check_not_outward(position, command)
        position, velocity = follow(position, velocity, command)
        check_in_box(position)
        previous = command


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    position=positions,
    approach=directions,
    approach_ticks=st.integers(0, 120),
    targets=st.lists(st.tuples(commands, st.booleans()), min_size=1, max_size=40),
)
def test_commands_stay_within_limits_beyond_the_walls_too(position, approach, approach_ticks, targets):
    """A robot held anywhere, inside or beyond walls and corners (where the box asks for a return),
    told to go at full speed and then anything: on every tick the command is within the speed, step
    and acceleration limits, and at rest it never speeds up."""
    safety, previous = SafetyLayer(LIMITS), np.zeros(6)
    approach_target = np.concatenate([approach * 2.0, np.zeros(3)])
    for target, rest in [(approach_target, False)] * approach_ticks + targets:
        safety.begin()
        command = safety.limit(target, previous, position, DT, rest=rest).copy()
        check_command(safety, target, previous, command, rest=rest)
        if rest:
            assert norm(command[:3]) <= norm(previous[:3]) + EPS
        previous = command


@pytest.mark.parametrize("follower", list(FOLLOWERS))
def test_turning_on_the_braking_curve_keeps_acceleration_and_box(follower):
    """Issue 11's case: on the braking curve towards x_max at (0.370, 0.336) m/s the command turns to
    (0.370, -0.336) m/s. Braking in x must not lose its deceleration to the turn in y (it did: 125.6
    m/s^2 in one tick and 10.65 mm beyond x_max for a speedL robot at 5 m/s^2)."""
    limits = SafetyLimits()  # 0.5 m/s, 5 m/s^2, box +-1 m
    accel = limits.max_linear_accel_mps2
    room = 0.370**2 / (2 * accel / math.sqrt(3))  # where 0.370 m/s is the braking speed towards x_max
    position = np.array([limits.workspace_max_m[0] - room, 0.0, 0.5])
    previous = np.array([0.370, 0.336, 0.0, 0.0, 0.0, 0.0])
    target = np.array([0.370, -0.336, 0.0, 0.0, 0.0, 0.0])
    safety, follow = SafetyLayer(limits), FOLLOWERS[follower]
    peak_x, velocity = position[0], previous[:3]
    for _ in range(1000):  # 2 s
        safety.begin()
        command = safety.limit(target, previous, position, DT, rest=False).copy()
        check_command(safety, target, previous, command, limits)
        position, velocity = follow(position, velocity, command, limits)
        peak_x = max(peak_x, position[0])
        previous = command
    assert peak_x <= limits.workspace_max_m[0] + 0.5e-3
    assert command[0] == pytest.approx(0.0, abs=1e-9) and command[1] < -0.3  # stopped at the wall, turned


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(twists, positions), min_size=1, max_size=20))
def test_skipping_the_workspace_pass_changes_nothing(ticks):
    """The velocity box is skipped when the command and the previous one are slower on every axis than
    the braking speed of the nearest wall; using it on every tick gives the same commands and flags,
    bit for bit."""
    skipping, always = SafetyLayer(LIMITS), SafetyLayer(LIMITS)
    always._free_speed = lambda p, ahead, prev: -1.0  # every speed exceeds -1: never skip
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


def test_outside_the_box_the_command_returns_after_braking_within_the_acceleration_limit():
    """A robot pushed out of the box (beyond +x, below z) while moving out: the outward motion brakes at
    the acceleration limit (never faster), then the command brings it back in at the return speed
    (RETURN_SPEED_MPS this far out) on the crossed axes only; at rest it only brakes."""
    position = np.array([0.6, 0.0, -0.1])
    outward = np.array([0.1, 0.0, -0.1, 0, 0, 0])
    budget = LIMITS.max_linear_accel_mps2 * DT
    for rest in (False, True):
        safety, previous = SafetyLayer(LIMITS), outward.copy()
        for tick in range(30):
            safety.begin()
            command = safety.limit(outward, previous, position, DT, rest).copy()
            check_command(safety, outward, previous, command, rest=rest)
            if tick < 10:  # 0.14 m/s outward: braked at the acceleration limit, not slower
                assert norm(command[:3] - previous[:3]) == pytest.approx(budget)
            previous = command
        back = 0.0 if rest else RETURN_SPEED_MPS
        assert command[:3] == pytest.approx([-back, 0.0, back], abs=1e-12)
    safety = SafetyLayer(LIMITS)
    safety.begin()
    inward = safety.limit(np.array([-0.1, 0.0, 0.1, 0, 0, 0]), np.zeros(6), position, DT, False)
    assert inward[0] < 0 and inward[2] > 0


def test_a_robot_that_drifts_out_of_the_box_is_brought_back():
    """A robot whose own path error pushes it beyond +x while it slides along the wall (2 mm/s outward
    on top of what it is told) stays within RETURN_TIME_S x its drift of the wall, instead of
    drifting out for as long as the slide lasts (0.2 mm after 0.1 s with the bound at 0)."""
    safety, previous = SafetyLayer(LIMITS), np.zeros(6)
    position, drift = np.array([0.5, -0.4, 0.4]), np.array([0.002, 0.0, 0.0])
    target = np.array([0.3, 0.3, 0.0, 0, 0, 0])  # into the wall and along it
    worst = 0.0
    for _ in range(500):  # 1 s
        safety.begin()
        command = safety.limit(target, previous, position, DT, rest=False).copy()
        check_command(safety, target, previous, command)
        position = position + (command[:3] + drift) * DT
        worst = max(worst, position[0] - 0.5)
        previous = command
    assert command[1] > 0.2  # still sliding along the wall
    assert worst <= 0.002 * RETURN_TIME_S + 1e-7, worst


def test_the_return_starts_where_the_arms_run_on_crosses_the_wall():
    """0.2 mm inside +x, commanded out at 10 mm/s while the arm moves out at 30 mm/s (it lags a braking
    command): its run-on (overshoot_time_s x 30 mm/s = 0.3 mm) crosses the wall, so the command
    already returns, braking at the acceleration limit. Counted from the TCP alone (no velocity, or
    overshoot_time_s = 0) the wall is 0.2 mm away and 10 mm/s stands."""
    position, previous = np.array([0.4998, 0.0, 0.4]), np.array([0.01, 0, 0, 0, 0, 0])
    velocity = np.array([0.03, 0.0, 0.0])
    budget = LIMITS.max_linear_accel_mps2 * DT
    for limits, measured, braked in (
        (LIMITS, velocity, True),
        (LIMITS, None, False),
        (dataclasses.replace(LIMITS, overshoot_time_s=0.0), velocity, False),
    ):
        safety = SafetyLayer(limits)
        safety.begin()
        command = safety.limit(previous, previous, position, DT, False, measured)
        if braked:
            assert command[0] == pytest.approx(previous[0] - budget) and safety.flags & Limit.WORKSPACE
        else:
            assert command[0] == previous[0] and not safety.flags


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
        ({"overshoot_time_s": -0.01}, "overshoot_time_s must be a finite number >= 0 s"),
        ({"overshoot_time_s": math.inf}, "overshoot_time_s"),
    ],
)
def test_bad_limits_are_rejected(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SafetyLimits(**kwargs)


def rows_of(commands, x=None, x_d=None, flags=None, gripper=None):
    n = len(commands)
    inside = np.tile([0.0, 0.0, 0.4, 0.0, 3.1, 0.0], (n, 1))
    return {
        "command": np.array(commands, float),
        "x": inside if x is None else np.array(x, float),
        "x_d": inside if x_d is None else np.array(x_d, float),
        "limit_flags": np.zeros(n, int) if flags is None else np.array(flags),
        "gripper_d": np.zeros(n) if gripper is None else np.array(gripper, float),
    }


def test_audit_finds_each_kind_of_breach_once():
    """The fuzz benchmark's judge: a log that keeps every limit is clean, and each broken limit is
    counted on the tick that broke it."""
    a = LIMITS.max_linear_accel_mps2 * DT
    ramp = [[a * k, 0, 0, 0, 0, 0] for k in range(1, 6)]
    assert audit_telemetry(rows_of(ramp), LIMITS, DT).total_breaches == 0
    cap = min(LIMITS.max_linear_speed_mps, LIMITS.max_step_m / DT)
    cases = {
        "nonfinite": (rows_of([ramp[0], [np.nan] * 6]), None),
        "linear_speed": (rows_of([[cap + a / 2, 0, 0, 0, 0, 0]]), [cap, 0, 0, 0, 0, 0]),
        "linear_acceleration": (rows_of([ramp[0], ramp[2]]), None),
        "angular_acceleration": (rows_of([[0, 0, 0, 0, 0, 0.5]]), None),
        # beyond -x by 0.6 mm, moving back in (+x)
        "workspace": (
            rows_of(ramp[:2], x=[[0.0, 0.0, 0.4, 0, 3.1, 0], [-0.5006, 0.0, 0.4, 0, 3.1, 0]]),
            None,
        ),
        # beyond +x by 0.1 mm (within the tolerance) and moving further out
        "outward_beyond_wall": (
            rows_of(ramp[:2], x=[[0.0, 0.0, 0.4, 0, 3.1, 0], [0.5001, 0.0, 0.4, 0, 3.1, 0]]),
            None,
        ),
        "reference_workspace": (rows_of(ramp[:1], x_d=[[0.0, 0.0, -0.001, 0, 3.1, 0]]), None),
        "rest_speedup": (rows_of(ramp[:2], flags=[0, int(Limit.STALE)]), None),
        "gripper": (rows_of(ramp[:1], gripper=[1.01]), None),
    }
    for expected, (rows, before) in cases.items():
        audit = audit_telemetry(rows, LIMITS, DT, previous_command=before)
        found = {name: count for name, count in audit.breaches.items() if count}
        if expected == "nonfinite":  # a NaN command fails every comparison too
            assert found["nonfinite"] == 1 and found["linear_speed"] == 1, found
        else:
            assert found == {expected: 1}, (expected, found)
    chunked = audit_telemetry(rows_of(ramp[:2]), LIMITS, DT)
    audit_telemetry(rows_of(ramp[2:]), LIMITS, DT, previous_command=np.array(ramp[1]), audit=chunked)
    assert chunked.ticks == 5 and chunked.total_breaches == 0
    assert chunked.peaks["linear_acceleration_mps2"] == pytest.approx(LIMITS.max_linear_accel_mps2)
