"""``ur_ff`` test helpers: robots on the fake ur_rtde pair or on MuJoCo, observations as poses,
pose actions, and polling a condition the control thread makes true."""

from __future__ import annotations

import time

import numpy as np

from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig


def rtde_robot(fake_ur, tmp_path, **overrides) -> UrFf:
    """A ``ur_ff`` on the fake UR of the ``fake_ur`` fixture; its telemetry under ``tmp_path``. With a
    control process (the rtde default, unless ``control_process=False``) the fake UR answers the
    robot's forked child."""
    overrides.setdefault("telemetry_dir", str(tmp_path / "meta" / "ff_telemetry"))
    config = UrFfConfig(robot_ip=fake_ur.hostname, calibration_dir=tmp_path / "calibration", **overrides)
    if config.runs_control_process:
        fake_ur.serve()
    return UrFf(config)


def sim_robot(**overrides) -> UrFf:
    """A lock-step ``ur_ff`` on MuJoCo (scene seed 0 unless ``sim_seed`` is given)."""
    return UrFf(UrFfConfig(**{"backend": "mujoco", "sim_seed": 0, **overrides}))


def operator_robot(mode: str, fps: float, seed: int = 0) -> UrFf:
    """The lock-step ``ur_ff`` the scripted operator drives in the tests: reference ``mode``, actions
    at ``fps`` Hz, K = 500 N/m and M = 5 kg (the experiments' gains), scene ``seed``."""
    return sim_robot(
        reference_mode=mode,
        action_fps=fps,
        stiffness_translation=500.0,
        mass_translation=5.0,
        sim_seed=seed,
        id="sim",
    )


def pose_of(observation) -> np.ndarray:
    """The TCP pose (6,) of an observation (or action) dict."""
    return np.array([observation[key] for key in POSE_KEYS])


def pose_action(pose, gripper=None) -> dict:
    """The action dict of a pose (6,) (m, rad) and, when given, a gripper position in [0, 1]."""
    action = dict(zip(POSE_KEYS, np.asarray(pose, float).tolist(), strict=True))
    if gripper is not None:
        action[GRIPPER_KEY] = gripper
    return action


def wait_for(condition, timeout_s: float = 5.0, poll_s: float = 0.005) -> None:
    """Poll ``condition()`` until it holds; fail the test after ``timeout_s`` s."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "condition not met in time"
        time.sleep(poll_s)


def send_ramp(robot, start, velocity, seconds, fps=30.0):
    """Send a constant-velocity ramp of pose targets, one per 1/fps s (paced on the wall clock)."""
    next_time = time.perf_counter()
    for k in range(1, int(seconds * fps) + 1):
        target = start.copy()
        target[:3] += np.asarray(velocity) * k / fps
        robot.send_action(pose_action(target))
        next_time += 1 / fps
        time.sleep(max(0.0, next_time - time.perf_counter()))
    return target
