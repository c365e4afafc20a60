"""Property-based fuzz of ``UrFf.send_action`` (and ``feed_stream``) in every reference mode, on the
lock-step MuJoCo robot: NaN, +-inf, huge values, wrong types, missing / extra / unknown keys, jumps,
targets outside the box, all-zero poses, pauses and turns at a wall. Every action is accepted exactly when it is
valid, every control tick keeps every documented limit on the commands (from the telemetry), and
after whatever came before the robot still reaches a valid target. The fuzz box lies inside what the
arm can follow (``ur_ff``'s reach check passes for it), and the measured TCP stays in it (within
``fuzz.BOX_TOLERANCE_M``) on every tick; so it does in random boxes the reach check passes, from any
start, at 15-60 fps (the last test). ``lerobot-ff bench fuzz`` runs the same events at volume (several
boxes, seeds and rates per mode)."""

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, reject, settings
from hypothesis import strategies as st

from lerobot_ff.benchmarks import fuzz
from lerobot_ff.contracts import ACTION_KEYS
from lerobot_ff.robots.ur_ff.reach_check import WorkspaceReachError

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
    # Every limit on every tick, no tick exempt: the commands', and the measured TCP within the box
    # (+ BOX_TOLERANCE_M).
    assert sum(audit.breaches.values()) == 0, (audit.breaches, audit.peaks)
    assert audit.peaks["tcp_outside_box_m"] <= fuzz.BOX_TOLERANCE_M, audit.peaks
    assert audit.peaks["reference_outside_box_m"] <= fuzz.BOX_TOLERANCE_M, audit.peaks


# A wall turn with a rotation, found by `lerobot-ff bench fuzz` (position mode, seed 0, action 19,593)
# in the old fuzz box (y_max 0.65, z_max 0.45 m, whose far high corner the arm could not follow),
# moved by the box's change (-0.10 m in y, -0.05 m in z): from rest at this TCP pose (m, rotation
# vector rad) the target lies beyond z_max and turns the tool by about 0.36 rad.
SHIFT_M = np.array([0.0, -0.10, -0.05, 0.0, 0.0, 0.0])
WALL_TURN_START = (
    np.array([-0.23893794, 0.59409596, 0.36733385, -3.13427551, 0.02388983, -0.02667929]) + SHIFT_M
)
WALL_TURN_ACTION = {
    "x.pos": -0.35,
    "y.pos": 0.5360933825075082 + SHIFT_M[1],
    "z.pos": 0.55 + SHIFT_M[2],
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


def test_wall_turn_with_rotation_keeps_every_limit_and_the_measured_tcp_in_the_box(wall_turn_audit):
    """Issue 11.2: the commands keep every limit and the arm, which can follow them in this box, stays
    in it. In the old box, at its out-of-reach corner, the same turn left it by 0.835 mm (24 ticks
    beyond 0.5 mm; 2.07 mm in the fuzz run): the elbow nearly straight, its joint at the speed limit,
    the arm no longer following the commands. ``ur_ff`` now refuses or warns about such a box at
    connect (``test_ur_ff_mujoco.py::test_a_box_the_arm_cannot_follow_is_refused_at_connect``)."""
    assert sum(wall_turn_audit.breaches.values()) == 0, (wall_turn_audit.breaches, wall_turn_audit.peaks)
    assert wall_turn_audit.peaks["reference_outside_box_m"] <= fuzz.BOX_TOLERANCE_M
    assert wall_turn_audit.peaks["tcp_outside_box_m"] <= fuzz.BOX_TOLERANCE_M, wall_turn_audit.peaks


# Issue 25: the box bound searched for its worst case rather than measured in one box. Boxes around
# home that the reach check passes (others are rejected at connect), a start pose anywhere in the box
# (near a wall or corner as often as not), an action rate of 15-60 fps and each reference mode; then
# the events that drive the arm at walls: wall turns, and targets held for 0.1-0.6 s anywhere within
# half a box beyond it (clipped onto a wall or corner, reached at an angle).
box_walls = st.tuples(*[st.floats(*fuzz.BOX_SIDE_M)] * 6).map(fuzz.box_around)
wall_fractions = st.one_of(st.floats(0.0, 1.0), st.floats(0.0, 0.05), st.floats(0.95, 1.0))
wall_events = st.tuples(
    st.sampled_from(("wall_turn", "hold")),
    st.tuples(*[st.floats(-0.5, 1.5)] * 3).map(np.array),  # a fraction of the box per axis
    tilts,
    st.floats(0.0, 1.0),
    st.sampled_from(ACTION_KEYS),
    st.floats(0.1, 0.6),  # s a "hold" target is sent for
)


@pytest.mark.slow
@settings(
    max_examples=30,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    box=box_walls,
    start=st.tuples(*[wall_fractions] * 3).map(np.array),
    start_tilt=tilts,
    action_fps=st.integers(15, 60),
    mode=st.sampled_from(fuzz.MODES),
    sequence=st.lists(wall_events, min_size=1, max_size=5),
)
# Found by this test before the walls allowed for the arm's run-on (overshoot_time_s = 0): after a
# hold at the far corner and a wall turn, a tick 0.1 mm beyond a wall commanding 0.46 mm/s further out.
@example(
    box=((-0.258, 0.367, 0.275), (-0.008, 0.554, 0.4)),
    start=np.zeros(3),
    start_tilt=np.zeros(3),
    action_fps=24,
    mode="position",
    sequence=[
        ("hold", np.ones(3), np.zeros(3), 0.0, "x.pos", 0.5),
        ("wall_turn", np.zeros(3), np.zeros(3), 0.0, "x.pos", 0.5),
    ],
)
def test_in_any_box_the_arm_can_follow_the_measured_tcp_keeps_the_bound(
    box, start, start_tilt, action_fps, mode, sequence
):
    """Every tick from connect on: every command-side limit, no command that moves the TCP further
    out while it is beyond a wall, and the measured TCP within the box + 0.5 mm."""
    try:
        robot = fuzz.make_robot(mode, box, float(action_fps))
    except WorkspaceReachError:
        reject()
    low, high = np.array(box[0]), np.array(box[1])
    stream = mode == "stream"
    try:
        auditor = fuzz.Auditor(robot)
        home = fuzz.pose_of(robot)
        start_pose = np.concatenate([low + start * (high - low), fuzz.tilted(home[3:], start_tilt)])
        fuzz.reach(robot, start_pose, stream, seconds=1.5)
        for kind, fraction, tilt, gripper, key, seconds in sequence:
            pose = np.concatenate([low + fraction * (high - low), fuzz.tilted(home[3:], tilt)])
            if kind == "hold":
                fuzz.reach(robot, pose, stream, seconds)
            else:
                assert fuzz.step(robot, kind, fuzz.make_action(kind, pose, gripper, key, None, box), stream)
        audit = auditor()
    finally:
        robot.disconnect()
    assert audit.ticks > 1.5 * robot.config.control_rate_hz
    assert audit.total_breaches == 0, (audit.breaches, audit.peaks)
    assert audit.peaks["tcp_outside_box_m"] <= fuzz.BOX_TOLERANCE_M, audit.peaks
