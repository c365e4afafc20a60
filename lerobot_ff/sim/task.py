"""The cube-in-hole task in the simulated scene: where a trial's cube starts, where the cone drops
it, and the monitor of success, completion time and insertion force.

A trial (:meth:`CubeInHoleTask.start`) puts the cube at a random resting place in the start area.
Every drop through the hole then leaves through a random gap between the fixture's legs: the task
turns the deflection cone about the hole axis (:meth:`CubeInHoleTask.aim_cone`) at each start and
each time the cube enters the hole region from above, by rotating the cone geom's compiled pos and
quat (MuJoCo re-centres mesh geoms, so the mesh's vertices are left alone). The cube is never moved
by hand during a trial, so the next trial starts where the physics dropped it. A
:class:`~lerobot_ff.sim.placement.PlacementProbe` per trial records whether the cube was lifted and
where it was at the first insertion attempt; :meth:`CubeInHoleTask.outcome` names the trial's cause. Randomness comes
from :attr:`CubeInHoleTask.rng`, the cube's place drawn before the cone's direction.

The caller holds the driver's lock around every method.
"""

from __future__ import annotations

import numpy as np

from lerobot_ff.sim import scene
from lerobot_ff.sim.headless import mujoco
from lerobot_ff.sim.placement import PlacementProbe, failure_cause
from lerobot_ff.sim.wrist import WristSensor


class CubeInHoleTask:
    """The trial of the scene in ``model``/``data`` (kinematics computed); ``sensor`` measures the
    insertion force; ``rng`` draws the cube's start and the cone's directions."""

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, sensor: WristSensor, rng: np.random.Generator
    ):
        self.model, self.data, self.sensor, self.rng = model, data, sensor, rng
        self.hole = scene.HoleGeometry.from_model(model, data)
        self._cube_body = model.body("cube").id
        self._fixture_body = model.body("fixture").id
        cube_joint = model.joint("cube_joint")
        self._cube_qadr = cube_joint.qposadr[0]
        self._cube_dofadr = cube_joint.dofadr[0]
        self._cube_geom = model.geom("cube").id
        self._pad_geoms = (model.geom("left_pad").id, model.geom("right_pad").id)
        self._cone_geom = model.geom("cone").id
        self._cone_pos = model.geom_pos[self._cone_geom].copy()  # compiled, fixture frame
        self._cone_quat = model.geom_quat[self._cone_geom].copy()
        self._cone_modelled = scene.cone_drop_direction(model, data)  # rad, as compiled
        self._leg_gaps = scene.leg_gap_directions(model, data)
        self.cone_direction = self._cone_modelled  # rad (base frame): where the next drop goes
        self._cube_in_hole = False  # the cube was in the hole region at the last period
        self.monitor = scene.TaskMonitor(self.hole, start_t=float(data.time))
        self.probe = PlacementProbe(self.hole, float(data.time), float(data.xpos[self._cube_body][2]))

    def start(self, t: float) -> None:
        """A new trial at time ``t`` (s): the cube at a random resting place, the cone at a random gap."""
        position, yaw = scene.random_cube_pose(self.rng, self.hole.cube_half)
        self.aim_cone(scene.random_drop_direction(self.rng, self._leg_gaps))
        self.place_cube(position, yaw)
        self.monitor = scene.TaskMonitor(self.hole, start_t=float(t))
        self.probe = PlacementProbe(self.hole, float(t), float(position[2]))

    def aim_cone(self, direction: float) -> None:
        """Turn the cone so that it drops the next cube towards ``direction`` (rad, base frame)."""
        if not np.isfinite(direction):
            raise ValueError(f"direction must be a finite angle in rad, got {direction!r}")
        turn = float(direction) - self._cone_modelled
        c, s = np.cos(turn), np.sin(turn)
        x, y, z = self._cone_pos
        self.model.geom_pos[self._cone_geom] = (c * x - s * y, s * x + c * y, z)
        mujoco.mju_mulQuat(
            self.model.geom_quat[self._cone_geom],
            np.array([np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)]),
            self._cone_quat,
        )
        self.cone_direction = float(np.arctan2(np.sin(direction), np.cos(direction)))

    def place_cube(self, position: np.ndarray, yaw: float = 0.0) -> None:
        """The cube at rest, centre ``position`` (3,) m, ``yaw`` rad; not an entry into the hole region."""
        self.data.qpos[self._cube_qadr : self._cube_qadr + 3] = position
        self.data.qpos[self._cube_qadr + 3 : self._cube_qadr + 7] = (
            np.cos(yaw / 2),
            0.0,
            0.0,
            np.sin(yaw / 2),
        )
        self.data.qvel[self._cube_dofadr : self._cube_dofadr + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._cube_in_hole = self.hole.in_hole_region(position)

    def cube_pose(self) -> np.ndarray:
        """(6,) the cube's pose in the base frame: centre m, rotation vector rad."""
        rotvec = np.zeros(3)
        mujoco.mju_quat2Vel(rotvec, self.data.xquat[self._cube_body], 1.0)
        return np.concatenate([self.data.xpos[self._cube_body], rotvec])

    def cube_held(self) -> bool:
        """Whether the cube touches both finger pads."""
        contact = self.data.contact
        count = self.data.ncon
        pairs = zip(contact.geom1[:count].tolist(), contact.geom2[:count].tolist(), strict=True)
        touching = {b if a == self._cube_geom else a for a, b in pairs if self._cube_geom in (a, b)}
        return all(pad in touching for pad in self._pad_geoms)

    def outcome(self, force_stopped: bool) -> dict:
        """The trial's placement probe and its cause (:mod:`lerobot_ff.sim.placement`), given whether
        the safety layer stopped the robot: ``cause``, ``cube_lifted``, ``cube_held`` and
        ``placement`` (:meth:`~lerobot_ff.sim.placement.Placement.to_dict` and ``within_capture``;
        None without an attempt)."""
        held = self.cube_held()
        placement = self.probe.placement
        cause = failure_cause(
            self.hole,
            success=self.monitor.success,
            force_stopped=force_stopped,
            lifted=self.probe.lifted,
            placement=placement,
            cube_held=held,
        )
        return {
            "cause": cause,
            "cube_lifted": self.probe.lifted,
            "cube_held": held,
            "placement": None
            if placement is None
            else {**placement.to_dict(), "within_capture": placement.within_capture(self.hole)},
        }

    def cube_pose_in_hole(self) -> np.ndarray:
        """(6,) the cube's pose in the hole's frame (origin on the hole axis at the plate's top surface,
        axes the fixture's): centre m, rotation vector rad."""
        fixture = self.data.xquat[self._fixture_body]
        inverse, relative, rotvec = np.zeros(4), np.zeros(4), np.zeros(3)
        mujoco.mju_negQuat(inverse, fixture)
        mujoco.mju_mulQuat(relative, inverse, self.data.xquat[self._cube_body])
        mujoco.mju_quat2Vel(rotvec, relative, 1.0)
        origin = np.array([*self.hole.centre, self.hole.top_z])
        offset = self.data.xpos[self._cube_body] - origin
        centre = self.data.xmat[self._fixture_body].reshape(3, 3).T @ offset
        return np.concatenate([centre, rotvec])

    def state(self) -> dict:
        """The trial so far (see :meth:`lerobot_ff.sim.driver.MujocoDriver.task_state`)."""
        cube = self.cube_pose()
        completion = self.monitor.completion_time_s
        return {
            "success": self.monitor.success,
            "completion_time_s": completion,
            "insertion_force_peak_n": self.monitor.insertion_force_peak_n,
            "insertions": self.monitor.insertions,
            "cube_pose": cube,
            "cube_in_hole_region": self.hole.in_hole_region(cube[:3]),
            "trial_time_s": float(self.data.time) - self.monitor.start_t,
        }

    def after_period(self) -> None:
        """Watch the cube after a control period: aim the cone when it enters the hole from above,
        record the insertion force while it is in the hole region, count it through, probe its
        placement."""
        cube = self.data.xpos[self._cube_body]
        self.probe.update(float(self.data.time), cube, self.data.xmat[self._cube_body].reshape(3, 3))
        in_hole = self.hole.in_hole_region(cube)
        if in_hole and not self._cube_in_hole and cube[2] > self.hole.top_z:
            # entering from above: the cone is at least the plate's thickness below the cube
            self.aim_cone(scene.random_drop_direction(self.rng, self._leg_gaps))
        self._cube_in_hole = in_hole
        force = self.sensor.contact_force() if in_hole else 0.0
        self.monitor.update(float(self.data.time), cube, force)
