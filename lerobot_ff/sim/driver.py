"""``MujocoDriver``: the ``ur_ff`` robot's simulation backend (the cube-in-hole scene), a thin facade.

It implements :class:`lerobot_ff.control.driver.Driver` the way a UR controller executes RTDE
commands, from four pieces that share one MuJoCo model and data:

- :class:`lerobot_ff.sim.arm.ArmServo`: speedL / servoL through differential IK into the arm's
  joint position servos;
- :class:`lerobot_ff.sim.wrist.WristSensor`: the wrist force/torque sensor (``read_state``'s wrench);
- :class:`lerobot_ff.sim.task.CubeInHoleTask`: the trial (cube start, the cone's drops, success,
  insertion force, the placement probe and the failure cause);
- :class:`lerobot_ff.sim.cameras.SceneCameras`: camera images (``render``; ``render_all``: the cameras of
  one instant, rendered in parallel).

Two ways to run, same code: lock-step (``realtime=False``; ``wait_period`` advances the physics by
``period_s`` and returns at once, for envs and experiments) and real time (``realtime=True``;
``wait_period`` additionally paces to the wall clock, for the control thread behind
lerobot-record / lerobot-teleoperate). ``RobotState.t`` is simulated time in both.

Thread safety: the control thread steps the physics while LeRobot's main thread reads cameras
and the task state; every access to the MuJoCo data holds one lock (:attr:`MujocoDriver.lock`),
and rendering only holds it while copying the scene (the GL work runs outside it).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Mapping

import numpy as np

from lerobot_ff.control.driver import DriverError, RobotState
from lerobot_ff.control.loop import wait_until
from lerobot_ff.sim import scene
from lerobot_ff.sim.arm import JOINT_SPEED_LIMIT, ArmServo, inverse_kinematics, rotvec_to_quat
from lerobot_ff.sim.cameras import SceneCameras
from lerobot_ff.sim.headless import mujoco
from lerobot_ff.sim.task import CubeInHoleTask
from lerobot_ff.sim.wrist import GRAVITY, WristSensor

MAX_LAG_S = 0.5  # s: real time this far behind the wall clock (a stall) restarts its schedule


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
    joint_speed_limit_radps = JOINT_SPEED_LIMIT  # the arm's joints (UR5e), for the reach check
    same_kinematics_every_instance = True  # one model: the reach check is made once per process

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
        self._flange_site = self.model.site("flange").id
        self._tcp_site = self.model.site("tcp").id
        self.arm = ArmServo(self.model, self.data, self._tcp_site)
        mujoco.mj_forward(self.model, self.data)
        self.sensor = WristSensor(self.model, self.data, self._tcp_site)
        self.task = CubeInHoleTask(self.model, self.data, self.sensor, np.random.default_rng(seed))
        self.hole = self.task.hole
        self.gripper = MujocoGripper(self)
        self.cameras = SceneCameras(self.model, self.data, self.lock, self.camera_size)
        self.default_tcp_offset = self._tcp_offset()
        self.tcp_offset = self.default_tcp_offset.copy()
        self.payload = (0.0, np.zeros(3))  # kg, m: stored only (the model's tool is compensated exactly)
        self._connected = False
        self._wall_due: float | None = None  # perf_counter s at which the current period ends (real time)
        self._ik_scratch: mujoco.MjData | None = None  # solve_pose's own data
        self.period_hooks: list[Callable[[float], None]] = []  # called with the time after every period
        self.reset_scene(None)

    # --- the driver contract ----------------------------------------------------------------------

    def connect(self) -> None:
        with self.lock:
            self._connected = True
            self._wall_due = None

    def disconnect(self) -> None:
        """Stop at once (hold the current joint positions) and close the renderers; idempotent."""
        with self.lock:
            self.arm.hold()
            self._connected = False
            self.cameras.close()

    def now(self) -> float:
        """s, simulated time."""
        return float(self.data.time)

    def read_state(self) -> RobotState:
        self._require_connected("read_state")
        with self.lock:
            return RobotState(
                t=float(self.data.time),
                tcp_pose=self.arm.tcp_pose(),
                tcp_twist=self.arm.tcp_twist(),
                wrench=self.sensor.reading(),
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
            self.arm.command_twist(twist, acceleration)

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
            self.arm.command_pose(pose, max(lookahead_time + 1.0 / gain, 2 * self.model.opt.timestep))

    def stop(self) -> None:
        """speedStop: decelerate the TCP to rest at 10 m/s^2."""
        with self.lock:
            self.arm.stop()

    def zero_wrench(self) -> None:
        """zeroFtSensor: the current reading becomes the sensor's zero."""
        with self.lock:
            self.sensor.zero()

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
            rotvec_to_quat(offset[3:], self.model.site_quat[self._tcp_site])
            mujoco.mj_forward(self.model, self.data)

    def solve_pose(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Inverse kinematics (:data:`lerobot_ff.control.reach.Solver`): joint positions (6,) rad
        nearest the current ones that put the TCP at ``pose`` (6,) (m, rad), and the TCP Jacobian
        there; None where the arm cannot reach it. The simulation's state is left untouched."""
        pose = _check_vector("pose", pose, 6)
        with self.lock:
            if self._ik_scratch is None:
                self._ik_scratch = mujoco.MjData(self.model)
            return inverse_kinematics(self.model, self._ik_scratch, self._tcp_site, pose, self.data.qpos[:6])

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
                self.arm.step(self.model.opt.timestep)
                mujoco.mj_step2(self.model, self.data)
                mujoco.mj_step1(self.model, self.data)
            self.task.after_period()
        for hook in self.period_hooks:
            hook(float(self.data.time))
        if self.realtime:
            self._wall_due += self.period_s
            wait_until(self._wall_due)

    # --- the task ---------------------------------------------------------------------------------

    def reset_scene(self, seed: int | None) -> None:
        """New trial: robot at home with the gripper open and at rest, the cube at a random resting
        place on the table and the cone aimed at a random gap (from ``seed``, or the driver's
        generator when None; the cube is drawn first). The clock keeps running (simulated time never
        goes back)."""
        with self.lock:
            if seed is not None:
                self.task.rng = np.random.default_rng(seed)
            t = self.data.time
            mujoco.mj_resetData(self.model, self.data)
            self.data.time = t
            self.data.qpos[:6] = scene.HOME_JOINT_POSITIONS
            self.data.ctrl[self.gripper.actuator] = 0.0
            self.arm.hold()
            self.task.start(t)

    def aim_cone(self, direction: float) -> None:
        """Turn the cone about the hole axis so that it drops the next cube towards ``direction``
        (rad, base frame; the randomisation keeps it near the middle of a gap between the legs).
        It takes effect at the next physics step (or ``mj_forward``); never turn it under a cube."""
        with self.lock:
            self.task.aim_cone(direction)

    def place_cube(self, position: np.ndarray, yaw: float = 0.0) -> None:
        """Put the cube at rest with its centre at ``position`` (3,) m and ``yaw`` rad (set-ups between
        trials and physics tests; never during a trial). Placing it in the hole region does not
        count as entering it: the cone keeps its direction."""
        position = _check_vector("position", position, 3)
        with self.lock:
            self.task.place_cube(position, yaw)

    @property
    def cone_direction(self) -> float:
        """rad (base frame): where the cone drops the next cube."""
        return self.task.cone_direction

    @property
    def monitor(self) -> scene.TaskMonitor:
        """The current trial's monitor (success, completion time, insertion force peak)."""
        return self.task.monitor

    @property
    def trial_start_s(self) -> float:
        """s: driver time of the last ``reset_scene`` (a new trial)."""
        return self.task.monitor.start_t

    def cube_pose(self) -> np.ndarray:
        """(6,) the cube's pose in the base frame: centre m, rotation vector rad."""
        with self.lock:
            return self.task.cube_pose()

    def cube_pose_in_hole(self) -> np.ndarray:
        """(6,) the cube's pose in the hole's frame (origin on the hole axis at the plate's top surface,
        axes the fixture's): centre m, rotation vector rad."""
        with self.lock:
            return self.task.cube_pose_in_hole()

    def task_state(self) -> dict:
        """The trial so far: ``success`` (cube through the hole, latched), ``completion_time_s``
        (s from the reset to success, None before), ``insertion_force_peak_n`` (N, largest |F| at the
        wrist while the cube was in the hole region), ``insertions`` (times through the hole since
        the reset: trials in a row), ``cube_pose`` (6,), ``cube_in_hole_region``, ``trial_time_s``
        (s since the reset)."""
        with self.lock:
            return self.task.state()

    def trial_outcome(self, force_stopped: bool) -> dict:
        """The trial's placement probe and its outcome as one cause, given whether the safety layer
        stopped the robot (:meth:`lerobot_ff.sim.task.CubeInHoleTask.outcome`)."""
        with self.lock:
            return self.task.outcome(force_stopped)

    # --- cameras ------------------------------------------------------------------------------------

    def render(self, camera: str, size: tuple[int, int] | None = None) -> np.ndarray:
        """(H, W, 3) uint8 image from ``camera`` ("front" or "wrist") at ``size`` (width, height) px,
        the driver's ``camera_size`` by default."""
        return self.cameras.render(camera, size)

    def render_all(self, sizes: Mapping[str, tuple[int, int] | None]) -> dict[str, np.ndarray]:
        """Images of one instant from several cameras, {camera: size (width, height) px or None for
        ``camera_size``}, rendered in parallel: {camera: (H, W, 3) uint8}."""
        return self.cameras.render_all(sizes)

    # --- internals ------------------------------------------------------------------------------------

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
