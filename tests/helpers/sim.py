"""Simulation test helpers: the fixture's geometry without a MuJoCo model, stepping a driver, and
the moves of the physics tests (servoing the TCP, grasping the cube, dropping it over the hole)."""

from __future__ import annotations

import numpy as np

from lerobot_ff.sim.scene import HoleGeometry

# The cube-in-hole fixture's dimensions in the MJCF (m); tests/sim/test_sim_physics.py checks them
# against the loaded model.
FIXTURE_DIMENSIONS_M = {
    "half_width": 0.0205,
    "chamfer": 0.001,
    "top_z": 0.15,
    "bottom_z": 0.13,
    "cube_half": 0.02,
    "plate_half": 0.065,
}


def hole_at(x_m: float, y_m: float) -> HoleGeometry:
    """The fixture's hole, centred at (x_m, y_m) in the base frame."""
    return HoleGeometry(centre=(x_m, y_m), **FIXTURE_DIMENSIONS_M)


def advance(driver, seconds: float) -> None:
    """Step a lock-step driver (``MujocoDriver``) through ``seconds`` of simulated time, period by period."""
    for _ in range(round(seconds / driver.period_s)):
        driver.wait_period(driver.init_period())


def servo_to(driver, pose: np.ndarray, seconds: float) -> None:
    """servoL the TCP of a lock-step driver towards ``pose`` (6,) for ``seconds`` of simulated time."""
    for _ in range(round(seconds / driver.period_s)):
        driver.command_pose(pose, driver.period_s, lookahead_time=0.1, gain=300)
        driver.wait_period(driver.init_period())


def tool_down(yaw: float) -> np.ndarray:
    """Rotation vector (3,) of the tool pointing down, turned by ``yaw`` rad about the vertical."""
    return np.pi * np.array([np.cos(yaw / 2), np.sin(yaw / 2), 0.0])


def grasp_cube(driver) -> np.ndarray:
    """Pick the cube from the table (fingertips 22 mm above its bottom); returns the TCP pose."""
    cube = driver.cube_pose()
    rot = tool_down(cube[5])
    servo_to(driver, np.concatenate([cube[:3] + [0, 0, 0.08], rot]), 1.5)
    grasp = np.concatenate([cube[:3] + [0, 0, 0.002], rot])
    servo_to(driver, grasp, 1.0)
    driver.gripper.move(1.0)
    servo_to(driver, grasp, 0.6)
    return grasp


def drop_over_hole(driver, offset: float, yaw: float = 0.0) -> None:
    """Let the cube fall from 3 mm above the plate, ``offset`` m beside the hole axis along x and
    yawed ``yaw`` rad, and settle for 1.5 s."""
    hole = driver.hole
    driver.place_cube(
        np.array([hole.centre[0] + offset, hole.centre[1], hole.top_z + hole.cube_half + 0.003]), yaw
    )
    advance(driver, 1.5)
