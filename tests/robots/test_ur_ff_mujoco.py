"""The ``ur_ff`` robot on the MuJoCo backend, lock-step: each send_action advances one action period."""

import logging
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS
from lerobot_ff.control.safety import Limit
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.robots.ur_ff.reach_check import WorkspaceReachError
from lerobot_ff.sim.driver import MAX_LAG_S
from lerobot_ff.trajectory.so3 import rotvec_difference
from tests.helpers.robots import pose_action, pose_of, sim_robot

pytest.importorskip("mujoco")


def rotation_angle(a, b) -> float:
    """Angle (rad) between the rotations of two rotation vectors (3,)."""
    return float(np.linalg.norm(rotvec_difference(a, b)))


def make(tmp_path, **overrides):
    settings = {
        "sim_seed": 0,
        "sim_cameras": {"front": (64, 48)},
        "telemetry_dir": str(tmp_path / "telemetry"),
        **overrides,
    }
    return UrFf(UrFfConfig(backend="mujoco", calibration_dir=tmp_path / "calibration", **settings))


@pytest.mark.parametrize("mode", ["finite_difference", "spline"])
def test_lock_step_simulation_tracks_actions(tmp_path, mode):
    robot = make(tmp_path, reference_mode=mode)
    assert robot.observation_features["front"] == (48, 64, 3)
    robot.connect()
    try:
        assert robot.runner is None  # lock-step: no control thread
        observation = robot.get_observation()
        assert observation["front"].shape == (48, 64, 3) and observation["front"].dtype == np.uint8
        start = np.array([observation[key] for key in POSE_KEYS])
        t_start = robot.now()
        for k in range(1, 46):  # 1.5 s ramp, 4 cm/s down in z, gripper closing
            target = start.copy()
            target[2] -= 0.04 * k / 30
            robot.send_action({**dict(zip(POSE_KEYS, target.tolist(), strict=True)), GRIPPER_KEY: k / 45})
        assert robot.now() - t_start == pytest.approx(1.5, abs=0.003)  # simulated time advanced per action
        for _ in range(15):  # hold the last target for 0.5 s
            robot.send_action({**dict(zip(POSE_KEYS, target.tolist(), strict=True)), GRIPPER_KEY: 1.0})
        final = robot.get_observation()
        reached = np.array([final[key] for key in POSE_KEYS])
        assert np.linalg.norm(reached[:3] - target[:3]) < 3e-3
        assert final[GRIPPER_KEY] > 0.5
    finally:
        robot.disconnect()
    # No dataset recorded an episode: telemetry_dir keeps the whole connection.
    (run,) = (tmp_path / "telemetry").glob("run_*.npz")
    with np.load(run) as log:
        assert log["t"][0] == 0.0 and np.allclose(np.diff(log["t"]), 0.002)
        assert len(log["t"]) == pytest.approx(2.0 * 500, abs=3)
        assert log["xd_d"][:, 2].min() < -0.03  # velocity feedforward present in both modes


def test_real_time_simulation_runs_the_control_thread(tmp_path):
    robot = make(tmp_path, sim_realtime=True, sim_cameras={}, telemetry_dir=None)
    robot.connect()
    try:
        assert robot.runner.running
        start = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        t_start = robot.now()
        target = start.copy()
        target[1] += 0.02
        # A 30 fps caller, as lerobot-record is, until the robot settles on the target (or 3 s pass:
        # on a loaded machine late control periods can make it overshoot a little first).
        wall_start = time.monotonic()
        error = np.inf
        while time.monotonic() - wall_start < 3.0 and not (
            time.monotonic() - wall_start > 0.5 and error < 3e-3
        ):
            robot.send_action(dict(zip(POSE_KEYS, target.tolist(), strict=True)))
            time.sleep(1 / 30)
            reached = np.array([robot.get_observation()[key] for key in POSE_KEYS])
            error = np.linalg.norm(reached[:3] - target[:3])
        wall_elapsed = time.monotonic() - wall_start
        # paced by the wall clock: simulated time never runs ahead of it by more than the lag it
        # may have had to catch up at the start (a loaded machine may leave it behind: not asserted)
        assert 0 < robot.now() - t_start <= wall_elapsed + MAX_LAG_S
        assert error < 3e-3
        robot.runner.check()
    finally:
        robot.disconnect()


def test_observed_rotation_vectors_stay_continuous_through_pi(tmp_path):
    """The tool points down, where |r| is near pi and raw rotation vectors flip sign: observations
    (what datasets record as state) must not jump."""
    from scipy.spatial.transform import Rotation

    robot = make(tmp_path, reference_mode="finite_difference", sim_cameras={}, telemetry_dir=None)
    robot.connect()
    try:
        start = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        start_rotation = Rotation.from_rotvec(start[3:])
        rotvecs, raw_rotvecs = [], []
        for k in range(60):  # tilt the tool about the base x axis by +-0.3 rad: |r| crosses pi
            target = start.copy()
            tilt = Rotation.from_rotvec([0.3 * np.sin(2 * np.pi * k / 60), 0.0, 0.0])
            target[3:] = (tilt * start_rotation).as_rotvec()
            robot.send_action(dict(zip(POSE_KEYS, target.tolist(), strict=True)))
            observation = robot.get_observation()
            rotvecs.append([observation[key] for key in POSE_KEYS[3:]])
            raw_rotvecs.append(robot.driver.read_state().tcp_pose[3:])
    finally:
        robot.disconnect()
    rotvecs, raw_rotvecs = np.array(rotvecs), np.array(raw_rotvecs)
    # The same rotations (read one tick apart), only on a continuous branch: a flip would differ by ~2.
    np.testing.assert_allclose(
        Rotation.from_rotvec(rotvecs).as_matrix(), Rotation.from_rotvec(raw_rotvecs).as_matrix(), atol=0.02
    )
    assert np.max(np.linalg.norm(np.diff(raw_rotvecs, axis=0), axis=1)) > 3.0  # the raw poses do flip
    assert np.max(np.linalg.norm(np.diff(rotvecs, axis=0), axis=1)) < 0.2


@pytest.mark.parametrize("mode", ["position", "finite_difference", "spline"])
def test_all_zero_first_action_holds_the_measured_pose(tmp_path, mode, caplog):
    """RTC's zero-padded prefix before any accepted action: the robot holds where it is (not the base
    origin), says so once, and a real action afterwards moves it."""
    robot = make(tmp_path, reference_mode=mode, sim_cameras={}, telemetry_dir=None)
    robot.connect()
    zero = {**dict.fromkeys(POSE_KEYS, 0.0), GRIPPER_KEY: 0.0}
    try:
        start = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        with caplog.at_level("INFO", logger="lerobot_ff.robots.ur_ff.ur_ff"):
            accepted = [robot.send_action(zero) for _ in range(60)]  # 2 s of simulated time
        held = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        assert np.linalg.norm(held[:3] - start[:3]) < 1e-3
        assert np.linalg.norm(held[3:] - start[3:]) < 1e-3
        assert all(a == accepted[0] for a in accepted) and GRIPPER_KEY not in accepted[0]
        held_target = np.array([accepted[0][key] for key in POSE_KEYS])
        np.testing.assert_allclose(held_target[:3], start[:3], atol=1e-6)
        assert rotation_angle(held_target[3:], start[3:]) < 1e-6  # spline mode may store r + 2 pi k
        notes = [r for r in caplog.records if "all-zero pose" in r.getMessage()]
        assert len(notes) == 1
        target = start.copy()
        target[2] += 0.02
        for _ in range(30):
            last = robot.send_action(dict(zip(POSE_KEYS, target.tolist(), strict=True)))
        assert robot.send_action(zero) == last  # after an action, a zero pose repeats it
        reached = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        assert np.linalg.norm(reached[:3] - target[:3]) < 3e-3
    finally:
        robot.disconnect()


def test_an_all_zero_stream_pose_is_no_sample(tmp_path, caplog):
    """Stream mode: an all-zero feed_stream pose is dropped (it was clipped onto the box corner with the
    tool flipped and drove the gripper into the fixture, 132.9 N, in the fuzz benchmark); zeros alone
    let the stream go stale and the robot rests where it was, and a real sample moves it again."""
    robot = make(tmp_path, reference_mode="stream", sim_cameras={}, telemetry_dir=None)
    robot.connect()
    zero = np.zeros(6)
    try:
        start = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        with caplog.at_level("INFO", logger="lerobot_ff.robots.ur_ff.ur_ff"):
            for _ in range(60):  # 2 s of simulated time
                robot.feed_stream(None, zero)
                robot.send_action({GRIPPER_KEY: 0.0})
        held = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        assert np.linalg.norm(held[:3] - start[:3]) < 1e-3
        assert rotation_angle(held[3:], start[3:]) < 1e-3
        assert len([r for r in caplog.records if "all-zero stream pose" in r.getMessage()]) == 1
        target = start.copy()
        target[2] += 0.02
        for _ in range(30):
            robot.feed_stream(None, target)
            robot.feed_stream(None, zero)  # interleaved zeros change nothing
            robot.send_action({GRIPPER_KEY: 0.0})
        reached = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        assert np.linalg.norm(reached[:3] - target[:3]) < 3e-3
    finally:
        robot.disconnect()


def test_lock_step_spline_at_500_hz_appends_every_control_point(tmp_path, caplog):
    """One action per control tick (action_fps = control rate): each of 3,000 control points is a knot
    of its own. The float driver clock used to put 1 in 3,000 a hair before its knot, where it
    replaced its predecessor instead (issue 11 point 6)."""
    robot = make(tmp_path, reference_mode="spline", action_fps=500.0, sim_cameras={}, telemetry_dir=None)
    robot.connect()
    try:
        start = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        stored = []
        with caplog.at_level("WARNING"):
            for k in range(3000):  # 6 s: a slow 2 cm sway in x
                target = start.copy()
                target[0] += 0.02 * np.sin(2 * np.pi * k / 3000)
                accepted = robot.send_action(dict(zip(POSE_KEYS, target.tolist(), strict=True)))
                stored.append([accepted[key] for key in POSE_KEYS])
        spline = robot.loop.reference.spline
        assert spline.last_index == spline.lookahead - 1 + 3000  # every point appended, none replaced
        assert not [r for r in caplog.records if "arrive faster than action_fps" in r.getMessage()]
        np.testing.assert_allclose(spline.point(spline.last_index), stored[-1])
    finally:
        robot.disconnect()


def test_a_period_without_an_action_runs_the_control_ticks_on_the_same_grid(tmp_path):
    """``step_without_action`` advances one action period as ``send_action`` does (lerobot-rollout
    sends nothing while the policy has no action): the reference runs on, goes stale after 0.5 s and
    the robot rests; the ticks of sent and idle periods add up to one grid of 1/15 s periods."""
    robot = make(
        tmp_path, reference_mode="finite_difference", action_fps=15.0, sim_cameras={}, telemetry_dir=None
    )
    robot.connect()
    try:
        start = np.array([robot.get_observation()[key] for key in POSE_KEYS])
        t_start = robot.now()
        target = start.copy()
        for k in range(1, 6):  # 5 periods at 3 cm/s in y
            target[1] = start[1] + 0.002 * k
            robot.send_action(dict(zip(POSE_KEYS, target.tolist(), strict=True)))
        assert robot.loop.snapshot().tcp_twist[1] > 0.01  # moving
        for _ in range(15):  # 1 s without an action
            robot.step_without_action()
        assert round((robot.now() - t_start) * 500) == int(20 * 500 / 15)  # 666 ticks: one grid
        rows = robot.loop.telemetry_since(t_start + 5 / 15 + 0.55)
        assert len(rows["t"]) > 100 and np.all(rows["limit_flags"] & Limit.STALE)  # stale: commanded to rest
        assert np.abs(robot.loop.snapshot().tcp_twist[:3]).max() < 1e-3  # at rest
        target[1] += 0.01
        robot.send_action(dict(zip(POSE_KEYS, target.tolist(), strict=True)))  # restarts the reference
        assert round((robot.now() - t_start) * 500) == int(21 * 500 / 15)
        assert not np.any(robot.loop.telemetry_since(robot.now() - 0.02)["limit_flags"] & Limit.STALE)
    finally:
        robot.disconnect()


def test_a_period_without_an_action_is_refused_in_real_time(tmp_path):
    robot = make(tmp_path, sim_realtime=True, sim_cameras={}, telemetry_dir=None)
    robot.connect()
    try:
        with pytest.raises(RuntimeError, match="lock-step"):
            robot.step_without_action()
    finally:
        robot.disconnect()


def test_environment_state_is_the_cubes_pose_and_off_by_default(tmp_path):
    from lerobot_ff.contracts import ENVIRONMENT_STATE_KEYS

    assert not set(ENVIRONMENT_STATE_KEYS) & set(make(tmp_path).observation_features)
    robot = make(tmp_path, sim_environment_state=True, sim_cameras={})
    assert list(robot.observation_features)[-6:] == list(ENVIRONMENT_STATE_KEYS)
    robot.connect()
    try:
        observation = robot.get_observation()
        cube = np.array([observation[key] for key in ENVIRONMENT_STATE_KEYS])
        truth = robot.driver.cube_pose()
        assert np.allclose(cube[:3], truth[:3])
        assert rotation_angle(cube[3:], truth[3:]) < 1e-9
        assert 0.0 < cube[2] < 0.1  # resting on the table, not a placeholder
        moved = truth[:3] + [0.05, -0.03, 0.0]
        robot.driver.place_cube(moved)
        observation = robot.get_observation()
        assert np.allclose([observation[key] for key in ENVIRONMENT_STATE_KEYS[:3]], moved)
    finally:
        robot.disconnect()


def test_environment_state_is_refused_on_hardware():
    with pytest.raises(ValueError, match="sim_environment_state needs backend 'mujoco'"):
        UrFfConfig(backend="rtde", sim_environment_state=True)


@pytest.mark.parametrize("mode", ["position", "finite_difference", "spline"])
def test_an_orientation_step_settles_without_a_rotational_oscillation(mode):
    """A 0.1 rad turn of the target (one action) must come to rest. speedL ramps the rotation at its
    one acceleration; given the linear limit (5) it lagged commands changing at up to 15 rad/s^2 and
    the rotational admittance swung on at the 1.5 rad/s speed limit (~1.75 Hz) for good."""
    from lerobot_ff.control.telemetry import TelemetryLog

    robot = sim_robot(reference_mode=mode, action_fps=15.0, sim_cameras={}, telemetry_dir=None)
    robot.connect()
    try:
        target = pose_of(robot.get_observation())
        target[3:] = (Rotation.from_rotvec([0.1, 0.0, 0.0]) * Rotation.from_rotvec(target[3:])).as_rotvec()
        robot.loop.swap_telemetry(TelemetryLog())
        for _ in range(15 * 4):  # 4 s
            robot.send_action(pose_action(target, 0.0))
        rows = robot.loop.swap_telemetry(TelemetryLog()).arrays()
        last_second = rows["command"][-500:, 3:]
        assert np.linalg.norm(last_second, axis=1).max() < 1e-3, "the rotation still moves after 3 s"
        assert not np.any(rows["limit_flags"][-500:]), "limits still shape the command after 3 s"
        assert rotation_angle(pose_of(robot.get_observation())[3:], target[3:]) < 2e-3
    finally:
        robot.disconnect()


OLD_FUZZ_BOX = {"workspace_min_m": [-0.35, 0.30, 0.15], "workspace_max_m": [0.05, 0.65, 0.45]}
"""m: the fuzz box before issue 11.2's fix; the arm cannot reach its far high corner and left it."""


def test_a_box_the_arm_cannot_follow_is_refused_at_connect():
    robot = sim_robot(workspace_reach_check="error", **OLD_FUZZ_BOX)
    with pytest.raises(
        WorkspaceReachError, match=r"1 of 27 points out of reach \(\(-0\.350, 0\.650, 0\.450\) m\)"
    ):
        robot.connect()
    assert not robot.is_connected
    inside = sim_robot(
        workspace_reach_check="error", workspace_min_m=[-0.35, 0.30, 0.15], workspace_max_m=[0.05, 0.55, 0.40]
    )
    inside.connect()  # the fuzz box now: reachable, and followable at 0.5 m/s
    inside.disconnect()


def test_a_box_the_arm_cannot_follow_is_warned_about_once(caplog):
    box = {"workspace_min_m": [-0.36, 0.30, 0.15], "workspace_max_m": [0.05, 0.66, 0.45]}  # this test's own
    with caplog.at_level(logging.WARNING, logger="lerobot_ff.robots.ur_ff.reach_check"):
        for _ in range(2):
            robot = sim_robot(**box)  # workspace_reach_check="warn" is the default
            robot.connect()
            robot.disconnect()
    warnings = [r.getMessage() for r in caplog.records if r.name == "lerobot_ff.robots.ur_ff.reach_check"]
    assert len(warnings) == 1, warnings
    assert "out of reach" in warnings[0] and "speed limit" in warnings[0] and "joint 2" in warnings[0]
