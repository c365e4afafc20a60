"""The cube-in-hole task as a gymnasium env and a LeRobot ``EnvConfig`` (type ``ff_cube_in_hole``).

A layer above the robot: the env runs a ``ur_ff`` robot, whose MuJoCo backend is the simulation.

``lerobot-eval --env.type=ff_cube_in_hole`` builds :class:`FfCubeInHoleEnv`, whose ``create_envs``
(LeRobot 0.6.1's default) ``gym.make``\\ s the gymnasium id ``lerobot_ff/CubeInHole-v0``, registered
when this module is imported (``import lerobot_ff`` does). Each env runs a ``ur_ff`` robot on the
MuJoCo backend in lock-step: the same reference modes, controller and safety layer as on hardware,
``step`` advancing one action period (1 / fps s) of 500 Hz control.

Observations match a dataset recorded with ``lerobot-record --robot.type=ur_ff
--robot.backend=mujoco``: ``agent_pos`` (``observation.state``) = ``x.pos .. rz.pos, gripper.pos``
(m, rotation vector rad, [0, 1]) and ``pixels/<camera>`` (``observation.images.<camera>``) for
the ``front`` and ``wrist`` cameras. Actions: the same seven keys in ``ur_ff``'s action space
(pose targets, or B-spline control points in ``spline`` mode). ``info``: ``is_success`` (cube
through the hole), ``completion_time_s`` (NaN before success), ``insertion_force_peak_n``,
``trial_time_s``. ``render()`` returns the front camera for eval videos.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

from lerobot_ff.contracts import ACTION_KEYS, GRIPPER_KEY, POSE_KEYS
from lerobot_ff.envs.sim_robot import sim_robot_config
from lerobot_ff.robots.ur_ff import UrFf
from lerobot_ff.sim.scene import CAMERAS

GYM_NAMESPACE = "lerobot_ff"
TASK = "CubeInHole-v0"
REFERENCE_MODES = ("position", "finite_difference", "spline")
TASK_DESCRIPTION = "Pick up the cube and insert it into the square hole of the fixture."
ROTVEC_BOUND = 2 * math.pi  # rad: action bound on rotation-vector components (unwrapped control points)


class CubeInHoleEnv(gym.Env):
    """One simulated cube-in-hole trial per episode (see the module doc). Units: m, rad, s, N."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        fps: int = 30,
        reference_mode: str = "finite_difference",
        interpolation: str = "linear",
        acceleration_feedforward: bool = True,
        stiffness_translation: float = 500.0,
        stiffness_rotation: float = 40.0,
        mass_translation: float = 5.0,
        mass_rotation: float = 0.08,
        allow_mismatched_policy: bool = False,
        cameras: tuple[str, ...] = CAMERAS,
        camera_width: int = 640,
        camera_height: int = 480,
        render_mode: str | None = "rgb_array",
    ):
        if reference_mode not in REFERENCE_MODES:
            raise ValueError(f"reference_mode must be one of {REFERENCE_MODES}, got {reference_mode!r}")
        unknown = [name for name in cameras if name not in CAMERAS]
        if unknown:
            raise ValueError(f"unknown cameras {unknown}; the scene has {CAMERAS}")
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": fps}
        self.cameras = tuple(cameras)
        self.camera_size = (int(camera_width), int(camera_height))
        self.task = TASK
        self.task_description = TASK_DESCRIPTION
        self.robot = UrFf(
            sim_robot_config(
                reference_mode=reference_mode,
                action_fps=float(fps),
                interpolation=interpolation,
                acceleration_feedforward=acceleration_feedforward,
                stiffness_translation=stiffness_translation,
                stiffness_rotation=stiffness_rotation,
                mass_translation=mass_translation,
                mass_rotation=mass_rotation,
                allow_mismatched_policy=allow_mismatched_policy,
                sim_cameras={name: self.camera_size for name in self.cameras},
                id="ff_cube_in_hole",
            )
        )
        limits = self.robot.limits
        low = np.array([*limits.workspace_min_m, *[-ROTVEC_BOUND] * 3, 0.0], dtype=np.float32)
        high = np.array([*limits.workspace_max_m, *[ROTVEC_BOUND] * 3, 1.0], dtype=np.float32)
        self.action_space = spaces.Box(low, high, dtype=np.float32)
        image = spaces.Box(0, 255, (self.camera_size[1], self.camera_size[0], 3), dtype=np.uint8)
        self.observation_space = spaces.Dict(
            {
                "pixels": spaces.Dict(dict.fromkeys(self.cameras, image)),
                "agent_pos": spaces.Box(-np.inf, np.inf, (len(ACTION_KEYS),), dtype=np.float32),
            }
        )
        self.robot.connect()

    @property
    def driver(self):
        """The simulation (:class:`lerobot_ff.sim.driver.MujocoDriver`)."""
        return self.robot.driver

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """New trial: robot at home, cube at a random resting place drawn from the env's generator."""
        super().reset(seed=seed)
        self.driver.reset_scene(int(self.np_random.integers(2**31)))
        self.driver.zero_wrench()
        self.robot.loop.reset()
        return self._observation(), self._info()

    def step(self, action):
        action = np.asarray(action, dtype=float)
        if action.shape != (len(ACTION_KEYS),):
            raise ValueError(
                f"action must have shape ({len(ACTION_KEYS)},) ordered {list(ACTION_KEYS)}, got {action.shape}"
            )
        self.robot.send_action(dict(zip(ACTION_KEYS, action.tolist(), strict=True)))
        info = self._info()
        success = info["is_success"]
        return self._observation(), float(success), success, False, info

    def render(self) -> np.ndarray:
        """(H, W, 3) uint8 front-camera image."""
        return self.driver.render("front", self.camera_size)

    def close(self) -> None:
        if self.robot.is_connected:
            self.robot.disconnect()

    def _observation(self) -> dict:
        observation = self.robot.get_observation()
        state = np.array([observation[key] for key in (*POSE_KEYS, GRIPPER_KEY)], dtype=np.float32)
        return {"pixels": {name: observation[name] for name in self.cameras}, "agent_pos": state}

    def _info(self) -> dict:
        task = self.driver.task_state()
        completion = task["completion_time_s"]
        return {
            "is_success": bool(task["success"]),
            "completion_time_s": math.nan if completion is None else float(completion),
            "insertion_force_peak_n": float(task["insertion_force_peak_n"]),
            "trial_time_s": float(task["trial_time_s"]),
        }


gym.register(id=f"{GYM_NAMESPACE}/{TASK}", entry_point=f"{__name__}:CubeInHoleEnv")


@EnvConfig.register_subclass("ff_cube_in_hole")
@dataclass
class FfCubeInHoleEnv(EnvConfig):
    """``--env.type=ff_cube_in_hole``: the simulated cube-in-hole task for ``lerobot-eval``.

    Actions are in ``ur_ff``'s action space for ``reference_mode`` (position | finite_difference |
    spline); ``fps`` is the action rate (the spline knot spacing is 1 / fps). Gains: K in N/m and
    N m/rad, virtual mass in kg and kg m^2 (critical damping). ``episode_length``: steps (actions).
    """

    task: str | None = TASK
    fps: int = 30
    episode_length: int = 600
    reference_mode: str = "finite_difference"
    interpolation: str = "linear"
    acceleration_feedforward: bool = True
    stiffness_translation: float = 500.0
    stiffness_rotation: float = 40.0
    mass_translation: float = 5.0
    mass_rotation: float = 0.08
    # ur_ff's policy guard: run a policy trained for another action space or controller (the ablation)
    allow_mismatched_policy: bool = False
    cameras: list[str] = field(default_factory=lambda: list(CAMERAS))
    camera_width: int = 640
    camera_height: int = 480
    render_mode: str = "rgb_array"
    features: dict[str, PolicyFeature] = field(
        default_factory=lambda: {
            ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(len(ACTION_KEYS),)),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(len(ACTION_KEYS),)),
        }
    )
    features_map: dict[str, str] = field(default_factory=lambda: {ACTION: ACTION, "agent_pos": OBS_STATE})

    def __post_init__(self):
        if self.reference_mode not in REFERENCE_MODES:
            raise ValueError(f"reference_mode must be one of {REFERENCE_MODES}, got {self.reference_mode!r}")
        for name in self.cameras:
            if name not in CAMERAS:
                raise ValueError(f"unknown camera {name!r}; the scene has {CAMERAS}")
            key = f"pixels/{name}"
            self.features[key] = PolicyFeature(
                type=FeatureType.VISUAL, shape=(self.camera_height, self.camera_width, 3)
            )
            self.features_map[key] = f"{OBS_IMAGES}.{name}"

    @property
    def package_name(self) -> str:
        return __name__

    @property
    def gym_id(self) -> str:
        return f"{GYM_NAMESPACE}/{self.task}"

    @property
    def gym_kwargs(self) -> dict:
        return {
            "fps": self.fps,
            "reference_mode": self.reference_mode,
            "interpolation": self.interpolation,
            "acceleration_feedforward": self.acceleration_feedforward,
            "stiffness_translation": self.stiffness_translation,
            "stiffness_rotation": self.stiffness_rotation,
            "mass_translation": self.mass_translation,
            "mass_rotation": self.mass_rotation,
            "allow_mismatched_policy": self.allow_mismatched_policy,
            "cameras": tuple(self.cameras),
            "camera_width": self.camera_width,
            "camera_height": self.camera_height,
            "render_mode": self.render_mode,
            "max_episode_steps": self.episode_length,
        }
