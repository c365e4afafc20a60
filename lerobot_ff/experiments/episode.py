"""One lock-step cube-in-hole episode: ``ur_ff`` (MuJoCo backend) driven by the ``ff_scripted`` operator.

The robot, its controller, reference modes and safety layer are the ones every other entry point
uses (``lerobot_ff.robots.ur_ff.UrFf``); the operator is the ``FfScripted`` teleoperator. In
lock-step each ``send_action`` advances one action period (1 / rate s) of 500 Hz control, so
an episode runs as fast as the CPU allows.

Metrics of an episode (units in the names):

- ``success``: the cube went through the hole within ``timeout_s`` of simulated time;
- ``completion_time_s``: s from the scene's reset to success (NaN without success);
- ``transfer_rms_error_m``: the transfer phase's RMS tracking error. The transfer phase is every
  control tick during which the operator is in its ``TRANSFER`` phase: from the moment it starts
  moving the lifted cube towards the hole until it judges the robot has arrived above the hole
  and starts aligning. The error of a tick is the Euclidean distance between the reference TCP
  position and the measured one (telemetry ``x_d[:3]`` and ``x[:3]``, m); the metric is the root
  mean square over those ticks (NaN when the episode never reached that phase);
- ``insertion_force_peak_n``: the largest contact force at the wrist while the cube was in the
  hole region (the simulation's task monitor).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from lerobot_ff.control import ControlLoopError
from lerobot_ff.envs.sim_robot import sim_robot_config
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig

TRANSFER_PHASE = "transfer"


@dataclass(frozen=True)
class Controller:
    """How the robot turns actions into references, and what the operator sends."""

    reference_mode: str  # ur_ff reference_mode
    acceleration_feedforward: bool  # spline mode: feed the spline's acceleration forward
    action_space: str  # ff_scripted action_space: "pose" targets or "bspline" control points
    label: str  # for tables and plots


CONTROLLERS: dict[str, Controller] = {
    "position": Controller("position", False, "pose", "position only (baseline)"),
    "finite_difference": Controller("finite_difference", False, "pose", "finite-difference velocity FF"),
    "spline_velocity": Controller("spline", False, "bspline", "spline, velocity FF"),
    "spline_acceleration": Controller("spline", True, "bspline", "spline, velocity + acceleration FF"),
}
BASELINE = "position"
ROW_LABELS = {"ablation": "ablation: FF-trained, position-only rollout"}
"""Labels of result rows that are no controller (the policy study's ablation)."""


def label(name: str) -> str:
    """The table and plot label of a controller, or of another row of a results file (its name)."""
    return CONTROLLERS[name].label if name in CONTROLLERS else ROW_LABELS.get(name, name)


@dataclass(frozen=True)
class EpisodeConfig:
    """One episode. Units: Hz, N/m, kg, s."""

    controller: str = "finite_difference"  # a key of CONTROLLERS
    rate_hz: float = 15.0  # operator's reference update rate = robot action rate (spline knot rate)
    stiffness_n_per_m: float = 500.0  # translational stiffness K (rotation keeps ur_ff's default)
    mass_kg: float = 5.0  # translational virtual mass (critical damping)
    seed: int = 0  # the cube's start pose and the operator's misjudgements of it
    timeout_s: float = 20.0  # simulated time after which the episode counts as a failure
    keep_telemetry: bool = False  # return the control-rate log with the result
    operator: dict = field(default_factory=dict)  # other FfScriptedConfig fields (e.g. search_step_m)

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {list(CONTROLLERS)}, got {self.controller!r}")
        for name in ("rate_hz", "stiffness_n_per_m", "mass_kg", "timeout_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass
class EpisodeResult:
    """What an episode measured (see the module doc for the definitions)."""

    config: EpisodeConfig
    success: bool
    completion_time_s: float
    transfer_rms_error_m: float
    transfer_duration_s: float
    insertion_force_peak_n: float
    sim_time_s: float
    wall_time_s: float
    phases: list[tuple[float, str]]  # (s since the episode's start, phase the operator entered)
    error: str | None = None  # why the control loop stopped, if it did
    telemetry: dict[str, np.ndarray] | None = field(default=None, repr=False)

    def to_dict(self) -> dict:
        """JSON-ready record (NaN becomes None); the telemetry is left out."""
        record = {**asdict(self.config), **_metrics(self)}
        record.pop("keep_telemetry")
        if not record["operator"]:  # the records of the sweeps keep their keys
            record.pop("operator")
        return record


def _metrics(result: EpisodeResult) -> dict:
    def number(value: float) -> float | None:
        return None if math.isnan(value) else float(value)

    return {
        "success": result.success,
        "completion_time_s": number(result.completion_time_s),
        "transfer_rms_error_m": number(result.transfer_rms_error_m),
        "transfer_duration_s": result.transfer_duration_s,
        "insertion_force_peak_n": result.insertion_force_peak_n,
        "sim_time_s": result.sim_time_s,
        "wall_time_s": result.wall_time_s,
        "phases": [[t, phase] for t, phase in result.phases],
        "error": result.error,
    }


def phase_intervals(phases: list[tuple[float, str]], phase: str, end_s: float) -> list[tuple[float, float]]:
    """[start, end) intervals (s) the operator spent in ``phase``, from its phase log (the time it
    entered each phase, in order); the last phase lasts until ``end_s``."""
    intervals = []
    for (t, name), nxt in zip(phases, [*phases[1:], (end_s, None)], strict=True):
        if name == phase:
            intervals.append((t, nxt[0]))
    return intervals


def tracking_rms_m(telemetry: dict[str, np.ndarray], intervals: list[tuple[float, float]]) -> float:
    """m: RMS over the control ticks inside ``intervals`` of |x_d - x| (TCP position); NaN if none."""
    t = telemetry["t"]
    inside = np.zeros(t.shape, dtype=bool)
    for start, end in intervals:
        inside |= (t >= start) & (t < end)
    if not inside.any():
        return math.nan
    error = telemetry["x_d"][inside, :3] - telemetry["x"][inside, :3]
    return float(np.sqrt(np.mean(np.sum(error**2, axis=1))))


def controller_robot_config(
    controller: str, rate_hz: float, stiffness_n_per_m: float, mass_kg: float, seed: int, **settings
) -> UrFfConfig:
    """The simulated cell's ``ur_ff`` (:func:`~lerobot_ff.envs.sim_robot.sim_robot_config`) tracking
    with ``controller`` (a key of :data:`CONTROLLERS`) at ``rate_hz`` actions per s, translational
    stiffness N/m and mass kg, on scene ``seed``; ``settings``: other ``UrFfConfig`` fields."""
    mode = CONTROLLERS[controller]
    return sim_robot_config(
        reference_mode=mode.reference_mode,
        acceleration_feedforward=mode.acceleration_feedforward,
        action_fps=float(rate_hz),
        stiffness_translation=float(stiffness_n_per_m),
        mass_translation=float(mass_kg),
        sim_seed=int(seed),
        **settings,
    )


def make_devices(config: EpisodeConfig):
    """The ``ur_ff`` robot (MuJoCo, lock-step) and the ``ff_scripted`` operator, both connected."""
    controller = CONTROLLERS[config.controller]
    robot = UrFf(
        controller_robot_config(
            config.controller,
            config.rate_hz,
            config.stiffness_n_per_m,
            config.mass_kg,
            config.seed,
            id="experiment",
        )
    )
    teleop = FfScripted(
        FfScriptedConfig(
            rate_hz=float(config.rate_hz),
            action_space=controller.action_space,
            seed=int(config.seed),
            id="experiment",
            **config.operator,
        )
    )
    teleop.connect()
    robot.connect()  # the rendezvous attaches the operator to the robot's simulation
    return robot, teleop


def send_and_check(robot, action: dict) -> tuple[bool, str | None]:
    """Send one action to a lock-step ``ur_ff`` (one action period of simulation); returns whether
    the episode is over (the task succeeded, or a safety stop) and the stop's message."""
    try:
        robot.send_action(action)
    except ControlLoopError as exc:  # a safety stop ends the episode as a failure
        return True, str(exc)
    return bool(robot.driver.task_state()["success"]), None


def episode_end(robot, t0: float) -> tuple[dict, float, dict[str, np.ndarray]]:
    """At an episode's end: the task monitor's state, the simulated time since ``t0`` (s) and the
    control-rate telemetry from ``t0``."""
    return robot.driver.task_state(), robot.now() - t0, robot.loop.telemetry.arrays(t0)


def run_episode(config: EpisodeConfig) -> EpisodeResult:
    """Run one episode in lock-step until success or ``config.timeout_s`` of simulated time."""
    robot, teleop = make_devices(config)
    error = None
    try:
        t0 = robot.now()
        robot.start_episode(0, t0)
        phases: list[tuple[float, str]] = []
        wall = time.perf_counter()
        for _ in range(math.ceil(config.timeout_s * config.rate_hz)):
            action = teleop.get_action()
            phase = teleop.operator.phase.value
            if not phases or phases[-1][1] != phase:
                phases.append((robot.now() - t0, phase))
            over, error = send_and_check(robot, action)
            if over:
                break
        wall = time.perf_counter() - wall
        task, sim_time, telemetry = episode_end(robot, t0)
    finally:
        robot.disconnect()
        teleop.disconnect()
    transfer = phase_intervals(phases, TRANSFER_PHASE, sim_time)
    completion = task["completion_time_s"]
    return EpisodeResult(
        config=config,
        success=bool(task["success"]),
        completion_time_s=math.nan if completion is None else float(completion),
        transfer_rms_error_m=tracking_rms_m(telemetry, transfer),
        transfer_duration_s=float(sum(end - start for start, end in transfer)),
        insertion_force_peak_n=float(task["insertion_force_peak_n"]),
        sim_time_s=float(sim_time),
        wall_time_s=float(wall),
        phases=phases,
        error=error,
        telemetry=telemetry if config.keep_telemetry else None,
    )
