"""Gravity compensation of the OMY-L100: each read cycle, the currents that hold the arm's weight.

The holding torques come from the masses and centres of mass of ROBOTIS' URDF
(:func:`~lerobot_ff.teleoperators.omy_l100.kinematics.gravity_torques`); each arm motor gets
torque / torque constant as Goal_Current. The torque constant is the motor's stall torque over its
stall current (ROBOTIS e-Manual, specifications of each model):

- XH540-W150 (joints 1-3): 7.1 N·m at 12.0 V, 4.9 A, so 1.449 N·m/A
  (emanual.robotis.com/docs/en/dxl/x/xh540-w150/); Goal_Current unit 2.69 mA.
- XC330-T288 (joints 4-6): 1.00 N·m at 0.88 A, so 1.136 N·m/A
  (emanual.robotis.com/docs/en/dxl/x/xc330-t288/); Goal_Current unit 1.0 mA.

A stall ratio is only a first approximation: torque is not linear in current over the range, and the
XC330 measures its current on the input (supply) side rather than in the motor windings, so its
current readings and current-based control are not linear in output torque. The scale
``gravity_compensation_scale`` is the knob for what the ratio gets wrong.
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from lerobot_ff.teleoperators.omy_l100.bus import ARM_JOINTS, MOTOR_MODELS, read_joints
from lerobot_ff.teleoperators.omy_l100.config_omy_l100 import OmyL100Config
from lerobot_ff.teleoperators.omy_l100.kinematics import gravity_torques

logger = logging.getLogger(__name__)

# (torque constant N·m/A, Goal_Current unit A) by model; see the module docstring for the sources.
MOTOR_CURRENT = {"xh540-w150": (7.1 / 4.9, 2.69e-3), "xc330-t288": (1.00 / 0.88, 1.0e-3)}
TORQUE_CONSTANTS_NM_PER_A = np.array([MOTOR_CURRENT[MOTOR_MODELS[j][1]][0] for j in ARM_JOINTS])
CURRENT_UNITS_A = np.array([MOTOR_CURRENT[MOTOR_MODELS[j][1]][1] for j in ARM_JOINTS])


def goal_currents(
    torques_nm: np.ndarray,
    torque_constants_nm_per_a: np.ndarray,
    units_a: np.ndarray,
    limit_a: float,
) -> np.ndarray:
    """Goal_Current values (int64, the motors' units ``units_a`` A) for joint torques (n,) N·m: torque /
    torque constant (N·m/A), clipped to +-``limit_a`` A, rounded. Signs follow the joint angles: a
    Dynamixel's Drive_Mode reverse bit turns Goal_Current the way it turns Present_Position."""
    currents_a = np.clip(np.asarray(torques_nm, dtype=float) / torque_constants_nm_per_a, -limit_a, limit_a)
    return np.rint(currents_a / units_a).astype(np.int64)


class GravityCompensation:
    """Joints 1-6 in current control mode with torque on, Goal_Current written every read cycle.

    Any fault switches the torque of every motor off (:meth:`off`): the arm goes limp.
    """

    def __init__(self, config: OmyL100Config, name: str):
        self.config = config
        self.name = name
        self.bus: Any = None
        self.active = False
        self._current_limits: np.ndarray | None = None  # (6,) the arm motors' Current_Limit (units)

    def currents(self, joints_rad: np.ndarray) -> np.ndarray:
        """Goal_Current (6,) in each arm motor's units that holds the arm at ``joints_rad`` (6,) rad
        (times ``gravity_compensation_scale``), clipped to ``gravity_current_limit_a`` and to the
        motors' Current_Limit."""
        currents = goal_currents(
            self.config.gravity_compensation_scale * gravity_torques(joints_rad),
            TORQUE_CONSTANTS_NM_PER_A,
            CURRENT_UNITS_A,
            self.config.gravity_current_limit_a,
        )
        return np.clip(currents, -self._current_limits, self._current_limits)

    def start(self, bus: Any) -> None:
        """Command the holding currents of the present pose, then switch the arm's torque on (the
        arm motors must be in current control mode)."""
        self.bus = bus
        limits = bus.sync_read("Current_Limit", list(ARM_JOINTS), normalize=False)
        self._current_limits = np.array([limits[j] for j in ARM_JOINTS])
        self._write(read_joints(bus))
        bus.enable_torque(list(ARM_JOINTS))
        self.active = True
        logger.info(f"{self.name}: gravity compensation on (scale {self.config.gravity_compensation_scale})")

    def hold(self, joints_rad: np.ndarray) -> None:
        """One read cycle's currents (nothing when off); a failed write switches all torque off."""
        if not self.active:
            return
        try:
            self._write(joints_rad)
        except (ConnectionError, RuntimeError) as e:
            self.off(f"writing Goal_Current failed ({e})")

    def off(self, reason: str) -> None:
        """Torque off on every motor, each tried on its own (5 retries); logged with ``reason``."""
        if not self.active:
            return
        self.active = False
        logger.warning(
            f"{self.name}: {reason}: gravity compensation off, torque off on all motors (reconnect to resume)"
        )
        for motor in self.bus.motors:
            try:
                self.bus.disable_torque(motor, num_retry=5)
            except (ConnectionError, RuntimeError) as e:
                logger.error(f"{self.name}: could not switch {motor}'s torque off: {e}")

    def _write(self, joints_rad: np.ndarray) -> None:
        currents = self.currents(joints_rad)
        self.bus.sync_write("Goal_Current", dict(zip(ARM_JOINTS, currents.tolist(), strict=True)))
