"""lerobot-rollout's teardown (LeRobot's own: 50 Hz poses home for 3 s, then ``disconnect``) on the
``ur_ff`` robot over the fake ur_rtde pair, with the real control thread at 500 Hz."""

import logging

import numpy as np
import pytest
from lerobot.rollout.configs import BaseStrategyConfig
from lerobot.rollout.context import HardwareContext
from lerobot.rollout.robot_wrapper import ThreadSafeRobot
from lerobot.rollout.strategies.base import BaseStrategy
from scipy.spatial.transform import Rotation

from lerobot_ff.contracts import POSE_KEYS
from tests.helpers.robots import rtde_robot

RETURN_S, RETURN_HZ = 3.0, 50  # lerobot-rollout's teardown defaults
COALESCING = "arrive faster than action_fps"


@pytest.mark.parametrize(
    "mode, fps, feedforward_ratio, tolerance_m",
    [
        # Each knot takes the latest pose: the curve's velocity is the return's, and disconnect lets
        # the curve come to rest at the last pose.
        ("spline", 15.0, 1.0, 0.001),
        ("spline", 30.0, 1.0, 0.001),
        # Each 50 Hz target counts as one action period's motion: the velocity is 15/50 of the
        # return's, and the robot, a few mm behind its reference, stops there.
        ("finite_difference", 15.0, 15.0 / RETURN_HZ, 0.006),
    ],
)
def test_lerobot_rollout_teardown_brings_ur_ff_home(
    fake_ur, tmp_path, caplog, mode, fps, feedforward_ratio, tolerance_m
):
    # In-process, as test_tracks_a_ramp_with_finite_difference_feedforward: with the control process
    # (the rtde default) the fake controller answers each tick's RTDE calls over a socket from this
    # process, and on a loaded machine its ticks fall behind its plant's clock (load average 11-14:
    # the spline cases stopped 1.1-6.2 mm from home that way, 1.1-1.9 mm in-process; 1 mm allowed).
    robot = rtde_robot(fake_ur, tmp_path, reference_mode=mode, action_fps=fps, control_process=False)
    robot.connect()
    # Home as lerobot-rollout captured it at connect (every *.pos key); the tool is 10 cm and
    # 0.1 rad away from it now.
    home = {key: value for key, value in robot.get_observation().items() if key.endswith(".pos")}
    home["x.pos"] -= 0.08
    home["z.pos"] += 0.06
    home["rx.pos"] += 0.1
    target = np.array([home[key] for key in POSE_KEYS])
    hardware = HardwareContext(robot_wrapper=ThreadSafeRobot(robot), teleop=None, initial_position=home)
    with caplog.at_level(logging.WARNING):
        BaseStrategy(BaseStrategyConfig())._teardown_hardware(hardware)
    assert not robot.is_connected
    assert "Could not return" not in caplog.text
    stopped = fake_ur.plant.pose  # where the robot was left
    assert np.linalg.norm(stopped[:3] - target[:3]) < tolerance_m
    turn = Rotation.from_rotvec(stopped[3:]) * Rotation.from_rotvec(target[3:]).inv()
    assert turn.magnitude() < 0.006  # rad
    warnings = [record for record in caplog.records if COALESCING in record.getMessage()]
    assert len(warnings) == (mode == "spline")  # once per burst
    (log_path,) = (tmp_path / "meta" / "ff_telemetry").glob("run_*.npz")  # the whole connection
    with np.load(log_path) as log:
        t, x_d, xd_d, x = log["t"], log["x_d"], log["xd_d"], log["x"]
    middle = (t > 0.5) & (t < RETURN_S - 0.5)
    speed = 0.1 / RETURN_S  # m/s
    feedforward = np.linalg.norm(xd_d[middle, :3], axis=1)
    assert np.median(feedforward) == pytest.approx(feedforward_ratio * speed, rel=0.1)
    if mode == "spline":
        # Velocity feedforward: the tool follows the curve within a fraction of a millimetre.
        assert np.median(np.linalg.norm(x[middle, :3] - x_d[middle, :3], axis=1)) < 1e-3
