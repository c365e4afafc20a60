"""OMY-L100 calibration on the fake port: the factory zero by default, the hand-held zero as an option,
the calibration file, and EEPROM items written only where they differ."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from lerobot_ff.teleoperators.omy_l100 import OmyL100
from lerobot_ff.teleoperators.omy_l100.bus import read_joints
from lerobot_ff.teleoperators.omy_l100.mapping import pose_distance
from tests.fakes.fake_dynamixel import (
    ADDR_CURRENT_LIMIT,
    ADDR_DRIVE_MODE,
    ADDR_HOMING_OFFSET,
    ADDR_OPERATING_MODE,
    ADDR_RETURN_DELAY_TIME,
)
from tests.helpers.omy_l100 import (
    ONE_TICK_RAD,
    Q_A,
    Q_B,
    FakeArm,
    answer_calibration_prompts,
    calibrate_with,
    calibrated_config,
    make_config,
)

ROBOT_POSE_A = np.array([0.4, 0.0, 0.3, np.pi, 0.0, 0.0])  # the config's calibration_robot_pose
Q_OTHER = np.array([0.3, -0.5, 1.2, -0.4, 0.8, 1.0])


def _homing_offset_writes(fake_bus) -> list[int]:
    return sorted(i for i, address in fake_bus.eeprom_writes() if address == ADDR_HOMING_OFFSET[0])


def test_factory_zero_reads_the_urdf_angles_with_nothing_written(monkeypatch, tmp_path, fake_bus, arm):
    teleop = OmyL100(make_config(tmp_path))
    teleop.connect(calibrate=False)  # no calibration file
    try:
        for q in (np.zeros(6), Q_A, Q_OTHER):
            arm.set(q)
            np.testing.assert_allclose(read_joints(teleop.bus), q, atol=ONE_TICK_RAD)
        prompts = calibrate_with(monkeypatch, arm, teleop)
    finally:
        teleop.disconnect()
    assert [p[:5] for p in prompts] == ["[1/3]", "[2/3]", "[3/3]"]  # no zero step
    assert _homing_offset_writes(fake_bus) == []
    stored = json.loads((tmp_path / "test_leader.json").read_text())
    assert stored["motors"] == {}  # the motors' own zero: nothing to hold them to
    assert stored["trigger_ticks"] == [FakeArm.TRIGGER_OPEN, FakeArm.TRIGGER_OPEN + FakeArm.TRIGGER_TRAVEL]


def test_calibration_maps_the_leader_onto_the_robot(calibrated, fake_bus, arm):
    teleop = OmyL100(calibrated)  # a new instance reads the file
    teleop.connect()
    teleop.stream.stop()
    try:
        for q in (Q_A, Q_B, Q_OTHER):
            arm.set(q, trigger=0.5)
            sample = teleop.stream.sample_once(t=0.0)
            np.testing.assert_allclose(sample.joints_rad, q, atol=ONE_TICK_RAD)
            assert sample.gripper == pytest.approx(0.5, abs=0.01)
        arm.set(Q_A, trigger=1.0)
        sample = teleop.stream.sample_once(t=0.0)
        assert sample.gripper == 1.0
        distance, angle = pose_distance(sample.mapped_pose, ROBOT_POSE_A)  # A was aligned with the robot
        assert distance < 2e-3 and angle < 5e-3
        arm.set(Q_B)
        stroke = teleop.stream.sample_once(t=0.0).mapped_pose[:3] - sample.mapped_pose[:3]
        assert stroke[0] > 0 and abs(stroke[1]) < 2e-3  # the stroke maps onto the robot's +x
    finally:
        teleop.disconnect()


def test_hand_held_zero_fixes_an_arm_whose_zero_is_off(monkeypatch, tmp_path, fake_bus, arm):
    arm.misalign(joint3=40, joint5=-25)
    teleop = OmyL100(make_config(tmp_path, calibrate_zero=True))
    teleop.connect(calibrate=False)
    try:
        arm.set(Q_A)
        assert abs(read_joints(teleop.bus)[2] - Q_A[2]) == pytest.approx(40 * ONE_TICK_RAD, abs=ONE_TICK_RAD)
        prompts = calibrate_with(monkeypatch, arm, teleop)
        for q in (Q_A, Q_OTHER):
            arm.set(q)
            np.testing.assert_allclose(read_joints(teleop.bus), q, atol=ONE_TICK_RAD)
    finally:
        teleop.disconnect()
    assert [p[:5] for p in prompts] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    assert _homing_offset_writes(fake_bus) == [3, 5]  # only the joints whose zero was off
    stored = json.loads((tmp_path / "test_leader.json").read_text())
    assert [stored["motors"][j]["drive_mode"] for j in ("joint1", "joint2", "joint4", "joint6")] == [
        0,
        1,
        1,
        1,
    ]


def test_a_lost_hand_held_zero_is_written_back(monkeypatch, tmp_path, fake_bus, arm):
    config = calibrated_config(monkeypatch, tmp_path, arm, calibrate_zero=True)
    for motor in fake_bus.motors.values():  # e.g. motors factory-reset
        motor.put(ADDR_HOMING_OFFSET, 0)
        motor.put(ADDR_DRIVE_MODE, 0)
    monkeypatch.setattr("builtins.input", lambda *_: pytest.fail("must not prompt when a file exists"))
    teleop = OmyL100(config)
    teleop.connect()
    teleop.stream.stop()
    try:
        assert teleop.is_calibrated
        np.testing.assert_allclose(teleop.stream.sample_once(t=0.0).joints_rad, Q_A, atol=ONE_TICK_RAD)
    finally:
        teleop.disconnect()


def test_first_connect_writes_only_the_settings_that_differ(tmp_path, fake_bus, arm):
    teleop = OmyL100(make_config(tmp_path))
    teleop.connect(calibrate=False)
    teleop.disconnect()
    expected = {(i, ADDR_RETURN_DELAY_TIME[0]) for i in range(1, 8)}  # factory 250 (500 us)
    expected |= {(i, ADDR_OPERATING_MODE[0]) for i in range(1, 8)}  # factory 3 (position control)
    expected |= {(i, ADDR_DRIVE_MODE[0]) for i in (2, 4, 6)}
    expected |= {(7, ADDR_CURRENT_LIMIT[0])}
    assert sorted(fake_bus.eeprom_writes()) == sorted(expected)


@pytest.mark.parametrize("gravity_compensation", [False, True])
def test_a_second_connect_writes_nothing_to_the_eeprom(
    monkeypatch, tmp_path, fake_bus, arm, gravity_compensation
):
    config = calibrated_config(monkeypatch, tmp_path, arm, gravity_compensation=gravity_compensation)
    for _ in range(2):
        fake_bus.instructions.clear()
        teleop = OmyL100(config)
        teleop.connect()
        teleop.stream.wait_for_sample(3)
        assert teleop.gravity.active == gravity_compensation
        teleop.disconnect()
        assert fake_bus.eeprom_writes() == []


def test_lerobot_calibrate_cli_runs_our_procedure(tmp_path, arm, monkeypatch):
    from lerobot.scripts import lerobot_calibrate

    prompts = answer_calibration_prompts(monkeypatch, arm, calibrate_zero=True)
    argv = ["lerobot-calibrate", "--teleop.type=omy_l100", "--teleop.port=/dev/ttyFAKE0"]
    argv += ["--teleop.id=cli_leader", f"--teleop.calibration_dir={tmp_path}", "--teleop.calibrate_zero=true"]
    monkeypatch.setattr(sys, "argv", argv)
    lerobot_calibrate.main()
    assert [p[:5] for p in prompts] == ["[1/4]", "[2/4]", "[3/4]", "[4/4]"]
    assert (tmp_path / "cli_leader.json").is_file()
    assert not any(m.torque_enabled for m in arm.bus.motors.values())  # lerobot-calibrate disconnects


def test_a_failing_calibration_closes_the_port(tmp_path, fake_bus, arm, monkeypatch):
    monkeypatch.setattr("builtins.input", lambda *_: "")  # nobody moves the arm or the trigger
    teleop = OmyL100(make_config(tmp_path))
    with pytest.raises(ValueError, match="the handle moved 0 mm"):
        teleop.connect()  # no calibration file: connect() calibrates, the stroke step sees no stroke
    assert not teleop.is_connected
    assert not any(m.torque_enabled for m in fake_bus.motors.values())


def test_a_calibration_file_without_trigger_ticks_loads(tmp_path, fake_bus):
    """Files written before the trigger's travel was stored: their zero step homed the released
    trigger to tick 2048, the squeezed end being the far end of its position limits."""
    motors = {
        name: {"id": i, "drive_mode": 0, "homing_offset": 0, "range_min": 0, "range_max": 4095}
        for i, name in enumerate(["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"], start=1)
    }
    motors["gripper"] = {"id": 7, "drive_mode": 0, "homing_offset": 548, "range_min": 1148, "range_max": 2048}
    stored = {"motors": motors, "base_pose": [0.1, 0, 0, 0, 0, 0.3], "tool_rotvec": [3.1, 0, 0]}
    (tmp_path / "test_leader.json").write_text(json.dumps(stored))
    teleop = OmyL100(make_config(tmp_path))
    assert teleop.trigger_ticks == (2048, 1148)
    np.testing.assert_allclose(teleop.base_pose, stored["base_pose"])
