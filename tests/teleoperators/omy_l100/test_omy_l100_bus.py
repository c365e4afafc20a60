"""OMY-L100 on the fake Protocol 2.0 port: connect, faults, stale stream, clutch, disconnect.

The real ``DynamixelMotorsBus`` and ``dynamixel_sdk`` run above the fake serial port; the tests
drive read cycles with ``leader.stream.sample_once`` at chosen times (the thread is stopped) unless
they test the thread itself. The calibration and the EEPROM writes: test_omy_l100_calibration.py.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from lerobot_ff.contracts import ACTION_KEYS, POSE_KEYS
from lerobot_ff.teleoperators.omy_l100 import OmyL100
from lerobot_ff.teleoperators.omy_l100 import bus as omy_bus
from lerobot_ff.teleoperators.omy_l100.kinematics import handle_pose
from lerobot_ff.teleoperators.omy_l100.mapping import map_to_robot
from tests.fakes.fake_dynamixel import ADDR_TORQUE_ENABLE, INST_PING, omy_l100_motors
from tests.helpers.omy_l100 import ONE_TICK_RAD, Q_A, Q_B, FakeArm, make_config

ROBOT_POSE_A = np.array([0.4, 0.0, 0.3, np.pi, 0.0, 0.0])  # the config's calibration_robot_pose


class RecordingRobot:
    """The two things the leader asks of a robot: its TCP pose and ``feed_stream``."""

    def __init__(self, pose):
        self.pose = np.asarray(pose, dtype=float)
        self.fed: list[tuple[float | None, np.ndarray, float | None]] = []
        self.refuse = False

    def get_observation(self) -> dict[str, float]:
        return dict(zip(POSE_KEYS, self.pose.tolist(), strict=True))

    def feed_stream(self, t: float | None, pose: np.ndarray, gripper: float | None) -> None:
        if self.refuse:
            raise ValueError("feed_stream needs reference_mode='stream'")
        self.fed.append((t, pose.copy(), gripper))


def test_connect_pings_all_seven_and_configures_modes(calibrated, fake_bus, monkeypatch):
    monkeypatch.setattr("builtins.input", lambda *_: pytest.fail("a calibrated leader must not prompt"))
    teleop = OmyL100(calibrated)
    teleop.connect()
    try:
        pinged = sorted({i for inst, i, _ in fake_bus.instructions if inst == INST_PING})
        assert pinged == [1, 2, 3, 4, 5, 6, 7]
        motors = fake_bus.motors
        assert [motors[i].memory[11] for i in range(1, 7)] == [4] * 6  # extended position, passive
        assert not any(motors[i].torque_enabled for i in range(1, 7))
        trigger = motors[7]
        assert trigger.memory[11] == 5 and trigger.torque_enabled  # current-based position spring
        assert int.from_bytes(trigger.memory[116:120], "little") == FakeArm.TRIGGER_OPEN  # goal: released
        assert int.from_bytes(trigger.memory[102:104], "little") == calibrated.trigger_goal_current
        assert all(motors[i].memory[9] == 0 for i in motors)  # Return_Delay_Time 0
        assert set(teleop.action_features) == set(ACTION_KEYS)
        teleop.stream.wait_for_sample(5)
    finally:
        teleop.disconnect()


def test_missing_motor_error_lists_missing_and_found(tmp_path, fake_bus):
    del fake_bus.motors[5]
    teleop = OmyL100(make_config(tmp_path))
    with pytest.raises(ConnectionError) as info:
        teleop.connect()
    message = str(info.value)
    assert "Missing motor IDs" in message and "- 5 (expected model: 1220)" in message
    assert "Full found motor list" in message and "6: 1220" in message
    assert not teleop.is_connected  # the port was closed again
    fake_bus.motors.update({m.dxl_id: m for m in omy_l100_motors() if m.dxl_id == 5})
    teleop.connect(calibrate=False)  # and a retry after fixing the wiring works
    teleop.disconnect()


def test_wrong_model_error_names_the_motor(tmp_path, monkeypatch):
    from tests.fakes.fake_dynamixel import FakeDynamixelBus, FakeSerial

    bus = FakeDynamixelBus(omy_l100_motors(id7=1200))
    import serial

    monkeypatch.setattr(serial, "Serial", lambda port, baudrate, **kw: FakeSerial(bus, port, baudrate, **kw))
    with pytest.raises(ConnectionError, match=r"7 \(gripper\): expected 1210, found 1200"):
        OmyL100(make_config(tmp_path)).connect()


def test_motors_at_another_baudrate_are_not_found(tmp_path, fake_bus):
    for motor in fake_bus.motors.values():
        motor.baudrate = 1_000_000
    with pytest.raises(ConnectionError, match="4000000 bit/s"):
        OmyL100(make_config(tmp_path)).connect()


def test_intermittent_read_errors_keep_the_last_good_sample_flagged_stale(leader, fake_bus, arm):
    arm.set(Q_A)
    good = leader.stream.sample_once(t=0.0)
    arm.set(Q_B)  # the arm moves, but the next reads fail
    fake_bus.corrupt_sync_reads = 2
    fake_bus.silent_sync_reads = 1  # one read with no answer at all (SDK packet timeout)
    for t in (0.001, 0.002, 0.003):
        sample = leader.stream.sample_once(t=t)
        assert sample.stale and sample.seq == good.seq
        np.testing.assert_array_equal(sample.mapped_pose, good.mapped_pose)
    assert leader.stream.read_errors == 3 and not leader.stream.is_stale
    recovered = leader.stream.sample_once(t=0.004)
    assert not recovered.stale and recovered.seq == good.seq + 1
    np.testing.assert_allclose(recovered.joints_rad, Q_B, atol=ONE_TICK_RAD)


def test_stream_goes_stale_past_the_timeout_and_the_robot_holds(leader, fake_bus, arm):
    robot = RecordingRobot(ROBOT_POSE_A)
    leader.attach(robot, stream=True)
    arm.set(Q_A)
    leader.stream.sample_once(t=0.0)
    leader.engage()
    for k in range(1, 11):  # 10 ms of good samples, moving
        arm.set(Q_A + 0.002 * k)
        leader.stream.sample_once(t=0.001 * k)
    assert len(robot.fed) == 10
    last_target = robot.fed[-1][1]
    fake_bus.corrupt_sync_reads = 1000
    for k in range(11, 200):
        leader.stream.sample_once(t=0.001 * k)
        if leader.stream.is_stale:
            break
    assert 0.001 * k - 0.010 > leader.config.stale_timeout_s  # stale only past the timeout
    assert 0.001 * (k - 1) - 0.010 <= leader.config.stale_timeout_s
    assert not leader.clutch.engaged and len(robot.fed) == 10  # nothing fed while failing
    leader.attach(None)  # the robot is unreachable for the leader: get_action holds
    action = leader.get_action()
    np.testing.assert_allclose([action[k] for k in POSE_KEYS], last_target)
    # Reads recover with the handle elsewhere: re-engaging anchors at the robot's pose, no jump.
    fake_bus.corrupt_sync_reads = 0
    arm.set(Q_A + 0.05)
    leader.stream.sample_once(t=1.0)
    robot.pose = last_target
    leader.attach(robot, stream=True)
    action = leader.get_action()
    assert leader.clutch.engaged
    np.testing.assert_allclose([action[k] for k in POSE_KEYS], last_target)


def test_engage_refuses_far_and_get_action_holds_the_robot_pose(leader, arm, caplog):
    arm.set(Q_A)
    leader.stream.sample_once(t=0.0)
    far = ROBOT_POSE_A + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"refusing to engage: .*position 300 mm > 100 mm"):
        leader.engage(far)
    leader.attach(RecordingRobot(far))
    with caplog.at_level(logging.WARNING):
        action = leader.get_action()
    assert not leader.clutch.engaged and "refusing to engage" in caplog.text
    np.testing.assert_allclose([action[k] for k in POSE_KEYS], far)


def test_engaged_targets_follow_the_leader_relative_to_the_anchor(leader, arm):
    anchor = ROBOT_POSE_A + np.array([0.03, -0.02, 0.01, 0.0, 0.0, 0.0])
    leader.clutch.translation_scale = 0.5
    arm.set(Q_A)
    leader.stream.sample_once(t=0.0)
    leader.send_feedback(dict(zip(POSE_KEYS, anchor.tolist(), strict=True)))
    action = leader.get_action()
    assert leader.clutch.engaged
    np.testing.assert_allclose([action[k] for k in POSE_KEYS], anchor, atol=1e-12)
    arm.set(Q_B)
    sample = leader.stream.sample_once(t=0.01)
    moved = map_to_robot(handle_pose(sample.joints_rad), leader.base_pose, leader.tool_rotvec)
    at_engage = map_to_robot(handle_pose(Q_A), leader.base_pose, leader.tool_rotvec)
    np.testing.assert_allclose(sample.target[:3], anchor[:3] + 0.5 * (moved[:3] - at_engage[:3]), atol=2e-3)
    leader.disengage()
    assert leader.get_action()["x.pos"] == pytest.approx(sample.target[0])  # holds the last target


def test_get_action_needs_calibration(tmp_path, fake_bus):
    teleop = OmyL100(make_config(tmp_path))
    teleop.connect(calibrate=False)
    try:
        with pytest.raises(RuntimeError, match="not calibrated: run lerobot-calibrate"):
            teleop.get_action()
    finally:
        teleop.disconnect()


def test_feedback_is_validated(leader):
    with pytest.raises(ValueError, match=r"missing \['rz.pos'\]"):
        leader.send_feedback({k: 0.0 for k in POSE_KEYS[:5]})
    with pytest.raises(ValueError, match="finite"):
        leader.send_feedback({k: float("nan") for k in POSE_KEYS})
    with pytest.raises(ValueError, match=r"\['x.pos'\] must be a real number, got str"):
        leader.send_feedback({k: "0.1" for k in POSE_KEYS})


def test_latency_timer_other_than_1ms_warns(calibrated, fake_bus, monkeypatch, caplog):
    monkeypatch.setattr(omy_bus, "usb_latency_timer_ms", lambda port: 16)
    teleop = OmyL100(calibrated)
    with caplog.at_level(logging.WARNING):
        teleop.connect()
    teleop.disconnect()
    assert "latency timer of /dev/ttyFAKE0 is 16 ms, not 1 ms" in caplog.text


def test_disconnect_leaves_every_motor_without_torque(calibrated, fake_bus):
    teleop = OmyL100(calibrated)
    teleop.connect()
    teleop.stream.wait_for_sample(3)  # the sampling thread is running
    assert fake_bus.motors[7].torque_enabled
    teleop.disconnect()
    assert not teleop.is_connected
    assert not any(m.memory[ADDR_TORQUE_ENABLE[0]] for m in fake_bus.motors.values())


def test_a_robot_refusing_the_stream_stops_streaming_and_disengages(leader, arm, caplog):
    robot = RecordingRobot(ROBOT_POSE_A)
    leader.attach(robot, stream=True)
    arm.set(Q_A)
    leader.stream.sample_once(t=0.0)
    leader.engage()
    robot.refuse = True
    with caplog.at_level(logging.ERROR):
        leader.stream.sample_once(t=0.001)
    assert "refused a stream sample" in caplog.text and not leader.clutch.engaged
    robot.refuse = False
    leader.engage()
    leader.stream.sample_once(t=0.002)
    assert robot.fed == []  # streaming stays off until attached again
    with pytest.raises(ValueError, match="needs a robot with feed_stream"):
        leader.attach(object(), stream=True)
