"""What ``ur_ff`` observes: the entries of ``observation.state`` and their values, from the control
loop's latest tick (:meth:`~lerobot_ff.control.loop.ControlLoop.snapshot`).

The measured TCP pose (``x.pos .. rz.pos``: m, rotation vector rad) and the gripper ([0, 1]) always;
on request the measured twist (``observe_twist``: m/s, rad/s), the conditioned wrench
(``observe_wrench``: ``fx.N .. tz.Nm``, base frame, the environment's push on the tool), the
reference pose ``x_d`` (``observe_reference``: ``x_d.pos .. rz_d.pos``) and, in simulation, the
cube's pose (``sim_environment_state``, in the base or the hole's frame: ``sim_environment_frame``).
An entry that is not finite raises ``ValueError``: it never reaches a dataset.
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_ff.contracts import (
    ENVIRONMENT_STATE_KEYS,
    GRIPPER_KEY,
    HOLE_FRAME_STATE_KEYS,
    POSE_KEYS,
    REFERENCE_KEYS,
    VELOCITY_KEYS,
    WRENCH_KEYS,
)
from lerobot_ff.trajectory.so3 import RotvecUnwrapper, closest_rotvec

from .config_ur_ff import UrFfConfig


class StateObserver:
    """``observation.state`` of one ``ur_ff``: its keys, and its values at each observation."""

    def __init__(self, config: UrFfConfig):
        self.config = config
        self._pose_rotvec = RotvecUnwrapper()  # observations stay continuous through |r| = pi
        self._cube_rotvec = RotvecUnwrapper()  # likewise the cube's

    def reset(self) -> None:
        """A new connection: the rotation vectors start on their principal branch again."""
        self._pose_rotvec.reset()
        self._cube_rotvec.reset()

    @property
    def environment_keys(self) -> tuple[str, ...]:
        hole = self.config.sim_environment_frame == "hole"
        return HOLE_FRAME_STATE_KEYS if hole else ENVIRONMENT_STATE_KEYS

    @property
    def keys(self) -> tuple[str, ...]:
        config = self.config
        return (
            *POSE_KEYS,
            GRIPPER_KEY,
            *(VELOCITY_KEYS if config.observe_twist else ()),
            *(WRENCH_KEYS if config.observe_wrench else ()),
            *(REFERENCE_KEYS if config.observe_reference else ()),
            *(self.environment_keys if config.sim_environment_state else ()),
        )

    def observe(self, measured, driver, name: str) -> dict[str, float]:
        """The entries from ``measured`` (the loop's snapshot) and, in simulation, the ``driver``'s
        cube; ``name`` names the robot in the error."""
        config = self.config
        pose, reference = measured.tcp_pose, measured.reference_pose
        state = [(POSE_KEYS, pose), ((GRIPPER_KEY,), np.array([measured.gripper_position]))]
        if config.observe_twist:
            state.append((VELOCITY_KEYS, measured.tcp_twist))
        if config.observe_wrench:
            state.append((WRENCH_KEYS, measured.wrench))
        if config.observe_reference:
            state.append((REFERENCE_KEYS, reference))
        cube = None
        if config.sim_environment_state:
            hole = config.sim_environment_frame == "hole"
            cube = driver.cube_pose_in_hole() if hole else driver.cube_pose()
            state.append((self.environment_keys, cube))
        unusable = [
            key
            for keys, values in state
            for key, value in zip(keys, values, strict=True)
            if not math.isfinite(value)
        ]
        if unusable:  # the loop rests on such a tick (NONFINITE); a dataset must not store it silently
            raise ValueError(f"{name}: observation entries {unusable} are not finite")
        pose[3:] = self._pose_rotvec(pose[3:])  # continuous through |r| = pi
        reference[3:] = closest_rotvec(reference[3:], pose[3:])  # the pose's branch: x_d - x small
        if cube is not None:
            cube[3:] = self._cube_rotvec(cube[3:])
        observation = {}
        for keys, values in state:
            observation.update(zip(keys, values.tolist(), strict=True))
        return observation
