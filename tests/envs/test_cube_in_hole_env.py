"""The ``ff_cube_in_hole`` gymnasium env and LeRobot EnvConfig, built the way lerobot-eval builds it."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("mujoco")

from lerobot.envs.factory import make_env, make_env_config  # noqa: E402
from lerobot.envs.utils import env_to_policy_features, preprocess_observation  # noqa: E402

from lerobot_ff.envs.cube_in_hole import CubeInHoleEnv  # noqa: E402
from lerobot_ff.teleoperators.ff_scripted.operator import ScriptedOperator  # noqa: E402
from lerobot_ff.teleoperators.ff_scripted.planner import Perception  # noqa: E402

SMALL = {"camera_width": 96, "camera_height": 72}


@pytest.fixture
def env():
    env = gym.make("lerobot_ff/CubeInHole-v0", fps=15, max_episode_steps=15 * 12, **SMALL)
    yield env
    env.close()


def operate(env, action_space: str = "pose", fps: float = 15.0):
    """Run the scripted operator as the policy until the episode ends; returns the last step."""
    sim = env.unwrapped.driver
    fingertips = sim.default_tcp_offset[2] - sim.tcp_offset[2]  # ur_ff's TCP is not at the fingertips
    operator = ScriptedOperator(
        sim.hole, rate_hz=fps, action_space=action_space, fingertip_offset_m=fingertips
    )
    steps = 0
    while True:
        t = sim.now()
        operator.observe(Perception(t, sim.read_state().tcp_pose, sim.cube_pose(), sim.gripper.position()))
        operator.step(t)
        action = np.append(operator.output_pose, operator.gripper).astype(np.float32)
        observation, reward, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            return observation, reward, terminated, truncated, info, steps


def test_lerobot_eval_builds_it_from_the_config():
    config = make_env_config("ff_cube_in_hole", allow_mismatched_policy=True, **SMALL)
    envs = make_env(config, n_envs=1)
    vec = envs["ff_cube_in_hole"][0]
    try:
        assert vec.envs[0].unwrapped.robot.config.allow_mismatched_policy  # --env.allow_mismatched_policy
        observation, info = vec.reset(seed=[0])
        policy_features = env_to_policy_features(config)
        batch = preprocess_observation(observation)
        for key in ("observation.state", "observation.images.front", "observation.images.wrist"):
            assert tuple(batch[key].shape[1:]) == policy_features[key].shape
        assert policy_features["action"].shape == (7,)
        assert vec.call("_max_episode_steps") == (config.episode_length,)
        assert vec.call("task_description")[0].startswith("Pick up the cube")
        assert not info["is_success"][0] and math.isnan(info["completion_time_s"][0])
        frame = vec.call("render")[0]
        assert frame.shape == (72, 96, 3) and frame.dtype == np.uint8
    finally:
        vec.close()


def test_holding_still_keeps_the_robot_where_it_is(env):
    observation, _ = env.reset(seed=1)
    for _ in range(15):
        observation2, reward, terminated, truncated, info = env.step(observation["agent_pos"])
    np.testing.assert_allclose(observation2["agent_pos"][:3], observation["agent_pos"][:3], atol=1e-3)
    assert reward == 0.0 and not terminated and not truncated
    assert info["trial_time_s"] == pytest.approx(1.0)


def test_reset_seeds_the_cube_and_the_robot_starts_at_home(env):
    observation, _ = env.reset(seed=5)
    first = env.unwrapped.driver.cube_pose()
    home = observation["agent_pos"]
    target = home.copy()
    target[0] += 0.05
    for _ in range(10):
        env.step(target)
    observation, _ = env.reset(seed=5)
    np.testing.assert_allclose(observation["agent_pos"], home, atol=1e-4)
    np.testing.assert_allclose(env.unwrapped.driver.cube_pose(), first)
    env.reset(seed=6)
    assert np.linalg.norm(env.unwrapped.driver.cube_pose()[:2] - first[:2]) > 1e-3


@pytest.mark.parametrize(("mode", "space"), [("finite_difference", "pose"), ("spline", "bspline")])
def test_an_expert_succeeds_and_info_reports_time_and_force(mode, space):
    env = gym.make(
        "lerobot_ff/CubeInHole-v0", fps=15, reference_mode=mode, max_episode_steps=15 * 12, **SMALL
    )
    try:
        env.reset(seed=2)
        _, reward, terminated, truncated, info, steps = operate(env, space)
    finally:
        env.close()
    assert terminated and not truncated and reward == 1.0
    assert info["is_success"]
    assert info["completion_time_s"] == pytest.approx(steps / 15.0, abs=1 / 15.0)
    assert 0.0 < info["insertion_force_peak_n"] < 10.0


def test_bad_actions_and_settings_are_refused(env):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(6))
    with pytest.raises(ValueError, match="reference_mode"):
        CubeInHoleEnv(reference_mode="stream")
    with pytest.raises(ValueError, match="unknown cameras"):
        CubeInHoleEnv(cameras=("top",))
    with pytest.raises(ValueError, match="reference_mode"):
        make_env_config("ff_cube_in_hole", reference_mode="velocity")
