"""What ``ur_ff`` observes beyond the pose and gripper: the conditioned wrench (``observe_wrench``),
the reference pose (``observe_reference``) and, in simulation, the cube's pose in the hole's frame
(``sim_environment_frame="hole"``); on the fake UR (in-process and in the control process) and on
lock-step MuJoCo."""

import re

import numpy as np
import pytest
from lerobot.utils.feature_utils import hw_to_dataset_features

from lerobot_ff.contracts import (
    ENVIRONMENT_STATE_KEYS,
    GRIPPER_KEY,
    HOLE_FRAME_STATE_KEYS,
    POSE_KEYS,
    REFERENCE_KEYS,
    WRENCH_KEYS,
)
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.trajectory.so3 import rotvec_difference
from tests.helpers.robots import pose_action, pose_of, rtde_robot, sim_robot, wait_for

OBSERVED = {"observe_wrench": True, "observe_reference": True}
PUSH_UP_N = 10.0  # the fake environment's constant push on the tool, +z (base frame)


def entries(observation, keys) -> np.ndarray:
    return np.array([observation[key] for key in keys])


def test_defaults_observe_what_they_did():
    config = UrFfConfig(backend="mujoco")
    assert (config.observe_wrench, config.observe_reference, config.sim_environment_frame) == (
        False,
        False,
        "base",
    )
    assert list(UrFf(config).state.keys) == [*POSE_KEYS, GRIPPER_KEY]


def test_feature_names_carry_their_units():
    robot = UrFf(
        UrFfConfig(backend="mujoco", sim_environment_state=True, sim_environment_frame="hole", **OBSERVED)
    )
    names = [*POSE_KEYS, GRIPPER_KEY, *WRENCH_KEYS, *REFERENCE_KEYS, *HOLE_FRAME_STATE_KEYS]
    assert list(robot.observation_features) == names
    assert WRENCH_KEYS == ("fx.N", "fy.N", "fz.N", "tx.Nm", "ty.Nm", "tz.Nm")
    state = hw_to_dataset_features(robot.observation_features, "observation")["observation.state"]
    assert state["shape"] == (len(names),) and state["names"] == names


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"sim_environment_frame": "tool"}, "sim_environment_frame must be one of base, hole"),
        ({"sim_environment_frame": "hole"}, "needs sim_environment_state"),
    ],
)
def test_a_bad_environment_frame_is_refused(overrides, message):
    with pytest.raises(ValueError, match=message):
        UrFfConfig(backend="mujoco", **overrides)


def test_fake_ur_observes_the_pushing_wrench_and_the_reference_it_leaves(fake_ur, tmp_path, control_process):
    """A constant push up on the tool: the wrench entries show it (less the 2 N deadband), and the
    compliant arm settles above the reference by F / K while the reference stays where it was."""
    robot = rtde_robot(fake_ur, tmp_path, control_process=control_process, **OBSERVED)
    robot.connect()
    try:
        first = robot.get_observation()
        assert list(first) == list(robot.observation_features)
        home = pose_of(first)
        np.testing.assert_allclose(entries(first, REFERENCE_KEYS), home, atol=1e-9)  # at rest where it is
        np.testing.assert_allclose(entries(first, WRENCH_KEYS), 0.0, atol=1e-9)
        fake_ur.plant.external_wrench = lambda pose: np.array([0.0, 0.0, PUSH_UP_N, 0.0, 0.0, 0.0])
        expected_n = PUSH_UP_N - robot.config.wrench_deadband_n
        rise_m = expected_n / robot.config.stiffness_translation

        def settled_holding(target) -> bool:  # a caller at 30 Hz holding ``target``
            robot.send_action(pose_action(target))
            seen = robot.get_observation()
            return (
                abs(seen["fz.N"] - expected_n) < 0.05 and abs(seen["z.pos"] - seen["z_d.pos"] - rise_m) < 2e-4
            )

        wait_for(lambda: settled_holding(home), poll_s=1 / 30)
        seen = robot.get_observation()
        np.testing.assert_allclose(entries(seen, WRENCH_KEYS)[[0, 1, 3, 4, 5]], 0.0, atol=1e-9)
        np.testing.assert_allclose(entries(seen, REFERENCE_KEYS), home, atol=1e-9)  # the held target
        target = home + [0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
        wait_for(
            lambda: settled_holding(target) and robot.get_observation()["x_d.pos"] == target[0], poll_s=1 / 30
        )
    finally:
        fake_ur.plant.external_wrench = None
        robot.disconnect()


def test_a_non_finite_wrench_is_refused_not_observed(fake_ur, tmp_path, control_process):
    """The UR reports a NaN force: the loop rests (NONFINITE) and the observation raises, naming the
    entries, instead of handing a dataset a number the law never got."""
    robot = rtde_robot(fake_ur, tmp_path, control_process=control_process, **OBSERVED)
    robot.connect()
    try:
        robot.get_observation()
        fake_ur.plant.external_wrench = lambda pose: np.array([np.nan, 0.0, 0.0, 0.0, 0.0, 0.0])
        with pytest.raises(
            ValueError, match=re.escape(f"observation entries {list(WRENCH_KEYS)} are not finite")
        ):
            wait_for(lambda: robot.get_observation() is None)
        fake_ur.plant.external_wrench = None
        wait_for(lambda: np.isfinite(robot.loop.snapshot().wrench).all())  # the next ticks are finite
        np.testing.assert_allclose(entries(robot.get_observation(), WRENCH_KEYS), 0.0, atol=1e-9)
    finally:
        fake_ur.plant.external_wrench = None
        robot.disconnect()


def press_on_table(robot: UrFf) -> dict:
    """Lock-step: over bare table, lower the reference 7.5 mm into it at 5 mm/s; the last observation."""
    start = pose_of(robot.get_observation())
    above = start.copy()
    above[:3] = [-0.02, 0.30, 0.03]  # m: clear of the cube's start area and of the fixture
    for k in range(1, 91):
        robot.send_action(pose_action(start + (above - start) * min(1.0, k / 60)))
    pressed = above.copy()
    for k in range(1, 121):
        pressed[2] = 0.01 - 0.01 * min(1.0, k / 90)  # the fingertips touch at about 7.5 mm
        robot.send_action(pose_action(pressed))
    return robot.get_observation()


def test_sim_contact_with_the_table_pushes_the_tool_up(tmp_path):
    robot = sim_robot(sim_cameras={}, telemetry_dir=None, workspace_reach_check="off", **OBSERVED)
    robot.connect()
    try:
        seen = press_on_table(robot)
        logged_x_d = robot.loop.telemetry.arrays()["x_d"][-1]  # the tick of the observed pose
    finally:
        robot.disconnect()
    force = entries(seen, WRENCH_KEYS)
    assert force[2] > 3.0  # the table pushes the tool up: +z
    np.testing.assert_allclose(force[:2], 0.0, atol=0.5)
    # at rest in contact the admittance law balances the wrench: K (z - z_d) = fz
    stiffness = robot.config.stiffness_translation
    assert stiffness * (seen["z.pos"] - seen["z_d.pos"]) == pytest.approx(force[2], abs=0.3)
    reference = entries(seen, REFERENCE_KEYS)
    np.testing.assert_array_equal(reference[:3], logged_x_d[:3])
    np.testing.assert_allclose(rotvec_difference(reference[3:], logged_x_d[3:]), 0.0, atol=1e-12)
    assert np.abs(reference[3:] - entries(seen, POSE_KEYS[3:])).max() < 0.1  # same branch as x.pos


def test_sim_cube_pose_in_the_hole_frame(tmp_path):
    base = sim_robot(sim_cameras={}, telemetry_dir=None, sim_environment_state=True)
    hole = sim_robot(
        sim_cameras={}, telemetry_dir=None, sim_environment_state=True, sim_environment_frame="hole"
    )
    observations = []
    for robot in (base, hole):
        robot.connect()
        try:
            observations.append(robot.get_observation())
            geometry = robot.driver.hole
        finally:
            robot.disconnect()
    in_base, in_hole = (
        entries(observations[0], ENVIRONMENT_STATE_KEYS),
        entries(observations[1], HOLE_FRAME_STATE_KEYS),
    )
    assert not set(HOLE_FRAME_STATE_KEYS) & set(observations[0])
    origin = [*geometry.centre, geometry.top_z]  # the fixture stands square to the base
    np.testing.assert_allclose(in_hole[:3], in_base[:3] - origin, atol=1e-12)
    np.testing.assert_allclose(in_hole[3:], in_base[3:], atol=1e-9)
    assert in_hole[2] == pytest.approx(geometry.cube_half - geometry.top_z, abs=1e-3)  # resting on the table
