"""Gravity compensation of the OMY-L100: the torques against MuJoCo, the currents on the fake bus.

The fake bus stores what the leader writes (Operating_Mode, Torque_Enable, Goal_Current) and turns
Goal_Current by each motor's Drive_Mode reverse bit, so the tests see the current on the shaft.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lerobot_ff.teleoperators.omy_l100 import OmyL100
from lerobot_ff.teleoperators.omy_l100.bus import ARM_JOINTS, MOTOR_MODELS
from lerobot_ff.teleoperators.omy_l100.gravity import TORQUE_CONSTANTS_NM_PER_A, goal_currents
from lerobot_ff.teleoperators.omy_l100.kinematics import (
    HANDLE_TCP_OFFSET_M,
    JOINT_AXES,
    JOINT_ORIGINS_M,
    LINK_COMS_M,
    LINK_MASSES_KG,
    gravity_torques,
)
from tests.fakes.fake_dynamixel import (
    ADDR_GOAL_CURRENT,
    ADDR_OPERATING_MODE,
    ADDR_TORQUE_ENABLE,
    INST_SYNC_WRITE,
)
from tests.helpers.omy_l100 import Q_A, FakeArm, calibrated_config

RNG = np.random.default_rng(11)
# e-Manual figures the expected currents are built from (N·m/A, A per unit): XH540-W150 joints 1-3
# (stall 7.1 N·m at 12.0 V, 4.9 A), XC330-T288 joints 4-6 (stall 1.00 N·m at 0.88 A).
KT = np.array([7.1 / 4.9] * 3 + [1.00 / 0.88] * 3)
UNIT_A = np.array([2.69e-3] * 3 + [1.0e-3] * 3)


def _mjcf_with_inertials() -> str:
    """The chain as nested MuJoCo bodies carrying the URDF's masses at its centres of mass; the
    trigger (link7) welded to link6 at the handle point."""

    def inertial(i: int) -> str:
        com = LINK_COMS_M[i]
        return f'<inertial pos="{com[0]} {com[1]} {com[2]}" mass="{LINK_MASSES_KG[i]}" diaginertia="1e-5 1e-5 1e-5"/>'

    offset = HANDLE_TCP_OFFSET_M
    xml = f'<body pos="{offset[0]} {offset[1]} {offset[2]}">{inertial(6)}</body>'
    for i in range(5, -1, -1):
        origin, axis = JOINT_ORIGINS_M[i], JOINT_AXES[i]
        xml = (
            f'<body pos="{origin[0]} {origin[1]} {origin[2]}">{inertial(i)}'
            f'<joint type="hinge" axis="{axis[0]} {axis[1]} {axis[2]}"/>{xml}</body>'
        )
    return f'<mujoco><option gravity="0 0 -9.81"/><worldbody>{xml}</worldbody></mujoco>'


def test_gravity_torques_match_mujoco_bias_forces():
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(_mjcf_with_inertials())
    data = mujoco.MjData(model)
    assert model.body_mass.sum() == pytest.approx(LINK_MASSES_KG.sum())
    for _ in range(50):
        q = RNG.uniform(-math.pi, math.pi, 6)
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(gravity_torques(q), data.qfrc_bias, rtol=1e-9, atol=1e-12)


def test_gravity_torques_known_poses_and_bad_input():
    # Upright, only the small COM offsets load the joints; joint 1 (vertical axis) never carries weight.
    assert np.all(np.abs(gravity_torques(np.zeros(6))) < 0.01)
    tipped = gravity_torques([0.3, math.pi / 2, 0.0, 0.0, 0.0, 0.0])
    assert tipped[0] == pytest.approx(0.0, abs=1e-12)
    # Arm horizontal towards +x: joint 2 holds everything beyond it, pushing back about -y.
    assert -2.0 < tipped[1] < -1.5
    with pytest.raises(ValueError, match="6 finite joint angles"):
        gravity_torques(np.zeros(5))


def test_goal_currents_convert_clip_and_round():
    currents = goal_currents(
        np.array([1.0, -3.0, 0.01]), np.array([2.0, 2.0, 1.0]), np.array([1e-3, 1e-3, 1e-3]), 1.0
    )
    np.testing.assert_array_equal(currents, [500, -1000, 10])
    assert currents.dtype == np.int64


def test_torque_constants_are_each_models_own_stall_ratio():
    np.testing.assert_allclose(TORQUE_CONSTANTS_NM_PER_A, [1.449] * 3 + [1.136] * 3, atol=5e-4)


def _gravity_leader(monkeypatch, tmp_path, arm, **overrides) -> OmyL100:
    teleop = OmyL100(calibrated_config(monkeypatch, tmp_path, arm, gravity_compensation=True, **overrides))
    teleop.connect()
    teleop.stream.stop()
    return teleop


def _shaft_torques(fake_bus) -> np.ndarray:
    """Torque (6,) N·m the arm motors apply, in the URDF sign convention (FakeArm's shaft directions)."""
    shaft = [fake_bus.motors[MOTOR_MODELS[j][0]].shaft_current() for j in ARM_JOINTS]
    return np.array([FakeArm.DIRECTION[j] for j in ARM_JOINTS]) * shaft * UNIT_A * KT


def _goal_current_writes(fake_bus) -> int:
    return sum(
        1
        for inst, _, addr in fake_bus.instructions
        if inst == INST_SYNC_WRITE and addr == ADDR_GOAL_CURRENT[0]
    )


def test_gravity_compensation_holds_the_arm_pose(monkeypatch, tmp_path, fake_bus, arm):
    teleop = _gravity_leader(monkeypatch, tmp_path, arm)
    try:
        motors = fake_bus.motors
        assert [motors[i].get(ADDR_OPERATING_MODE) for i in range(1, 7)] == [0] * 6  # current control
        assert all(motors[i].torque_enabled for i in range(1, 8))
        assert motors[7].get(ADDR_OPERATING_MODE) == 5  # the trigger is still a spring
        q = Q_A + np.array([0.1, 0.3, -0.4, 0.2, -0.5, 0.6])
        arm.set(q)
        writes = _goal_current_writes(fake_bus)
        sample = teleop.stream.sample_once(t=0.0)
        assert _goal_current_writes(fake_bus) == writes + 1  # one sync write per read cycle
        torques = gravity_torques(sample.joints_rad)
        goal = [motors[MOTOR_MODELS[j][0]].get(ADDR_GOAL_CURRENT, signed=True) for j in ARM_JOINTS]
        np.testing.assert_allclose(goal, torques / KT / UNIT_A, atol=1.0)  # within one unit
        assert np.abs(goal).max() > 100  # a pose that loads the shoulder
        # On the shafts (Drive_Mode reverse on 2, 4, 6) the torques are the URDF-convention ones.
        np.testing.assert_allclose(_shaft_torques(fake_bus), gravity_torques(q), atol=2 * (UNIT_A * KT).max())
    finally:
        teleop.disconnect()
    assert not any(m.get(ADDR_TORQUE_ENABLE) for m in fake_bus.motors.values())


def test_gravity_currents_are_scaled_and_clipped(monkeypatch, tmp_path, fake_bus, arm):
    teleop = _gravity_leader(
        monkeypatch, tmp_path, arm, gravity_compensation_scale=0.5, gravity_current_limit_a=0.1
    )
    try:
        q = np.array([0.0, math.pi / 2, 0.0, 0.0, 0.0, 0.0])
        expected = np.clip(0.5 * gravity_torques(q) / KT, -0.1, 0.1) / UNIT_A
        np.testing.assert_allclose(teleop.gravity.currents(q), expected, atol=0.5)
        assert teleop.gravity.currents(q)[1] == -round(0.1 / 2.69e-3)  # the shoulder at the limit
    finally:
        teleop.disconnect()


def test_stale_stream_switches_all_torque_off(monkeypatch, tmp_path, fake_bus, arm):
    teleop = _gravity_leader(monkeypatch, tmp_path, arm)
    try:
        good = teleop.stream.sample_once(t=0.0)
        fake_bus.corrupt_sync_reads = 1000
        t = 0.0
        while not teleop.stream.is_stale:
            t += 0.01
            teleop.stream.sample_once(t=t)
            assert t < 1.0
        assert not any(m.torque_enabled for m in fake_bus.motors.values())
        fake_bus.corrupt_sync_reads = 0
        writes = _goal_current_writes(fake_bus)
        assert (
            teleop.stream.sample_once(t=t + 0.01).seq == good.seq + 1
        )  # reads recover, the arm stays passive
        assert _goal_current_writes(fake_bus) == writes
        assert not any(m.torque_enabled for m in fake_bus.motors.values())
    finally:
        teleop.disconnect()


def test_a_failed_goal_current_write_switches_all_torque_off(monkeypatch, tmp_path, fake_bus, arm, caplog):
    teleop = _gravity_leader(monkeypatch, tmp_path, arm)
    try:
        fake_bus.failed_sync_writes = 1
        assert teleop.stream.sample_once(t=0.0) is not None  # the sample itself is good
        assert not any(m.torque_enabled for m in fake_bus.motors.values())
        assert "gravity compensation off" in caplog.text
    finally:
        teleop.disconnect()


def test_without_gravity_compensation_the_arm_stays_passive(calibrated, fake_bus, arm):
    teleop = OmyL100(calibrated)
    teleop.connect()
    try:
        teleop.stream.stop()
        teleop.stream.sample_once(t=0.0)
        assert [fake_bus.motors[i].get(ADDR_OPERATING_MODE) for i in range(1, 7)] == [4] * 6
        assert not any(fake_bus.motors[i].torque_enabled for i in range(1, 7))
        assert _goal_current_writes(fake_bus) == 0
    finally:
        teleop.disconnect()
