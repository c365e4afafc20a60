"""``MujocoDriver``: the ``ur_ff`` robot's simulation backend (the cube-in-hole scene).

It implements :class:`lerobot_ff.control.driver.Driver` the way a UR controller executes RTDE
commands: a commanded TCP twist (speedL, ramped with the given acceleration) or a servo target
pose (servoL) becomes joint velocities through damped least-squares differential IK at the TCP,
integrated into the joint position servos of the model (high-gain PD, gravity compensated,
velocity fed forward). The wrench comes from the simulated wrist force/torque sensor.

The scene (:mod:`lerobot_ff.sim.scene`): ``reset_scene`` starts a trial with the cube at a random
place in the start area. Every drop through the hole then leaves through a random gap between the
fixture's legs: the driver turns the deflection cone about the hole axis (``aim_cone``) at each
reset and each time the cube enters the hole region from above, by rotating the cone geom's
compiled pos and quat (MuJoCo re-centres mesh geoms, so the mesh's vertices are left alone). The
cube is never moved by hand during a trial, so the next trial starts where the physics dropped it.

Two ways to run, same code: lock-step (``realtime=False``; ``wait_period`` advances the physics by
``period_s`` and returns at once, for envs and experiments) and real time (``realtime=True``;
``wait_period`` additionally paces to the wall clock, for the control thread behind
lerobot-record / lerobot-teleoperate). ``RobotState.t`` is simulated time in both.

Thread safety: the control thread steps the physics while LeRobot's main thread reads cameras
and the task state; every access to the MuJoCo data holds one lock, and rendering only holds it
while copying the scene (the GL work runs outside it).
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable

import numpy as np

from lerobot_ff.control.driver import DriverError, RobotState
from lerobot_ff.sim import scene

os.environ.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering unless the user chose
import mujoco  # noqa: E402

CAMERAS = ("front", "wrist")
GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2, must match the model's option/gravity (checked)
IK_DAMPING = 1e-2  # m (and rad): damped least squares keeps joint rates bounded near singularities
JOINT_SPEED_LIMIT = np.pi  # rad/s, UR5e: 180 deg/s on every joint
FOLLOWING_ERROR_LIMIT = 0.05  # rad: the servo target never runs further ahead of the joint
STOP_DECELERATION = 10.0  # m/s^2 (and rad/s^2), ur_rtde's speedStop default
SPIN_MARGIN_S = 5e-4  # s: sleep until this close to the period's end, then spin
MAX_LAG_S = 0.5  # s: real time this far behind the wall clock (a stall) restarts its schedule


def _rotvec_to_quat(rotvec: np.ndarray, out: np.ndarray) -> None:
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        out[:] = (1.0, 0.0, 0.0, 0.0)
    else:
        mujoco.mju_axisAngle2Quat(out, rotvec / angle, angle)


def _check_vector(name: str, value, size: int) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DriverError(f"{name} must be {size} finite numbers, got {value!r}") from exc
    if array.shape != (size,) or not all(map(math.isfinite, array.tolist())):
        raise DriverError(f"{name} must be {size} finite numbers, got {value!r}")
    return array


def _check_duration(name: str, value: float) -> None:
    if not (np.isfinite(value) and value >= 0):
        raise DriverError(f"{name} must be a non-negative number of seconds, got {value!r}")


def _check_positive(name: str, value: float, unit: str) -> float:
    if not (np.isfinite(value) and value > 0):
        raise DriverError(f"{name} must be a positive number of {unit}, got {value!r}")
    return float(value)


class MujocoGripper:
    """The simulated parallel-jaw gripper (:class:`lerobot_ff.control.driver.Gripper`): 0 open, 1 closed."""

    def __init__(self, driver: MujocoDriver):
        self._driver = driver
        model = driver.model
        self.actuator = model.actuator("gripper").id
        self._qadr = model.joint("left_finger_joint").qposadr[0]
        self.stroke_m = float(model.actuator("gripper").ctrlrange[1])  # finger travel, m

    def connect(self) -> None:
        """Nothing to open: the gripper is part of the model."""

    def disconnect(self) -> None:
        """Nothing to close; the fingers keep their target."""

    def move(self, position: float) -> None:
        """Drive the fingers towards ``position`` in [0, 1] (clipped); returns at once."""
        if not np.isfinite(position):
            raise DriverError(f"gripper position must be a finite number in [0, 1], got {position!r}")
        with self._driver.lock:
            self._driver.data.ctrl[self.actuator] = float(np.clip(position, 0.0, 1.0)) * self.stroke_m

    def position(self) -> float:
        """Measured finger position in [0, 1]."""
        with self._driver.lock:
            return min(max(float(self._driver.data.qpos[self._qadr]) / self.stroke_m, 0.0), 1.0)


class MujocoDriver:
    """The cube-in-hole scene behind the driver contract.

    period_s: control period, s; the physics runs ceil(period_s / model timestep) substeps per period.
    realtime: pace ``wait_period`` to the wall clock (control thread) instead of returning at once.
    seed: seeds the scene randomisation (cube start pose, the cone's direction at every drop); None
        draws fresh entropy.
    camera_size: (width, height) px of ``render``; None disables rendering.
    """

    wrench_frame = "base"

    def __init__(
        self,
        period_s: float = 0.002,
        realtime: bool = False,
        seed: int | None = None,
        camera_size: tuple[int, int] | None = (640, 480),
    ):
        self.period_s = _check_positive("period_s", period_s, "seconds")
        self.realtime = bool(realtime)
        if camera_size is not None and (len(camera_size) != 2 or min(camera_size) < 1):
            raise ValueError(f"camera_size must be (width, height) in pixels or None, got {camera_size!r}")
        self.camera_size = None if camera_size is None else (int(camera_size[0]), int(camera_size[1]))
        self.lock = threading.RLock()
        self.model = mujoco.MjModel.from_xml_path(str(scene.SCENE_XML))
        if not np.allclose(self.model.opt.gravity, GRAVITY):
            raise ValueError(f"the scene's gravity {self.model.opt.gravity} differs from {GRAVITY}")
        self.substeps = max(1, int(np.ceil(self.period_s / self.model.opt.timestep - 1e-9)))
        self.model.opt.timestep = self.period_s / self.substeps
        self.data = mujoco.MjData(self.model)
        self._ids()
        self._allocate()
        mujoco.mj_forward(self.model, self.data)
        self.hole = scene.HoleGeometry.from_model(self.model, self.data)
        self._cone_geom = self.model.geom("cone").id
        self._cone_pos = self.model.geom_pos[self._cone_geom].copy()  # compiled, fixture frame
        self._cone_quat = self.model.geom_quat[self._cone_geom].copy()
        self._cone_modelled = scene.cone_drop_direction(self.model, self.data)  # rad, as compiled
        self._leg_gaps = scene.leg_gap_directions(self.model, self.data)
        self.cone_direction = self._cone_modelled  # rad (base frame): where the next drop goes
        self._cube_in_hole = False  # the cube was in the hole region at the last period
        self.gripper = MujocoGripper(self)
        self.default_tcp_offset = self._tcp_offset()
        self.tcp_offset = self.default_tcp_offset.copy()
        self.payload = (0.0, np.zeros(3))  # kg, m: stored only (the model's tool is compensated exactly)
        self._wrench_bias = np.zeros(6)
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        self._connected = False
        self._wall_due: float | None = None  # perf_counter s at which the current period ends (real time)
        self.period_hooks: list[Callable[[float], None]] = []  # called with the time after every period
        self._rng = np.random.default_rng(seed)
        self.reset_scene(None)

    # --- set-up ---------------------------------------------------------------------------------

    def _ids(self) -> None:
        m = self.model
        arm_dof = [m.joint(n).dofadr[0] for n in scene.ARM_JOINTS]
        arm_qadr = [m.joint(n).qposadr[0] for n in scene.ARM_JOINTS]
        arm_act = [m.actuator(n.removesuffix("_joint")).id for n in scene.ARM_JOINTS]
        if not (arm_dof == arm_qadr == arm_act == list(range(6))):
            raise ValueError("the scene must list the arm's six joints and servos first, in order")
        self._flange_site = m.site("flange").id
        self._tcp_site = m.site("tcp").id
        self._ft_site = m.site("ft_sensor").id
        self._cube_body = m.body("cube").id
        cube_joint = m.joint("cube_joint")
        self._cube_qadr = cube_joint.qposadr[0]
        self._cube_dofadr = cube_joint.dofadr[0]
        self._force_adr = m.sensor("ft_force").adr[0]
        self._torque_adr = m.sensor("ft_torque").adr[0]
        self._tool_body = m.body("tool").id
        self._tool_weight = m.body_subtreemass[self._tool_body] * GRAVITY  # N
        self._tool_bodies = [b for b in range(m.nbody) if self._in_subtree(b, self._tool_body)]
        self._kv_over_kp = -m.actuator_biasprm[:6, 2] / m.actuator_gainprm[:6, 0]  # s, velocity feedforward

    def _allocate(self) -> None:
        """Buffers of the per-substep servo and the state read-out: nothing is allocated per tick."""
        nv = self.model.nv
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._jac = np.zeros((6, 6))
        self._jjt = np.zeros((6, 6))
        self._jjt_diag = self._jjt.reshape(-1)[::7]  # view of the diagonal
        self._ik_y = np.zeros(6)
        self._q_target = np.zeros(6)  # rad, servo targets
        self._qd = np.zeros(6)  # rad/s, joint rates from the IK
        self._twist = np.zeros(6)  # [m/s; rad/s], TCP twist being executed (ramped)
        self._twist_target = np.zeros(6)
        self._delta = np.zeros(6)
        self._acceleration = STOP_DECELERATION
        self._pose_mode = False  # servoL (pose target) instead of speedL (twist)
        self._pose_pos = np.zeros(3)
        self._pose_quat = np.zeros(4)
        self._pose_time_constant = 0.1  # s
        self._quat = np.zeros(4)
        self._quat_tmp = np.zeros(4)
        self._vec = np.zeros(3)
        self._vec2 = np.zeros(3)
        self._vel6 = np.zeros(6)

    # --- the driver contract ----------------------------------------------------------------------

    def connect(self) -> None:
        with self.lock:
            self._connected = True
            self._wall_due = None

    def disconnect(self) -> None:
        """Stop at once (hold the current joint positions) and close the renderers; idempotent."""
        with self.lock:
            self._hold()
            self._connected = False
            for renderer in self._renderers.values():
                renderer.close()
            self._renderers.clear()

    def now(self) -> float:
        """s, simulated time."""
        return float(self.data.time)

    def read_state(self) -> RobotState:
        self._require_connected("read_state")
        with self.lock:
            pose = np.empty(6)
            pose[:3] = self.data.site_xpos[self._tcp_site]
            mujoco.mju_mat2Quat(self._quat, self.data.site_xmat[self._tcp_site])
            mujoco.mju_quat2Vel(self._vec, self._quat, 1.0)
            pose[3:] = self._vec
            mujoco.mj_objectVelocity(
                self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._tcp_site, self._vel6, 0
            )
            twist = np.empty(6)
            twist[:3] = self._vel6[3:]
            twist[3:] = self._vel6[:3]
            wrench = self._wrench()
            wrench -= self._wrench_bias
            return RobotState(
                t=float(self.data.time),
                tcp_pose=pose,
                tcp_twist=twist,
                wrench=wrench,
                joint_positions=self.data.qpos[:6].copy(),
            )

    def command_twist(self, twist: np.ndarray, acceleration: float, dt: float) -> None:
        """speedL: ramp the TCP twist (6,) [m/s; rad/s] to ``twist`` at ``acceleration`` m/s^2 (rad/s^2
        for the rotation, like URScript's default) and hold it until the next command. ``dt`` (s) is
        speedL's return time; lock-step has nothing to wait for, so it is only checked."""
        self._require_connected("command_twist")
        twist = _check_vector("twist", twist, 6)
        acceleration = _check_positive("acceleration", acceleration, "m/s^2")
        _check_duration("dt", dt)
        with self.lock:
            self._twist_target[:] = twist
            self._acceleration = acceleration
            self._pose_mode = False

    def command_pose(self, pose: np.ndarray, dt: float, lookahead_time: float, gain: float) -> None:
        """servoL: servo the TCP towards ``pose`` (6,) with the twist e / (lookahead_time + 1/gain),
        e the pose error (position; rotation vector of R_d R^T): a proportional servo of gain
        ``gain`` (1/s) behind a lookahead filter of ``lookahead_time`` (s). ``dt`` as in speedL."""
        self._require_connected("command_pose")
        pose = _check_vector("pose", pose, 6)
        lookahead_time = _check_positive("lookahead_time", lookahead_time, "seconds")
        gain = _check_positive("gain", gain, "1/s")
        _check_duration("dt", dt)
        with self.lock:
            self._pose_pos[:] = pose[:3]
            _rotvec_to_quat(pose[3:], self._pose_quat)
            self._pose_time_constant = max(lookahead_time + 1.0 / gain, 2 * self.model.opt.timestep)
            self._pose_mode = True

    def stop(self) -> None:
        """speedStop: decelerate the TCP to rest at 10 m/s^2."""
        with self.lock:
            self._twist_target[:] = 0.0
            self._acceleration = STOP_DECELERATION
            self._pose_mode = False

    def zero_wrench(self) -> None:
        """zeroFtSensor: the current reading becomes the sensor's zero."""
        with self.lock:
            self._wrench_bias[:] = self._wrench()

    def set_payload(self, mass_kg: float, cog_m: np.ndarray) -> None:
        """Stored only: the simulated sensor is compensated for the model's own tool exactly, and a
        grasped cube is part of the environment (as on the real robot with payload = gripper)."""
        if not (np.isfinite(mass_kg) and mass_kg >= 0):
            raise DriverError(f"mass_kg must be a non-negative number of kg, got {mass_kg!r}")
        self.payload = (float(mass_kg), _check_vector("cog_m", cog_m, 3).copy())

    def set_tcp(self, tcp_offset: np.ndarray) -> None:
        """Pose (6,) of the TCP in the flange frame (m, rotation vector rad); poses, twists, wrench
        torques and commands refer to it from now on (it moves the model's "tcp" site)."""
        offset = _check_vector("tcp_offset", tcp_offset, 6)
        with self.lock:
            self.tcp_offset = offset.copy()
            self.model.site_pos[self._tcp_site] = offset[:3]
            _rotvec_to_quat(offset[3:], self.model.site_quat[self._tcp_site])
            mujoco.mj_forward(self.model, self.data)

    def init_period(self) -> float:
        """Start of a control period: s, simulated time.

        Real time keeps a fixed wall-clock schedule (periods end at start + k period_s): a late
        period is caught up by the next ones, so simulated time does not drift behind the wall
        clock (LeRobot's frame timestamps); after a stall of more than MAX_LAG_S it restarts."""
        now = time.perf_counter()
        if self._wall_due is None or now - self._wall_due > MAX_LAG_S:
            self._wall_due = now
        return float(self.data.time)

    def wait_period(self, period_start: float) -> None:
        """Advance the physics by ``period_s``, call ``period_hooks`` (outside the lock) and, in real
        time, wait for the period's wall-clock end."""
        with self.lock:
            for _ in range(self.substeps):
                self._servo()
                mujoco.mj_step2(self.model, self.data)
                mujoco.mj_step1(self.model, self.data)
            self._monitor_task()
        for hook in self.period_hooks:
            hook(float(self.data.time))
        if self.realtime:
            self._wall_due += self.period_s
            deadline = self._wall_due
            remaining = deadline - time.perf_counter()
            if remaining > SPIN_MARGIN_S:
                time.sleep(remaining - SPIN_MARGIN_S)
            while time.perf_counter() < deadline:
                pass

    # --- the scene --------------------------------------------------------------------------------

    def reset_scene(self, seed: int | None) -> None:
        """New trial: robot at home with the gripper open and at rest, the cube at a random resting
        place on the table and the cone aimed at a random gap (from ``seed``, or the driver's
        generator when None; the cube is drawn first). The clock keeps running (simulated time never
        goes back)."""
        with self.lock:
            if seed is not None:
                self._rng = np.random.default_rng(seed)
            t = self.data.time
            mujoco.mj_resetData(self.model, self.data)
            self.data.time = t
            self.data.qpos[:6] = scene.HOME_JOINT_POSITIONS
            self.data.ctrl[self.gripper.actuator] = 0.0
            self._hold()
            position, yaw = scene.random_cube_pose(self._rng, self.hole.cube_half)
            self.aim_cone(scene.random_drop_direction(self._rng, self._leg_gaps))
            self.place_cube(position, yaw)
            self.monitor = scene.TaskMonitor(self.hole, start_t=float(t))

    def aim_cone(self, direction: float) -> None:
        """Turn the cone about the hole axis so that it drops the next cube towards ``direction``
        (rad, base frame; the randomisation keeps it near the middle of a gap between the legs).
        It takes effect at the next physics step (or ``mj_forward``); never turn it under a cube."""
        if not np.isfinite(direction):
            raise ValueError(f"direction must be a finite angle in rad, got {direction!r}")
        turn = float(direction) - self._cone_modelled
        c, s = np.cos(turn), np.sin(turn)
        with self.lock:
            x, y, z = self._cone_pos
            self.model.geom_pos[self._cone_geom] = (c * x - s * y, s * x + c * y, z)
            mujoco.mju_mulQuat(
                self.model.geom_quat[self._cone_geom],
                np.array([np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)]),
                self._cone_quat,
            )
            self.cone_direction = float(np.arctan2(np.sin(direction), np.cos(direction)))

    def place_cube(self, position: np.ndarray, yaw: float = 0.0) -> None:
        """Put the cube at rest with its centre at ``position`` (3,) m and ``yaw`` rad (set-ups between
        trials and physics tests; never during a trial). Placing it in the hole region does not
        count as entering it: the cone keeps its direction."""
        position = _check_vector("position", position, 3)
        with self.lock:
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

    @property
    def trial_start_s(self) -> float:
        """s: driver time of the last ``reset_scene`` (a new trial)."""
        return self.monitor.start_t

    def cube_pose(self) -> np.ndarray:
        """(6,) the cube's pose in the base frame: centre m, rotation vector rad."""
        with self.lock:
            rotvec = np.zeros(3)
            mujoco.mju_quat2Vel(rotvec, self.data.xquat[self._cube_body], 1.0)
            return np.concatenate([self.data.xpos[self._cube_body], rotvec])

    def task_state(self) -> dict:
        """The trial so far: ``success`` (cube through the hole, latched), ``completion_time_s``
        (s from the reset to success, None before), ``insertion_force_peak_n`` (N, largest |F| at the
        wrist while the cube was in the hole region), ``insertions`` (times through the hole since
        the reset: trials in a row), ``cube_pose`` (6,), ``cube_in_hole_region``, ``trial_time_s``
        (s since the reset)."""
        with self.lock:
            cube = self.cube_pose()
            return {
                "success": self.monitor.success,
                "completion_time_s": self.monitor.completion_time_s,
                "insertion_force_peak_n": self.monitor.insertion_force_peak_n,
                "insertions": self.monitor.insertions,
                "cube_pose": cube,
                "cube_in_hole_region": self.hole.in_hole_region(cube[:3]),
                "trial_time_s": float(self.data.time) - self.monitor.start_t,
            }

    def render(self, camera: str, size: tuple[int, int] | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image from ``camera`` ("front" or "wrist") at ``size`` (width, height) px,
        the driver's ``camera_size`` by default. Call it from one thread (its GL context's)."""
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; expected one of {CAMERAS}")
        size = size or self.camera_size
        if size is None:
            raise DriverError("rendering is off (camera_size=None); pass a size or build the driver with one")
        renderer = self._renderer(size)
        with self.lock:
            renderer.update_scene(self.data, camera)
        return renderer.render()

    def _renderer(self, size: tuple[int, int]) -> mujoco.Renderer:
        width, height = int(size[0]), int(size[1])
        if (width, height) not in self._renderers:
            vis = self.model.vis.global_
            vis.offwidth, vis.offheight = max(vis.offwidth, width), max(vis.offheight, height)
            renderer = mujoco.Renderer(self.model, height=height, width=width)
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
                renderer.scene.flags[flag] = False
            self._renderers[(width, height)] = renderer
        return self._renderers[(width, height)]

    # --- internals (the caller holds the lock) ------------------------------------------------------

    def _require_connected(self, what: str) -> None:
        if not self._connected:
            raise DriverError(f"{what}: the MuJoCo driver is not connected; call connect() first")

    def _tcp_offset(self) -> np.ndarray:
        """(6,) the model's "tcp" site in the flange frame (both sites of wrist_3_link)."""
        flange_quat = self.model.site_quat[self._flange_site]
        if not np.allclose(self.model.site_pos[self._flange_site], 0) or not np.allclose(
            flange_quat, [1, 0, 0, 0]
        ):
            raise ValueError("the flange site must be the origin of wrist_3_link")
        rotvec = np.zeros(3)
        mujoco.mju_quat2Vel(rotvec, self.model.site_quat[self._tcp_site], 1.0)
        return np.concatenate([self.model.site_pos[self._tcp_site], rotvec])

    def _hold(self) -> None:
        """Come to rest where the joints are now (servo targets = joint positions, no twist)."""
        self._q_target[:] = self.data.qpos[:6]
        self._qd[:] = 0.0
        self._twist[:] = 0.0
        self._twist_target[:] = 0.0
        self._pose_mode = False
        self.data.ctrl[:6] = self._q_target

    def _wrench(self) -> np.ndarray:
        """(6,) [N; N m] the environment applies to the tool, base frame, torque about the TCP.

        MuJoCo's force/torque sensors report, in the site frame, what the flange exerts on the tool
        (the sensor site's body and everything below it); at rest that balances the tool's weight and
        the environment's push, so the push is minus the reading minus the weight."""
        d = self.data
        wrench = np.empty(6)
        site_mat = d.site_xmat[self._ft_site]
        site_pos = d.site_xpos[self._ft_site]
        force, torque = wrench[:3], wrench[3:]
        mujoco.mju_mulMatVec3(force, site_mat, d.sensordata[self._force_adr : self._force_adr + 3])
        mujoco.mju_mulMatVec3(torque, site_mat, d.sensordata[self._torque_adr : self._torque_adr + 3])
        force += self._tool_weight
        force *= -1.0
        mujoco.mju_sub3(self._vec, d.subtree_com[self._tool_body], site_pos)
        mujoco.mju_cross(self._vec2, self._vec, self._tool_weight)
        torque += self._vec2
        torque *= -1.0  # environment's torque about the site
        mujoco.mju_sub3(self._vec, site_pos, d.site_xpos[self._tcp_site])
        mujoco.mju_cross(self._vec2, self._vec, force)
        torque += self._vec2  # ... about the TCP
        return wrench

    def _servo(self) -> None:
        """One physics substep of the UR-like servo: twist -> joint rates (DLS IK) -> servo targets."""
        h = self.model.opt.timestep
        if self._pose_mode:
            self._pose_error()
            self._twist *= 1.0 / self._pose_time_constant
        else:
            self._ramp_twist(h)
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._tcp_site)
        self._jac[:3] = self._jacp[:, :6]
        self._jac[3:] = self._jacr[:, :6]
        mujoco.mju_mulMatMatT(self._jjt, self._jac, self._jac)
        self._jjt_diag += IK_DAMPING**2
        mujoco.mju_cholFactor(self._jjt, 0.0)
        mujoco.mju_cholSolve(self._ik_y, self._jjt, self._twist)
        mujoco.mju_mulMatTVec(self._qd, self._jac, self._ik_y)
        fastest = float(np.abs(self._qd).max()) / JOINT_SPEED_LIMIT
        if fastest > 1.0:
            self._qd *= 1.0 / fastest
        mujoco.mju_addToScl(self._q_target, self._qd, h)
        lead = self._q_target - self.data.qpos[:6]
        if float(np.abs(lead).max()) > FOLLOWING_ERROR_LIMIT:
            np.clip(lead, -FOLLOWING_ERROR_LIMIT, FOLLOWING_ERROR_LIMIT, out=lead)
            self._q_target[:] = self.data.qpos[:6] + lead
        ctrl = self.data.ctrl[:6]
        mujoco.mju_scl(ctrl, self._qd, 1.0)
        ctrl *= self._kv_over_kp
        ctrl += self._q_target

    def _ramp_twist(self, h: float) -> None:
        """Move the executed twist towards the target by at most acceleration * h per part."""
        step = self._acceleration * h
        mujoco.mju_sub(self._delta, self._twist_target, self._twist)
        for part in (self._delta[:3], self._delta[3:]):
            norm = mujoco.mju_norm3(part)
            if norm > step:
                part *= step / norm
        self._twist += self._delta

    def _pose_error(self) -> None:
        """``_twist`` = servo target minus TCP: position (m) and rotation vector of R_d R^T (rad)."""
        mujoco.mju_sub3(self._twist[:3], self._pose_pos, self.data.site_xpos[self._tcp_site])
        mujoco.mju_mat2Quat(self._quat, self.data.site_xmat[self._tcp_site])
        mujoco.mju_negQuat(self._quat_tmp, self._quat)
        mujoco.mju_mulQuat(self._quat, self._pose_quat, self._quat_tmp)
        mujoco.mju_quat2Vel(self._twist[3:], self._quat, 1.0)

    def _in_subtree(self, body: int, root: int) -> bool:
        while body > 0:
            if body == root:
                return True
            body = self.model.body_parentid[body]
        return False

    def _contact_force(self) -> float:
        """N: magnitude of the force the environment applies to the tool, from the F/T reading with
        the tool's own weight *and inertia* removed (sum over its bodies of m (a - g), which MuJoCo's
        accelerations give exactly): what the fixture, through the held cube, pushes. The driver's
        ``read_state`` wrench keeps the inertia in, as a real sensor does."""
        d, total = self.data, self._vec2
        mujoco.mju_mulMatVec3(
            total, d.site_xmat[self._ft_site], d.sensordata[self._force_adr : self._force_adr + 3]
        )
        total *= -1.0
        for body in self._tool_bodies:
            mujoco.mj_objectAcceleration(self.model, d, mujoco.mjtObj.mjOBJ_BODY, body, self._vel6, 0)
            mujoco.mju_addToScl3(total, self._vel6[3:], self.model.body_mass[body])
        return mujoco.mju_norm3(total)

    def _monitor_task(self) -> None:
        cube = self.data.xpos[self._cube_body]
        in_hole = self.hole.in_hole_region(cube)
        if in_hole and not self._cube_in_hole and cube[2] > self.hole.top_z:
            # entering from above: the cone is at least the plate's thickness below the cube
            self.aim_cone(scene.random_drop_direction(self._rng, self._leg_gaps))
        self._cube_in_hole = in_hole
        force = self._contact_force() if in_hole else 0.0
        self.monitor.update(float(self.data.time), cube, force)
