"""Property-based fuzz of ``UrFf.send_action`` (and ``feed_stream``) in every reference mode, on the
lock-step MuJoCo robot: NaN, +-inf, huge values, wrong types, missing / extra / unknown keys, jumps,
targets outside the box, all-zero poses, pauses and turns at a wall. Every action is accepted exactly when it is
valid, every control tick keeps every documented limit on the commands (from the telemetry), and
after whatever came before the robot still reaches a valid target. Where the simulated arm cannot
follow the commands it leaves the box by up to a few mm: a strict xfail below keeps that in view. ``lerobot-ff bench fuzz`` runs the same events at
volume (100,000 actions per mode)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lerobot_ff.benchmarks import fuzz
from lerobot_ff.contracts import ACTION_KEYS

pytest.importorskip("mujoco")

LOW, HIGH = np.array(fuzz.WORKSPACE_MIN_M), np.array(fuzz.WORKSPACE_MAX_M)


def positions(margin):
    return st.tuples(*(st.floats(lo - margin, hi + margin) for lo, hi in zip(LOW, HIGH, strict=True))).map(
        np.array
    )


tilts = st.tuples(*[st.floats(-0.34, 0.34)] * 3).map(np.array)  # |tilt| <= 0.59 rad < MAX_TILT_RAD
events = st.tuples(
    st.sampled_from(fuzz.KINDS),
    positions(fuzz.OUTSIDE_M),
    tilts,
    st.floats(-0.2, 1.2),
    st.sampled_from(ACTION_KEYS),
    st.sampled_from(range(len(fuzz.BAD_VALUES))),
)


@pytest.fixture(scope="module")
def robots():
    """One connected lock-step robot (and its telemetry auditor) per mode, reused by the examples."""
    connected = {}
    yield connected
    for robot, _, _ in connected.values():
        robot.disconnect()


@pytest.mark.parametrize("mode", fuzz.MODES)
@settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(sequence=st.lists(events, min_size=1, max_size=10), target=positions(-0.03), target_tilt=tilts)
def test_fuzzed_actions_keep_every_limit_on_every_tick(robots, mode, sequence, target, target_tilt):
    if mode not in robots:
        robot = fuzz.make_robot(mode)
        robots[mode] = (robot, fuzz.Auditor(robot), fuzz.pose_of(robot))
    robot, auditor, home = robots[mode]
    auditor.restart()  # this example's ticks only: a breach names the example that caused it
    stream = mode == "stream"
    valid = fuzz.accepted_kinds(stream)
    for kind, position, tilt, gripper, key, bad in sequence:
        pose = np.concatenate([position, fuzz.tilted(home[3:], tilt)])
        action = fuzz.make_action(kind, pose, gripper, key, fuzz.BAD_VALUES[bad])
        accepted = fuzz.step(robot, kind, action, stream)  # anything but ValueError fails the test
        assert accepted is None or accepted == (kind in valid), (kind, action)
    goal = np.concatenate([target, fuzz.tilted(home[3:], target_tilt)])
    assert fuzz.reach(robot, goal, stream, seconds=2.5) < 5e-3  # it keeps working
    audit = auditor()
    # Every command-side limit on every tick, no tick exempt. The measured TCP's box bound is not
    # asserted here: near the fuzz box's far corner the MuJoCo arm cannot follow the commands (out of
    # reach, straight elbow) and crosses the wall by up to a few mm; the deterministic case below
    # keeps that failure visible (xfail strict) and `lerobot-ff bench fuzz` counts it.
    breaches = {name: count for name, count in audit.breaches.items() if name != "workspace"}
    assert sum(breaches.values()) == 0, (audit.breaches, audit.peaks)
    assert audit.peaks["reference_outside_box_m"] <= fuzz.BOX_TOLERANCE_M, audit.peaks


# A wall turn with a rotation, found by `lerobot-ff bench fuzz` (position mode, seed 0, action 19,593):
# from rest at this TCP pose (m, rotation vector rad; joints about (-1.39, -1.24, 1.11, -1.44, -1.59,
# 0.19) rad, reached from home) the target lies beyond z_max and turns the tool by about 0.36 rad.
WALL_TURN_START = np.array([-0.23893794, 0.59409596, 0.36733385, -3.13427551, 0.02388983, -0.02667929])
WALL_TURN_ACTION = {
    "x.pos": -0.35,
    "y.pos": 0.5360933825075082,
    "z.pos": 0.55,
    "rx.pos": 2.7939795876937135,
    "ry.pos": 0.06812025401354718,
    "rz.pos": -0.028101630005374544,
    "gripper.pos": 0.7659988305919387,
}


@pytest.fixture(scope="module")
def wall_turn_audit():
    """The audit of the ticks of that wall turn on a fresh lock-step robot in position mode."""
    robot = fuzz.make_robot("position")
    try:
        assert fuzz.reach(robot, WALL_TURN_START, stream=False, seconds=2.0) < 1e-4
        auditor = fuzz.Auditor(robot)
        auditor.restart()
        fuzz.wall_turn(robot, WALL_TURN_ACTION, stream=False)
        return auditor()
    finally:
        robot.disconnect()


def test_wall_turn_with_rotation_commands_keep_every_limit(wall_turn_audit):
    """The command side of the case below holds: speed, acceleration and the reference in the box."""
    breaches = {name: count for name, count in wall_turn_audit.breaches.items() if name != "workspace"}
    assert sum(breaches.values()) == 0, (breaches, wall_turn_audit.peaks)
    assert wall_turn_audit.peaks["reference_outside_box_m"] <= fuzz.BOX_TOLERANCE_M


@pytest.mark.xfail(
    strict=True,
    reason=(
        "issue 11.2 does not hold for the measured TCP of the MuJoCo arm: here 0.835 mm beyond z_max "
        "(24 ticks > 0.5 mm) from rest (0.543 mm, 7 ticks, while speedL ramped the rotation at the linear "
        "limit, 5, which also made the rotation oscillate; it now ramps at 15 rad/s^2), 2.07 mm in the "
        "fuzz run where the arm was moving when the turn began (bench fuzz before that change: 4.08 / "
        "3.97 / 1.04 / 1.45 mm in position / finite_difference / spline / stream per 100,000 actions). "
        "The commands keep every limit (test above); the arm does not follow them: at the wall the elbow "
        "is nearly straight (the fuzz box's (x_min, y_max, z_max) corner lies beyond the UR5e's reach: "
        "18 mm with the tool down, more when tilted), the elbow runs at the pi rad/s joint speed limit "
        "(joint rates scaled), the shoulder and elbow torques saturate at 150 N m, the measured TCP lags "
        "the servo targets' TCP by up to 2 mm and the braking curve, computed from the measured TCP, "
        "lets the servo targets cross the wall. Tried: braking from the servo targets' TCP (the position "
        "the arm will reach) gave 0.145 mm here but over 30,000 fuzz actions (position, seed 0) 193 ticks "
        "outside, up to 1.11 mm (before: 84 ticks, 2.07 mm): after saturating, the arm overshoots its own "
        "servo targets."
    ),
)
def test_wall_turn_with_rotation_keeps_the_measured_tcp_in_the_box(wall_turn_audit):
    assert wall_turn_audit.peaks["tcp_outside_box_m"] <= fuzz.BOX_TOLERANCE_M, wall_turn_audit.peaks
