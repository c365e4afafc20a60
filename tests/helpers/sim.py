"""Simulation test helpers: the fixture's geometry without a MuJoCo model, and stepping a driver."""

from __future__ import annotations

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
