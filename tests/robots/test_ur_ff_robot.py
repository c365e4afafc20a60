"""The ``ur_ff`` robot on the fake ur_rtde pair: registration, life cycle, actions, stream mode,
telemetry episodes and every failure path, with the real control thread at 500 Hz."""

import inspect
import logging
import multiprocessing
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rtde_control
import rtde_receive
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot.robots.config import RobotConfig
from lerobot.robots.utils import make_robot_from_config
from lerobot.utils.errors import DeviceNotConnectedError
from lerobot.utils.feature_utils import build_dataset_frame, hw_to_dataset_features

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS, VELOCITY_KEYS, telemetry_path
from lerobot_ff.control import ControlLoopError, DriverError, Limit
from lerobot_ff.datasets import read_provenance
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.robots.ur_ff.reach_check import WorkspaceReachError
from tests.fakes.fake_rtde import RTDEControlInterface, RTDEReceiveInterface
from tests.helpers.robots import pose_action, pose_of, rtde_robot, send_ramp, wait_for

FPS = 30.0


def real_signature(cls, name):
    """(positional parameter count without self, return type) from ur_rtde's pybind docstring."""
    line = getattr(cls, name).__doc__.strip().splitlines()[0]
    inner = line[line.index("(") + 1 : line.rindex(") ->")]
    depth, count = 0, 1
    for char in inner:
        depth += char in "[(<"
        depth -= char in "])>"
        count += char == "," and depth == 0
    return count - 1, line[line.rindex("->") + 2 :].strip()


@pytest.mark.parametrize(
    "real, fake",
    [
        (rtde_control.RTDEControlInterface, RTDEControlInterface),
        (rtde_receive.RTDEReceiveInterface, RTDEReceiveInterface),
    ],
)
def test_fake_matches_ur_rtde_signatures(real, fake):
    methods = [
        name
        for name, value in vars(fake).items()
        if callable(value) and (name == "__init__" or not name.startswith("_"))
    ]
    assert "servoL" in methods or "getActualTCPPose" in methods
    for name in methods:
        count, returns = real_signature(real, name)
        signature = inspect.signature(getattr(fake, name))
        assert len(signature.parameters) - 1 == count, name
        assert str(signature.return_annotation) == returns, name


def test_registered_and_features(fake_ur, tmp_path):
    assert RobotConfig.get_choice_class("ur_ff") is UrFfConfig
    robot = make_robot_from_config(UrFfConfig(robot_ip="x", calibration_dir=tmp_path, observe_twist=True))
    assert isinstance(robot, UrFf)
    assert list(robot.action_features) == [*POSE_KEYS, GRIPPER_KEY]
    assert list(robot.observation_features) == [*POSE_KEYS, GRIPPER_KEY, *VELOCITY_KEYS]
    assert all(key.endswith((".pos", ".vel")) for key in robot.observation_features)
    with pytest.raises(DeviceNotConnectedError):
        robot.send_action(pose_action(np.zeros(6)))


@pytest.mark.parametrize(
    "overrides, message",
    [
        (
            {"reference_mode": "velocity"},
            "reference_mode must be one of position, finite_difference, spline, stream",
        ),
        ({"backend": "ros"}, "backend"),
        ({"workspace_min_m": [0, 0, 2.0]}, "min < max"),
        ({"tcp_offset": [0, 0, 0.1]}, "tcp_offset"),
        ({"backend": "mujoco", "gripper": "robotiq"}, "gripper"),
        ({"backend": "mujoco", "control_process": True}, "control_process needs backend 'rtde'"),
    ],
)
def test_bad_config_is_rejected(tmp_path, overrides, message):
    with pytest.raises(ValueError, match=message):
        UrFf(UrFfConfig(calibration_dir=tmp_path, **overrides))


def test_connect_configures_and_observes(fake_ur, tmp_path, control_process):
    robot = rtde_robot(
        fake_ur,
        tmp_path,
        payload_mass_kg=1.1,
        payload_cog_m=[0.0, 0.0, 0.06],
        observe_twist=True,
        control_process=control_process,
    )
    robot.connect()
    try:
        assert fake_ur.tcp == [0.0, 0.0, 0.15, 0.0, 0.0, 0.0]
        assert fake_ur.payload == (1.1, [0.0, 0.0, 0.06])
        assert fake_ur.ft_zeroed
        observation = robot.get_observation()
        assert set(observation) == {*POSE_KEYS, GRIPPER_KEY, *VELOCITY_KEYS}
        np.testing.assert_allclose(pose_of(observation), fake_ur.plant.pose, atol=1e-9)
        assert robot.runner.running
        wait_for(lambda: len(fake_ur.twists) > 20)  # commanding at the control rate
    finally:
        robot.disconnect()
    names = fake_ur.names()
    assert names[-3:] == ["speedStop", "stopScript", "disconnect"]
    assert not fake_ur.program_running


def test_a_fresh_rtde_robot_runs_its_loop_in_its_own_process(fake_ur, tmp_path):
    """``control_process`` left at its default: a forked child commands the UR, not this process."""
    robot = rtde_robot(fake_ur, tmp_path)
    assert robot.config.control_process is None
    robot.connect()
    try:
        process = robot.control_process
        assert process.alive and process.pid != os.getpid()
        wait_for(lambda: len(fake_ur.twists) > 20)  # commanding at the control rate, from the child
    finally:
        robot.disconnect()
    assert not process.alive and robot.control_process is None
    assert fake_ur.names()[-3:] == ["speedStop", "stopScript", "disconnect"]


def test_tracks_a_ramp_with_finite_difference_feedforward(fake_ur, tmp_path):
    # In-process only: with control_process the fake controller answers each tick's RTDE calls over
    # a socket from this process, and on a loaded machine its ticks fall behind its plant's clock.
    robot = rtde_robot(
        fake_ur, tmp_path, reference_mode="finite_difference", interpolation="linear", control_process=False
    )
    robot.connect()
    try:
        start = pose_of(robot.get_observation())
        velocity = np.array([0.06, 0.0, -0.03])
        target = send_ramp(robot, start, velocity, seconds=1.5)
        measured = pose_of(robot.get_observation())
        # moving at the commanded speed, close behind the last target
        assert np.linalg.norm(target[:3] - measured[:3]) < 0.02
        assert np.linalg.norm(fake_ur.plant.twist[:3] - velocity) < 0.02
    finally:
        robot.disconnect()


def test_action_validation(fake_ur, tmp_path):
    # In-process: the test reads the reference and the runner themselves.
    robot = rtde_robot(fake_ur, tmp_path, workspace_max_m=[0.6, 0.6, 0.6], control_process=False)
    robot.connect()
    try:
        home = pose_of(robot.get_observation())
        with pytest.raises(ValueError, match=r"missing \['rz.pos'\]"):
            robot.send_action({key: 0.1 for key in POSE_KEYS[:5]})
        with pytest.raises(ValueError, match="unknown action keys"):
            robot.send_action({**pose_action(home), "torque": 1.0})
        with pytest.raises(ValueError, match=r"action\['y.pos'\] is nan; it must be finite"):
            robot.send_action({**pose_action(home), "y.pos": float("nan")})
        with pytest.raises(ValueError, match="must be a real number, got str"):
            robot.send_action({**pose_action(home), "x.pos": "far"})
        assert robot.loop.reference.last_update_time is None  # nothing reached the reference
        # lerobot-rollout's return-home sends the observation's *.pos keys: extra keys are ignored
        accepted = robot.send_action({**pose_action(home, 0.3), "elbow.pos": 1.0, "x.vel": 0.0})
        np.testing.assert_allclose([accepted[key] for key in POSE_KEYS], home)
        assert accepted[GRIPPER_KEY] == 0.3
        far = home.copy()
        far[2] = 5.0
        accepted = robot.send_action(pose_action(far, gripper=1.5))
        assert accepted["z.pos"] == 0.6 and accepted[GRIPPER_KEY] == 1.0
        # RTC zero padding: an all-zero pose repeats the previous action
        assert robot.send_action(pose_action(np.zeros(6), 0.0)) == accepted
        assert not robot.runner.error
    finally:
        robot.disconnect()


@pytest.mark.parametrize("mode", ["position", "finite_difference", "spline"])
def test_all_zero_first_action_holds_the_measured_pose_in_real_time(fake_ur, tmp_path, mode):
    robot = rtde_robot(fake_ur, tmp_path, reference_mode=mode, control_process=False)  # reads the runner
    robot.connect()
    try:
        start = fake_ur.plant.pose.copy()
        accepted = None
        for _ in range(20):  # 0.67 s at 30 fps
            accepted = robot.send_action(pose_action(np.zeros(6), 0.0))
            time.sleep(1 / FPS)
        np.testing.assert_allclose(pose_of(accepted), start, atol=1e-6)
        assert GRIPPER_KEY not in accepted  # no gripper command either
        assert np.linalg.norm(fake_ur.plant.pose[:3] - start[:3]) < 1e-3
        assert np.linalg.norm(fake_ur.plant.pose[3:] - start[3:]) < 1e-3
        assert not robot.runner.error
    finally:
        robot.disconnect()


def test_spline_mode_one_control_point_per_action(fake_ur, tmp_path, caplog):
    robot = rtde_robot(  # in-process: the test reads the spline itself
        fake_ur, tmp_path, reference_mode="spline", spline_max_point_step=0.01, control_process=False
    )
    robot.connect()
    try:
        start = pose_of(robot.get_observation())
        send_ramp(robot, start, [0.0, 0.05, 0.0], seconds=0.5)
        spline = robot.loop.reference.spline
        assert spline.last_index == spline.lookahead - 1 + 15  # 15 actions, 15 control points
        jump = start.copy()
        jump[1] += 0.5
        accepted = robot.send_action(pose_action(jump))
        assert accepted["y.pos"] == pytest.approx(start[1] + 0.05 * 15 / FPS + 0.01)  # max_point_step
        # A burst faster than the knots: the newest point, not yet used by the curve, is replaced
        # (clipped against the point before it), so the points never run ahead of the knot grid.
        with caplog.at_level(logging.WARNING):
            for _ in range(10):
                accepted = robot.send_action(pose_action(jump))
                np.testing.assert_array_equal(
                    [accepted[key] for key in POSE_KEYS], spline.point(spline.last_index)
                )
                assert accepted["y.pos"] == pytest.approx(spline.point(spline.last_index - 1)[1] + 0.01)
                segment = (robot.now() - spline.t0) // spline.h
                assert spline.last_index <= segment + spline.lookahead + 1
        assert spline.last_index < spline.lookahead + 15 + 10  # points were replaced
        warnings = [r for r in caplog.records if "arrive faster than action_fps" in r.getMessage()]
        assert len(warnings) == 1  # once for the burst
        assert not robot.runner.error
    finally:
        robot.disconnect()


def test_stream_mode_stale_stream_stops_within_timeout(fake_ur, tmp_path, control_process):
    timeout = 0.2
    robot = rtde_robot(
        fake_ur,
        tmp_path,
        reference_mode="stream",
        stale_timeout_s=timeout,
        stream_cutoff_hz=None,
        control_process=control_process,
    )
    robot.connect()
    try:
        t0 = robot.now()
        robot.start_episode(0, t0)
        start = pose_of(robot.get_observation())
        with pytest.raises(ValueError, match=r"stream pose\[0\] must be a real number, got str"):
            robot.feed_stream(None, [str(v) for v in start])
        with pytest.raises(ValueError, match=r"gripper must be a real number, got bool"):
            robot.feed_stream(None, start, gripper=True)
        last_feed = None
        for k in range(1, 100):  # a 100 Hz device moving at 0.05 m/s
            sample = start.copy()
            sample[0] += 0.05 * k / 100
            last_feed = robot.now()
            robot.feed_stream(last_feed, sample, gripper=0.2)
            time.sleep(0.01)
        assert robot.send_action(pose_action(np.zeros(6), 0.7)) == {
            GRIPPER_KEY: 0.7
        }  # pose ignored in stream mode
        assert fake_ur.plant.twist[0] > 0.02
        time.sleep(timeout + 0.35)
        path = robot.end_episode()
    finally:
        robot.disconnect()
    with np.load(path) as log:
        t, command, flags = log["t"], log["command"], log["limit_flags"]
        moving = t < last_feed - t0
        assert np.max(np.abs(command[moving][:, 0])) > 0.02
        # rest within the timeout plus the braking time at the acceleration limit (0.5 m/s / 5 m/s^2 = 0.1 s)
        after = t > last_feed - t0 + timeout + 0.1 + 0.01
        assert after.sum() > 50
        assert np.all(command[after] == 0.0)
        assert np.all(flags[after] & Limit.STALE)
        assert log["gripper_d"][-1] == 0.7


@pytest.mark.parametrize(
    "fault, cause",
    [
        (lambda ur: ur.refuse.add("speedL"), "refused speedL"),
        (lambda ur: ur.protective_stop(), "protective stop"),
        (lambda ur: ur.emergency_stop(), "emergency stop"),
        (lambda ur: ur.kill_script(), "control script is not running"),
        # read by the tick's state query, or (dropped between the read and the command) by its speedL
        (lambda ur: ur.drop_connection(), "lost the RTDE|RTDE control: not connected"),
    ],
    ids=["command_false", "protective_stop", "emergency_stop", "dead_script", "dropped_connection"],
)
def test_failure_stops_loop_raises_in_caller_and_saves_telemetry(
    fake_ur, tmp_path, fault, cause, control_process
):
    robot = rtde_robot(fake_ur, tmp_path, control_process=control_process)
    robot.connect()
    robot.start_episode(0)
    start = pose_of(robot.get_observation())
    send_ramp(robot, start, [0.03, 0, 0], seconds=0.3)
    fault(fake_ur)
    wait_for(lambda: not robot.runner.running)
    with pytest.raises(ControlLoopError, match=cause):
        robot.send_action(pose_action(start))
    with pytest.raises(ControlLoopError, match=cause):
        robot.get_observation()
    saved = tmp_path / "meta" / "ff_telemetry" / "episode_000000.npz"
    with np.load(saved) as log:
        # 0.3 s of ramp and more, from the episode's start (fewer ticks, and later, on a loaded machine)
        assert len(log["t"]) > 50 and log["t"][0] < 0.05
    robot.disconnect()
    names = fake_ur.names()
    assert names[-2:] == ["stopScript", "disconnect"]
    if not cause.startswith("lost the RTDE"):
        assert "speedStop" in names[names.index("speedL") :]
        assert np.all(fake_ur.plant.twist_command == 0.0)
    assert not robot.is_connected


def robot_dataset(robot, root) -> LeRobotDataset:
    """A dataset with the robot's features, as lerobot-record creates it."""
    features = {
        **hw_to_dataset_features(robot.action_features, "action"),
        **hw_to_dataset_features(robot.observation_features, "observation"),
    }
    return LeRobotDataset.create("test/ur_ff_rtde", fps=int(FPS), features=features, root=root)


def record_frames(robot, dataset, frames: int, step_m: float = 0.0) -> list[np.ndarray]:
    """lerobot-record's loop at 30 fps (wall clock): observe, act (the pose moved by ``step_m`` in
    x), add the frame. Returns each frame's action as the dataset stores it."""
    actions, next_time = [], time.perf_counter()
    for _ in range(frames):
        observation = robot.get_observation()
        target = pose_of(observation)
        target[0] += step_m
        sent = robot.send_action(pose_action(target, 0.0))
        frame = {
            **build_dataset_frame(dataset.features, observation, prefix="observation"),
            **build_dataset_frame(dataset.features, sent, prefix="action"),
            "task": "hold",
        }
        dataset.add_frame(frame)
        actions.append(np.asarray(frame["action"], np.float32))
        next_time += 1 / FPS
        time.sleep(max(0.0, next_time - time.perf_counter()))
    return actions


def test_recorded_episodes_are_saved_with_their_frames_and_provenance(fake_ur, tmp_path, control_process):
    """The dataset's save_episode writes each episode's log, with the frames' identity, and the
    recording's provenance (from the control process with control_process=True)."""
    robot = rtde_robot(fake_ur, tmp_path, telemetry_dir=None, control_process=control_process)
    robot.connect()
    dataset = robot_dataset(robot, tmp_path / "data")
    try:
        recorded = []
        for step in (0.001, -0.001):
            recorded.append(record_frames(robot, dataset, 8, step))
            dataset.save_episode()
        dataset.finalize()
    finally:
        robot.disconnect()
    assert read_provenance(tmp_path / "data")["recording"]["episodes"] == [0, 1]
    for index, actions in enumerate(recorded):
        with np.load(telemetry_path(tmp_path / "data", index)) as log:
            np.testing.assert_array_equal(log["frame_action"], np.stack(actions))
            assert 0.0 <= log["t"][0] < 0.01 and log["t"][-1] > 7 / FPS  # from the first frame on
            assert np.all(np.diff(log["frame_t"]) > 0)


def test_failure_mid_episode_leaves_the_dataset_episode_log_saved(fake_ur, tmp_path, control_process):
    """The real control thread logs while a real dataset takes frames at 30 fps; a protective stop
    mid-episode saves the episode's log where save_episode would have."""
    robot = rtde_robot(fake_ur, tmp_path, telemetry_dir=None, control_process=control_process)
    robot.connect()
    dataset = robot_dataset(robot, tmp_path / "data")
    try:
        record_frames(robot, dataset, 10)
        fake_ur.protective_stop()
        wait_for(lambda: not robot.runner.running)
        with pytest.raises(ControlLoopError, match="protective stop"):
            robot.get_observation()
        saved = telemetry_path(tmp_path / "data", 0)
        with np.load(saved) as log:
            t = log["t"]
        assert 0.0 <= t[0] < 0.01 and t[-1] > 9 / FPS
        content = saved.read_bytes()
        dataset.save_episode()  # lerobot-rollout's episodic strategy saves what it has on the way out
        assert saved.read_bytes() == content  # the robot had stopped: the log of the failure stays
        dataset.finalize()
    finally:
        robot.disconnect()
    assert list(saved.parent.iterdir()) == [saved]


def test_servol_interface(fake_ur, tmp_path):
    robot = rtde_robot(
        fake_ur, tmp_path, command_interface="servol", servo_lookahead_time_s=0.05, servo_gain=500.0
    )
    robot.connect()
    try:
        start = pose_of(robot.get_observation())
        send_ramp(robot, start, [0.0, 0.0, 0.04], seconds=0.5)
        servos = [args for name, args in fake_ur.calls if name == "servoL"]
        assert len(servos) > 100 and all(len(args) == 6 and args[4:] == (0.05, 500.0) for args in servos)
        assert fake_ur.plant.pose[2] > start[2] + 0.01
    finally:
        robot.disconnect()
    assert "servoStop" in fake_ur.names()


values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-3.0, max_value=3.0),
    st.sampled_from([0.0, 1e300, -1e-300]),
)
pose_actions = st.fixed_dictionaries({key: values for key in (*POSE_KEYS, GRIPPER_KEY)})
actions = st.one_of(
    pose_actions,
    pose_actions.map(lambda a: {**a, "wrist.effort": 1.0}),  # a wrong key
    pose_actions.map(lambda a: {k: v for k, v in a.items() if k != "ry.pos"}),  # a missing key
    st.just(["not", "a", "dict"]),
)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(stream=st.lists(actions, min_size=1, max_size=12))
def test_arbitrary_action_streams_never_exceed_limits(connected, stream):
    robot, fake_ur = connected
    for item in stream:
        try:
            robot.send_action(item)
        except ValueError:
            pass  # a clear error in the caller; nothing reached the robot
        time.sleep(0.004)
    assert robot.runner.error is None and robot.runner.running
    log = robot.loop.telemetry.arrays()
    command = log["command"]
    limits = robot.limits
    assert np.all(np.isfinite(command))
    dt = 1.0 / robot.config.control_rate_hz
    assert (
        np.linalg.norm(command[:, :3], axis=1).max()
        <= min(limits.max_linear_speed_mps, limits.max_step_m / dt) + 1e-9
    )
    assert (
        np.linalg.norm(command[:, 3:], axis=1).max()
        <= min(limits.max_angular_speed_radps, limits.max_step_rad / dt) + 1e-9
    )
    steps = np.diff(command, axis=0)  # every tick, WORKSPACE-flagged or not
    assert np.linalg.norm(steps[:, :3], axis=1).max(initial=0) <= limits.max_linear_accel_mps2 * dt + 1e-9
    assert np.linalg.norm(steps[:, 3:], axis=1).max(initial=0) <= limits.max_angular_accel_radps2 * dt + 1e-9
    sent = np.array(fake_ur.twists)  # what reached the robot
    assert np.linalg.norm(sent[:, :3], axis=1).max() <= limits.max_linear_speed_mps + 1e-9
    assert np.linalg.norm(sent[:, 3:], axis=1).max() <= limits.max_angular_speed_radps + 1e-9
    pose = fake_ur.plant.pose[:3]
    assert np.all(pose >= np.array(limits.workspace_min_m) - 1e-3) and np.all(
        pose <= np.array(limits.workspace_max_m) + 1e-3
    )


@pytest.fixture
def connected(fake_ur, tmp_path):
    robot = rtde_robot(
        fake_ur,
        tmp_path,
        telemetry_dir=None,
        workspace_min_m=[0.2, -0.3, 0.2],
        workspace_max_m=[0.6, 0.3, 0.6],
        control_process=False,  # the test reads the loop's log and the runner themselves
    )
    robot.connect()
    yield robot, fake_ur
    robot.disconnect()


def test_a_box_beyond_the_controllers_inverse_kinematics_is_refused(fake_ur, tmp_path, control_process):
    fake_ur.reach_m = 1.0  # the fake controller's IK: poses farther than 1 m from the base have none
    robot = rtde_robot(fake_ur, tmp_path, workspace_reach_check="error", control_process=control_process)
    with pytest.raises(
        WorkspaceReachError, match=r"of 27 points out of reach \(\(-0\.900, -0\.900, 0\.000\) m"
    ):
        robot.connect()
    assert not robot.is_connected
    assert "speedL" not in fake_ur.names() and "speedStop" in fake_ur.names()  # never moved
    asked = [args[0] for name, args in fake_ur.calls if name == "getInverseKinematicsHasSolution"]
    assert len(asked) == 27 and all(np.allclose(pose[3:], fake_ur.plant.pose[3:]) for pose in asked)
    fake_ur.reach_m = None
    fake_ur.program_running = True  # a new RTDEControlInterface uploads the control script again
    robot = rtde_robot(fake_ur, tmp_path, workspace_reach_check="error", control_process=control_process)
    robot.connect()  # all reachable: connects
    robot.disconnect()


def test_unreachable_robot_names_the_address_and_remote_control(fake_ur, tmp_path, control_process):
    robot = UrFf(UrFfConfig(robot_ip="10.9.9.9", calibration_dir=tmp_path, control_process=control_process))
    with pytest.raises(DriverError, match=r"could not connect to the UR at 10\.9\.9\.9 .*Remote Control"):
        robot.connect()
    assert not robot.is_connected


def test_a_killed_control_process_is_reported_and_the_watchdog_stops_the_robot(fake_ur, tmp_path):
    robot = rtde_robot(fake_ur, tmp_path, control_process=True)
    robot.connect()
    try:
        start = pose_of(robot.get_observation())
        send_ramp(robot, start, [0.05, 0.0, 0.0], seconds=0.3)
        pid = robot.control_process.pid
        assert pid != os.getpid()
        os.kill(pid, signal.SIGKILL)
        wait_for(lambda: not robot.runner.running)
        with pytest.raises(ControlLoopError, match=rf"its process \(pid {pid}\) died: killed by SIGKILL"):
            robot.send_action(pose_action(start))
        with pytest.raises(ControlLoopError, match="died"):
            robot.get_observation()
        assert fake_ur.program_running
        fake_ur.advance(0.5)  # no command arrives any more: the controller's watchdog stops the robot
        assert fake_ur.watchdog_tripped_at is not None and not fake_ur.program_running
    finally:
        robot.disconnect()  # joins the dead child; raises nothing
    assert not robot.is_connected


def connect_and_wait(fake_ur, tmp_path, control_pid) -> None:
    """A LeRobot process (forked from the test's): connects a control_process robot, says its control
    process's pid, then idles."""
    robot = rtde_robot(fake_ur, tmp_path, control_process=True)
    robot.connect()
    robot.send_action(pose_action(pose_of(robot.get_observation())))
    control_pid.value = robot.control_process.pid
    threading.Event().wait()  # until killed


@pytest.mark.filterwarnings("ignore:.*use of fork\\(\\) may lead to deadlocks:DeprecationWarning")
def test_the_control_process_stops_the_robot_when_the_lerobot_process_dies(fake_ur, tmp_path):
    fake_ur.serve()
    context = multiprocessing.get_context("fork")
    control_pid = context.Value("i", 0)
    lerobot = context.Process(target=connect_and_wait, args=(fake_ur, tmp_path, control_pid))
    lerobot.start()
    try:
        wait_for(lambda: control_pid.value != 0, timeout_s=20.0)
        wait_for(lambda: len(fake_ur.twists) > 20)  # the control process commands the robot
        os.kill(lerobot.pid, signal.SIGKILL)
        wait_for(lambda: "disconnect" in fake_ur.names())  # its pipe closed: it closed the robot
    finally:
        lerobot.kill()
        lerobot.join()
        if control_pid.value and Path(f"/proc/{control_pid.value}").exists():
            os.kill(control_pid.value, signal.SIGKILL)  # a failed test leaves no orphan behind
    names = fake_ur.names()
    assert names[-3:] == ["speedStop", "stopScript", "disconnect"]
    assert not fake_ur.program_running
    assert list((tmp_path / "meta" / "ff_telemetry").glob("run_*.npz"))  # the run's log was saved
