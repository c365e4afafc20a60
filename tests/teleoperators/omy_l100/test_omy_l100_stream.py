"""The leader as a stream: velocity of a scripted motion, the sampling thread's rate, decimation,
and LeRobot's ``teleop_loop`` driving ``ur_ff`` (fake ur_rtde) in ``stream`` reference mode."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from lerobot_ff import rendezvous
from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.teleoperators.omy_l100 import OmyL100
from lerobot_ff.teleoperators.omy_l100.kinematics import handle_pose
from lerobot_ff.teleoperators.omy_l100.mapping import map_to_robot
from lerobot_ff.trajectory.so3 import rotvec_difference
from tests.fakes.fake_rtde import START_POSE
from tests.helpers.omy_l100 import Q_A, calibrated_config

AMPLITUDE_RAD = np.array([0.4, 0.3, -0.4, 0.0, 0.6, 0.0])
FREQUENCY_HZ = 1.0


def _scripted_q(t: float) -> np.ndarray:
    return Q_A + AMPLITUDE_RAD * math.sin(2 * math.pi * FREQUENCY_HZ * t)


def _true_twist(leader: OmyL100, t: float, h: float = 1e-5) -> np.ndarray:
    """Twist of the mapped handle pose along the (unquantised) script: central differences."""
    before, after = (
        map_to_robot(handle_pose(_scripted_q(t + s)), leader.base_pose, leader.tool_rotvec) for s in (-h, h)
    )
    return np.concatenate(
        [(after[:3] - before[:3]) / (2 * h), rotvec_difference(after[3:], before[3:]) / (2 * h)]
    )


def test_velocity_of_a_scripted_joint_motion(leader, arm):
    """1 kHz reads of a 1 Hz multi-joint motion (4096-tick encoders): the filtered finite difference
    equals the true twist delayed by the first-order filter's time constant."""
    tau = 1.0 / (2 * math.pi * leader.config.velocity_cutoff_hz)
    measured, expected, undelayed = [], [], []
    for k in range(2000):
        t = k * 0.001
        arm.set(_scripted_q(t))
        sample = leader.stream.sample_once(t=t)
        if t >= 1.0:  # past the filter's start-up
            measured.append(sample.twist)
            expected.append(_true_twist(leader, t - tau))
            undelayed.append(_true_twist(leader, t))
    measured, expected, undelayed = map(np.array, (measured, expected, undelayed))
    for part in (slice(0, 3), slice(3, 6)):
        scale = np.sqrt(np.mean(expected[:, part] ** 2))
        error = np.sqrt(np.mean((measured[:, part] - expected[:, part]) ** 2))
        error_undelayed = np.sqrt(np.mean((measured[:, part] - undelayed[:, part]) ** 2))
        assert error < 0.06 * scale, (error, scale)  # encoder quantisation noise, ~4 %
        assert error < 0.8 * error_undelayed  # the remaining lag is the filter's, as documented


def test_translation_scale_scales_the_twist(calibrated, arm):
    config = calibrated
    config.translation_scale = 0.25
    leader = OmyL100(config)
    leader.connect()
    leader.stream.stop()
    try:
        for k in range(1200):
            arm.set(_scripted_q(k * 0.001))
            sample = leader.stream.sample_once(t=k * 0.001)
        true = _true_twist(leader, 1.199 - 1.0 / (2 * math.pi * config.velocity_cutoff_hz))
        np.testing.assert_allclose(sample.twist[:3], 0.25 * true[:3], atol=0.03 * np.linalg.norm(true[:3]))
        np.testing.assert_allclose(sample.twist[3:], true[3:], atol=0.08 * np.linalg.norm(true[3:]))
    finally:
        leader.disconnect()


def test_sampling_thread_reports_its_rate_on_the_fake_port(calibrated, fake_bus):
    """The thread reads as fast as the (fake) bus answers. The rate is Python + the SDK over an
    instant port, not the hardware rate (USB latency and 4 Mbps transfers are not modelled), and
    depends on the machine's load: printed, not asserted."""
    leader = OmyL100(calibrated)
    leader.connect()
    try:
        first = leader.stream.wait_for_sample(0)
        last = leader.stream.wait_for_sample(first.seq + 1000, timeout_s=20.0)
        rate = (last.seq - first.seq) / (last.t - first.t)
        print(f"\nOMY-L100 sampling rate against the fake port: {rate:.0f} Hz")
        assert leader.stream.rate_hz > 0.0
    finally:
        leader.disconnect()


def test_rate_hz_averages_the_good_reads(leader, fake_bus, arm):
    assert leader.stream.rate_hz == 0.0
    for k in range(11):  # 10 intervals of 2 ms
        leader.stream.sample_once(t=0.002 * k)
    fake_bus.corrupt_sync_reads = 1
    leader.stream.sample_once(t=0.021)  # a failed read is no sample
    assert leader.stream.rate_hz == pytest.approx(500.0)


class _Recorder:
    def __init__(self, pose):
        self.pose = np.asarray(pose, dtype=float)
        self.times: list[float] = []

    def get_observation(self):
        return dict(zip(POSE_KEYS, self.pose.tolist(), strict=True))

    def feed_stream(self, t, pose, gripper):
        self.times.append(self.now)


@pytest.mark.parametrize("stream_rate_hz", [5.0, 15.0, 60.0, 500.0])
def test_stream_is_decimated_to_the_study_rates(calibrated, arm, stream_rate_hz):
    calibrated.stream_rate_hz = stream_rate_hz
    leader = OmyL100(calibrated)
    leader.connect()
    leader.stream.stop()
    try:
        robot = _Recorder(map_to_robot(handle_pose(Q_A), leader.base_pose, leader.tool_rotvec))
        leader.attach(robot, stream=True)
        leader.stream.sample_once(t=0.0)
        leader.engage()
        for k in range(1, 2001):  # 2 s of reads at 1 kHz
            robot.now = k * 0.001
            arm.set(_scripted_q(k * 0.001))
            leader.stream.sample_once(t=k * 0.001)
    finally:
        leader.disconnect()
    assert len(robot.times) == pytest.approx(2.0 * stream_rate_hz, abs=1.0)
    assert np.max(np.diff(robot.times)) <= 1.0 / stream_rate_hz + 0.001


@pytest.mark.slow
@pytest.mark.parametrize("reference_mode", ["stream", "finite_difference"])
def test_lerobot_teleop_loop_drives_ur_ff(monkeypatch, tmp_path, arm, fake_ur, reference_mode):
    """LeRobot's own teleop loop with the leader and ur_ff on a fake UR: in ``stream`` mode the robot
    gets the leader's samples at the device rate, independent of the loop's fps; in
    ``finite_difference`` mode it follows get_action(). Either way the robot ends on the leader's target."""
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_teleoperate import teleop_loop

    from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig

    config = calibrated_config(
        monkeypatch, tmp_path, arm, calibration_robot_pose=START_POSE, stream_rate_hz=500.0
    )
    leader = OmyL100(config)
    # The loop in this process: what is tested is LeRobot's teleop loop and the leader's link to the
    # robot. Through the control process (rtde's default) the 500 Hz samples make two round trips
    # each; on the 2-core machine under the suite's load that run missed the target twice (0 and
    # 8 mm of 87 mm moved), as the in-thread run did at load 10. The stream through the control
    # process is tested in tests/robots/test_ur_ff_robot.py (``[process]``).
    robot = UrFf(
        UrFfConfig(
            robot_ip=fake_ur.hostname, reference_mode=reference_mode, action_fps=30.0, control_process=False
        )
    )
    fed = []
    if reference_mode == "stream":
        feed = robot.feed_stream
        monkeypatch.setattr(
            robot, "feed_stream", lambda t, pose, gripper: (fed.append(pose), feed(t, pose, gripper))
        )
    # The stock CLIs' order: teleoperator first; the rendezvous links the two on ur_ff.connect().
    leader.connect()
    robot.connect()

    stop = threading.Event()
    delta = np.array([0.25, -0.15, 0.2, 0.0, 0.3, 0.0])

    def operator():  # moves the handle for 0.6 s, then holds still
        start = time.perf_counter()
        while not stop.is_set():
            s = min((time.perf_counter() - start) / 0.6, 1.0)
            arm.set(Q_A + delta * (10 * s**3 - 15 * s**4 + 6 * s**5))
            stop.wait(0.001)

    hand = threading.Thread(target=operator)
    hand.start()
    try:
        processors = make_default_processors()
        teleop_loop(leader, robot, 30, *processors, duration=1.6)
        target = np.array([leader.get_action()[k] for k in POSE_KEYS])
        observed = np.array([robot.get_observation()[k] for k in POSE_KEYS])
    finally:
        stop.set()
        hand.join()
        leader.disconnect()
        robot.disconnect()
    assert leader not in rendezvous.teleoperators() and robot not in rendezvous.robots()  # both left
    moved = np.linalg.norm(target[:3] - np.array(START_POSE[:3]))
    assert moved > 0.03  # the leader's motion reached the robot's target
    assert np.linalg.norm(observed[:3] - target[:3]) < 0.1 * moved
    if reference_mode == "stream":
        assert len(fed) > 3 * 1.6 * 30  # device-rate samples, far more than the loop's 30 fps
