"""Configuration of the ``ur_ff`` robot (``--robot.type=ur_ff``)."""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field

from lerobot.cameras import CameraConfig
from lerobot.robots.config import RobotConfig

from lerobot_ff.control.loop import COMMAND_INTERFACES
from lerobot_ff.control.safety import SafetyLimits
from lerobot_ff.robots.ur_ff.drivers.rtde import check_watchdog_frequency
from lerobot_ff.trajectory.reference import INTERPOLATIONS, MODES

BACKENDS = ("rtde", "mujoco")
GRIPPERS = ("none", "robotiq")
REACH_CHECKS = ("warn", "error", "off")
ENVIRONMENT_FRAMES = ("base", "hole")  # sim_environment_state: the frame of the cube's pose
CELL_WORKSPACE_MIN_M = (-0.9, -0.9, 0.0)  # the cell's box (m), tighter than SafetyLimits' default
CELL_WORKSPACE_MAX_M = (0.9, 0.9, 1.0)


def _safety_limit_flags() -> type:
    """A dataclass with one field per :class:`SafetyLimits` field, of the same type and default:
    the flat ``--robot.<limit>`` flags (``--robot.max_linear_speed_mps=0.3``) with no copy of the
    list. The workspace box takes the cell's defaults and lists, so YAML and the CLI read it as
    ``[x, y, z]``."""
    hints = typing.get_type_hints(SafetyLimits)
    cell_box = {"workspace_min_m": CELL_WORKSPACE_MIN_M, "workspace_max_m": CELL_WORKSPACE_MAX_M}
    flags = []
    for limit in dataclasses.fields(SafetyLimits):
        described = {"custom_args": {"help": f"SafetyLimits.{limit.name} (lerobot_ff.control.safety)"}}
        if limit.name in cell_box:
            box = cell_box[limit.name]
            flag = field(default_factory=lambda box=box: list(box), metadata=described)
            flags.append((limit.name, list[float], flag))
        else:
            flags.append((limit.name, hints[limit.name], field(default=limit.default, metadata=described)))
    return dataclasses.make_dataclass("SafetyLimitFlags", flags, module=__name__)


SafetyLimitFlags = _safety_limit_flags()


def safety_limits(config: SafetyLimitFlags) -> SafetyLimits:
    """The config's limits as :class:`SafetyLimits` (validates them)."""
    values = {limit.name: getattr(config, limit.name) for limit in dataclasses.fields(SafetyLimits)}
    values["workspace_min_m"] = tuple(values["workspace_min_m"])
    values["workspace_max_m"] = tuple(values["workspace_max_m"])
    return SafetyLimits(**values)


@RobotConfig.register_subclass("ur_ff")
@dataclass
class UrFfConfig(RobotConfig, SafetyLimitFlags):
    """A Universal Robot (or its MuJoCo twin) under admittance control with feedforward.

    Units: m, rad, s, N, N m, kg. Gains are per axis group: translation and rotation. The safety
    limits are :class:`SafetyLimitFlags`: every field of
    :class:`lerobot_ff.control.safety.SafetyLimits`, with its default (the workspace box is the
    cell's), as a flat flag (``--robot.max_linear_speed_mps``).

    ``control_process`` (default None: on for the rtde backend, off for mujoco) runs the 500 Hz
    control loop in its own process, out of reach of the GIL of a policy and cameras in the
    LeRobot process (its comment below says what moves there and what it costs;
    docs/running-a-ur.md, *Where the control loop runs*).
    """

    # Robot and backend
    robot_ip: str = "192.168.1.102"
    backend: str = "rtde"  # "rtde" (hardware) or "mujoco" (lerobot_ff.sim)
    control_rate_hz: float = 500.0  # 500 on e-Series, 125 on CB3
    control_thread_priority: int | None = None  # SCHED_FIFO 1..99 for the control thread (needs CAP_SYS_NICE)
    # Run the 500 Hz control loop in its own process (rtde backend): a forked child owns the ur_rtde
    # driver (and its watchdog), the gripper, the control loop, its real-time thread and the telemetry
    # episodes; this robot object keeps the cameras and exchanges references, observations and
    # telemetry events with it over a pipe (robots/ur_ff/control_process.py). The policy's and the
    # cameras' Python then cannot hold the loop off through the GIL (`lerobot-ff bench control
    # --load`). Same reference modes, safety layer, failure semantics (a fault stops the robot there
    # and is raised from the next send_action; a dead child is raised too) and telemetry files. Each
    # send_action / get_observation costs a few round trips to the child (~0.2 ms each on the 2-core
    # development machine; with control_thread_priority the child answers at SCHED_FIFO one below the
    # control thread). None (the default): on with backend "rtde", off with "mujoco" (lock-step steps
    # the loop from send_action, and the cameras and cube are read from the simulation in this
    # process: True is refused there); False: the loop in a thread of this process.
    control_process: bool | None = None
    # rtde: the controller stops the robot if no command arrives for 1/f s (a frozen Python process);
    # None: off (not recommended: ur_rtde then keeps executing the last speedL twist)
    watchdog_min_frequency_hz: float | None = 10.0
    command_interface: str = "speedl"  # "speedl" (integrated twist) or "servol" (integrated pose)
    servo_lookahead_time_s: float = 0.1  # servoL only, 0.03..0.2
    servo_gain: float = 300.0  # servoL only, 100..2000

    # What actions mean (see lerobot_ff.trajectory.reference)
    reference_mode: str = "finite_difference"  # position | finite_difference | spline | stream
    action_fps: float = 30.0  # actions per second; the action period and spline knot spacing are 1/fps
    interpolation: str = "linear"  # finite_difference: "hold" or "linear"
    acceleration_feedforward: bool = True  # spline mode: feed the spline's acceleration forward
    spline_max_point_step: float | None = (
        0.05  # spline mode: largest control-point change (m / rad) per action
    )
    stream_cutoff_hz: float | None = 10.0  # stream mode: low-pass of the device's finite-difference velocity
    # Run a policy whose action space or recording controller does not match reference_mode (refused
    # otherwise: robots/ur_ff/policy_guard.py). Exists to run the paper's ablation, a policy trained on
    # feedforward data rolled out position-only; never needed for a matched policy.
    allow_mismatched_policy: bool = False
    # A policy on a policy server (LeRobot's async inference): its checkpoint's lerobot_ff.json copied
    # here, its pretrained_model folder, or its hub repo id. None: read from the client's
    # pretrained_name_or_path where this machine can (robots/ur_ff/policy_guard.py).
    policy_provenance: str | None = None

    # Admittance gains: K (N/m, N m/rad), virtual mass (kg, kg m^2), damping (None: critical)
    stiffness_translation: float = 800.0
    stiffness_rotation: float = 40.0
    mass_translation: float = 4.0
    mass_rotation: float = 0.08
    damping_translation: float | None = None
    damping_rotation: float | None = None

    # Tool
    tcp_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.15, 0.0, 0.0, 0.0])  # flange frame
    payload_mass_kg: float | None = None  # None: leave the controller's payload as configured on the pendant
    payload_cog_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.05])  # flange frame
    zero_ft_on_connect: bool = True  # zeroFtSensor at connect (robot at rest, nothing touching the tool)
    wrench_deadband_n: float = 2.0
    wrench_deadband_nm: float = 0.2
    wrench_cutoff_hz: float | None = 20.0
    gripper: str = "none"  # "none" or "robotiq" (rtde backend; the sim has its own gripper)
    gripper_port: int = 63352

    # At connect, sample the workspace box (3 points per axis, the tool as it is then) for points the
    # arm cannot reach, or (simulation) where translating at max_linear_speed_mps needs a joint beyond
    # its speed limit: there the arm cannot follow the commands and may leave the box. "warn" logs
    # them (once per process and box), "error" refuses to connect, "off" skips the check.
    workspace_reach_check: str = "warn"

    # Observations
    cameras: dict[str, CameraConfig] = field(default_factory=dict)  # hardware cameras (rtde backend)
    sim_cameras: dict[str, tuple[int, int]] = field(
        default_factory=dict
    )  # mujoco: name -> (width, height) px
    observe_twist: bool = False  # add x.vel .. rz.vel (measured TCP twist) to the observation
    # add fx.N .. tz.Nm: the conditioned wrench (N, N m, base frame) the admittance law got on the tick
    # of the observed pose (contracts.WRENCH_KEYS)
    observe_wrench: bool = False
    # add x_d.pos .. rz_d.pos: the reference pose (m, rotation vector rad, base frame) the controller
    # tracked on that tick; at K = 500 N/m the measured pose sits 10 mm from it per 5 N of contact
    observe_reference: bool = False

    # Simulation (backend "mujoco")
    sim_realtime: bool = (
        False  # True: control thread at wall-clock rate; False: each send_action steps one action period
    )
    sim_seed: int | None = None
    sim_environment_state: bool = (
        False  # add the cube's pose (contracts.ENVIRONMENT_STATE_KEYS) to the observation
    )
    # the frame of that pose: "base" (cube.x .. cube.rz) or "hole" (cube_in_hole.x .. cube_in_hole.rz:
    # origin on the hole axis at the plate's top surface, contracts.HOLE_FRAME_STATE_KEYS)
    sim_environment_frame: str = "base"

    # Control-rate telemetry: episode_XXXXXX.npz per recorded episode into <dataset root>/meta/ff_telemetry
    # (lerobot-ff convert reads it there). A directory here replaces that, and a connection that records
    # no dataset (lerobot-teleoperate, lerobot-rollout's base strategy) is saved whole as run_<time>.npz.
    telemetry_dir: str | None = None

    @property
    def runs_control_process(self) -> bool:
        """Whether the control loop runs in its own process: ``control_process``, or by default
        (None) on the rtde backend."""
        return self.backend == "rtde" if self.control_process is None else self.control_process

    def __post_init__(self):
        super().__post_init__()
        for name, value, valid in (
            ("backend", self.backend, BACKENDS),
            ("reference_mode", self.reference_mode, MODES),
            ("interpolation", self.interpolation, INTERPOLATIONS),
            ("command_interface", self.command_interface, COMMAND_INTERFACES),
            ("gripper", self.gripper, GRIPPERS),
            ("workspace_reach_check", self.workspace_reach_check, REACH_CHECKS),
            ("sim_environment_frame", self.sim_environment_frame, ENVIRONMENT_FRAMES),
        ):
            if value not in valid:
                raise ValueError(f"{name} must be one of {', '.join(valid)}; got {value!r}")
        for name in (
            "control_rate_hz",
            "action_fps",
            "stiffness_translation",
            "mass_translation",
            "mass_rotation",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.stiffness_rotation < 0:
            raise ValueError(f"stiffness_rotation must be >= 0, got {self.stiffness_rotation}")
        if len(self.tcp_offset) != 6 or len(self.payload_cog_m) != 3:
            raise ValueError(
                f"tcp_offset must have 6 values (m, rad) and payload_cog_m 3 (m); got {self.tcp_offset}, {self.payload_cog_m}"
            )
        if self.backend == "mujoco" and self.gripper != "none":
            raise ValueError(
                "gripper must be 'none' with backend 'mujoco' (the simulation brings its own gripper)"
            )
        if self.control_thread_priority is not None and not 1 <= self.control_thread_priority <= 99:
            raise ValueError(
                f"control_thread_priority must be in 1..99 (SCHED_FIFO) or None, got {self.control_thread_priority}"
            )
        check_watchdog_frequency(self.watchdog_min_frequency_hz, self.control_rate_hz)
        if self.control_process and self.backend != "rtde":
            raise ValueError(
                "control_process needs backend 'rtde': the MuJoCo backend's loop runs in this process "
                "(lock-step: each send_action steps it; its cameras and cube are read from the simulation here)"
            )
        if self.sim_environment_state and self.backend != "mujoco":
            raise ValueError(
                "sim_environment_state needs backend 'mujoco': the cube's pose is privileged simulation "
                f"state that no sensor of a real cell measures (backend is {self.backend!r})"
            )
        if self.sim_environment_frame != "base" and not self.sim_environment_state:
            raise ValueError(
                f"sim_environment_frame={self.sim_environment_frame!r} needs sim_environment_state: "
                "it is the frame of the cube's pose, which only sim_environment_state observes"
            )
        for name, size in self.sim_cameras.items():
            if len(size) != 2 or min(size) < 1:
                raise ValueError(f"sim_cameras[{name!r}] must be (width, height) in pixels, got {size}")
