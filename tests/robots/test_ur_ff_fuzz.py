"""Property-based fuzz of ``UrFf.send_action`` (and ``feed_stream``) in every reference mode, on the
lock-step MuJoCo robot: NaN, +-inf, huge values, wrong types, missing / extra / unknown keys, jumps,
targets outside the box, all-zero poses, pauses and turns at a wall. Every action is accepted exactly when it is
valid, every control tick keeps every documented limit (from the telemetry), and after whatever came
before the robot still reaches a valid target. ``lerobot-ff bench fuzz`` runs the same events at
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
    assert audit.total_breaches == 0, (audit.breaches, audit.peaks)
