"""What differs between ``ur_ff``'s two backends, in one object each: the driver, the gripper, the
cameras and whether the control loop runs in real time.

- :class:`RtdeBackend`: a Universal Robot over ur_rtde (:class:`~.drivers.rtde.RtdeDriver`), an
  optional Robotiq gripper, LeRobot cameras (``--robot.cameras``), always real time;
- :class:`MujocoBackend`: the cube-in-hole simulation (:class:`lerobot_ff.sim.driver.MujocoDriver`,
  imported at connect), its own gripper, its scene cameras (``--robot.sim_cameras``, rendered by
  the driver in parallel), lock-step unless ``sim_realtime``.

The simulation's cameras stay the driver's rather than LeRobot ``Camera`` objects (so
``--robot.cameras`` is the hardware's and ``--robot.sim_cameras`` the simulation's): one
``render_all`` renders the cameras of one instant in parallel (0.83x the time of one after the
other, ``lerobot-ff bench sim``), which per-camera ``read_latest`` calls would lose, and such a
camera would need the driver, which exists only once the robot connects.
"""

from __future__ import annotations

from lerobot.cameras import make_cameras_from_configs

from lerobot_ff.control.driver import Driver, Gripper

from .config_ur_ff import UrFfConfig
from .drivers.rtde import RtdeDriver
from .robotiq import RobotiqGripper


class RtdeBackend:
    """A UR over ur_rtde, with LeRobot's cameras."""

    clock = RtdeDriver.clock  # s; the system's monotonic clock, read alike in every process

    def __init__(self, config: UrFfConfig):
        self.config = config
        self.realtime = True
        self.cameras = make_cameras_from_configs(config.cameras)

    def camera_features(self) -> dict[str, tuple]:
        return {name: (cfg.height, cfg.width, 3) for name, cfg in self.config.cameras.items()}

    def make_driver(self) -> Driver:
        cfg = self.config
        return RtdeDriver(
            cfg.robot_ip,
            period_s=1.0 / cfg.control_rate_hz,
            watchdog_min_frequency_hz=cfg.watchdog_min_frequency_hz,
        )

    def make_gripper(self, driver: Driver) -> Gripper | None:
        if self.config.gripper == "robotiq":
            return RobotiqGripper(self.config.robot_ip, port=self.config.gripper_port)
        return None

    def connect_cameras(self, driver: Driver) -> None:
        for camera in self.cameras.values():
            camera.connect()

    def images(self, driver: Driver) -> dict:
        return {name: camera.read_latest() for name, camera in self.cameras.items()}

    def disconnect_cameras(self) -> None:
        for camera in self.cameras.values():
            if camera.is_connected:
                camera.disconnect()


class MujocoBackend:
    """The MuJoCo simulation, its gripper and its scene cameras."""

    clock = None  # simulated time: only the driver knows it

    def __init__(self, config: UrFfConfig):
        self.config = config
        self.realtime = config.sim_realtime
        self.cameras: dict = {}  # no LeRobot cameras: the scene's are rendered by the driver

    def camera_features(self) -> dict[str, tuple]:
        return {name: (size[1], size[0], 3) for name, size in self.config.sim_cameras.items()}

    def make_driver(self) -> Driver:
        from lerobot_ff.sim.driver import MujocoDriver  # mujoco loads when a simulated robot connects

        cfg = self.config
        return MujocoDriver(
            period_s=1.0 / cfg.control_rate_hz,
            realtime=cfg.sim_realtime,
            seed=cfg.sim_seed,
            camera_size=next(iter(cfg.sim_cameras.values()), None),
        )

    def make_gripper(self, driver) -> Gripper:
        return driver.gripper

    def connect_cameras(self, driver) -> None:
        driver.render_all(self.config.sim_cameras)  # set up the renderers now, so the first frame is on time

    def images(self, driver) -> dict:
        return driver.render_all(self.config.sim_cameras)

    def disconnect_cameras(self) -> None:
        """The renderers close with the driver."""


def make_backend(config: UrFfConfig) -> RtdeBackend | MujocoBackend:
    return {"rtde": RtdeBackend, "mujoco": MujocoBackend}[config.backend](config)
