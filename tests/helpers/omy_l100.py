"""The OMY-L100 leader's test helpers: a physical model of the arm on the fake Dynamixel bus
(tests/fakes/fake_dynamixel.py), test poses, and a calibration run on it."""

from __future__ import annotations

import math

import numpy as np

from lerobot_ff.teleoperators.omy_l100 import OmyL100, OmyL100Config
from lerobot_ff.teleoperators.omy_l100.bus import ARM_JOINTS, MOTOR_MODELS, TRIGGER
from tests.fakes.fake_dynamixel import ADDR_HOMING_OFFSET, FakeDynamixelBus

TICKS_PER_RAD = 4096 / (2 * math.pi)


class FakeArm:
    """How the leader's shafts sit: an arbitrary assembly offset per motor and the physical turning
    direction (joints 2, 4, 6 turn against the URDF axis, which their Drive_Mode reverse bit undoes).

    As shipped, each arm motor holds the Homing_Offset that makes the URDF zero read tick 2048 once
    the drive modes of ROBOTIS' set-up are written (its Drive_Mode itself is still the factory 0);
    the trigger holds none. :meth:`misalign` moves a joint's zero, as a motor swap or a wrong
    offset would.
    """

    SHAFT_AT_ZERO = {
        "joint1": 1000,
        "joint2": 3000,
        "joint3": 2100,
        "joint4": 700,
        "joint5": 3400,
        "joint6": 2500,
    }
    DIRECTION = {"joint1": 1, "joint2": -1, "joint3": 1, "joint4": -1, "joint5": 1, "joint6": -1}
    TRIGGER_OPEN, TRIGGER_TRAVEL = 1500, -900  # shaft ticks released, and released -> squeezed

    def __init__(self, bus: FakeDynamixelBus):
        self.bus = bus
        for name in ARM_JOINTS:
            factory_offset = 2048 - self.DIRECTION[name] * self.SHAFT_AT_ZERO[name]
            self.motor(name).put(ADDR_HOMING_OFFSET, factory_offset)

    def motor(self, name: str):
        return self.bus.motors[MOTOR_MODELS[name][0]]

    def set(self, q_rad, trigger: float = 0.0) -> None:
        """Put the arm at joint angles ``q_rad`` (6,) rad (URDF convention) and the trigger travel [0, 1]."""
        for name, angle in zip(ARM_JOINTS, q_rad, strict=True):
            self.motor(name).actual_ticks = round(
                self.SHAFT_AT_ZERO[name] + self.DIRECTION[name] * angle * TICKS_PER_RAD
            )
        self.motor(TRIGGER).actual_ticks = round(self.TRIGGER_OPEN + trigger * self.TRIGGER_TRAVEL)

    def misalign(self, **ticks: int) -> None:
        """Shift the zero of joints (name=ticks): they read that many ticks more than the URDF angle."""
        for name, shift in ticks.items():
            motor = self.motor(name)
            motor.put(ADDR_HOMING_OFFSET, motor.get(ADDR_HOMING_OFFSET, signed=True) + shift)


# Test poses (rad): A is aligned with the robot TCP in the calibration; B is A with joint 1 turned,
# a mostly horizontal stroke of the handle.
Q_ZERO = np.zeros(6)
Q_A = np.array([0.0, 0.6, 0.9, 0.5, 0.2, -0.3])
Q_B = Q_A + np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
ONE_TICK_RAD = 2 * math.pi / 4096


def make_config(tmp_path, **overrides) -> OmyL100Config:
    return OmyL100Config(port="/dev/ttyFAKE0", id="test_leader", calibration_dir=tmp_path, **overrides)


def answer_calibration_prompts(monkeypatch, arm: FakeArm, calibrate_zero: bool = False) -> list[str]:
    """Answer the calibration's prompts by moving the fake arm (the zero pose first with
    ``calibrate_zero``); returns the list the prompts are appended to."""
    steps = [lambda: arm.set(Q_A), lambda: arm.set(Q_B), lambda: arm.set(Q_B, trigger=1.0)]
    steps = iter([lambda: arm.set(Q_ZERO), *steps] if calibrate_zero else steps)
    prompts: list[str] = []

    def answer(prompt: str = "") -> str:
        prompts.append(prompt)
        next(steps)()
        return ""

    monkeypatch.setattr("builtins.input", answer)
    return prompts


def calibrate_with(monkeypatch, arm: FakeArm, teleop: OmyL100) -> list[str]:
    """Run ``teleop.calibrate()`` answering its prompts by moving the fake arm; returns the prompts."""
    prompts = answer_calibration_prompts(monkeypatch, arm, teleop.config.calibrate_zero)
    teleop.calibrate()
    return prompts


def calibrated_config(monkeypatch, tmp_path, arm: FakeArm, **overrides) -> OmyL100Config:
    """A config whose calibration file exists (written by a real calibration on the fake arm)."""
    config = make_config(tmp_path, **overrides)
    teleop = OmyL100(config)
    teleop.connect(calibrate=False)
    calibrate_with(monkeypatch, arm, teleop)
    teleop.disconnect()
    arm.set(Q_A)
    return config
