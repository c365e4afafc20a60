"""The scripted operator as a LeRobot teleoperator (type ``ff_scripted``) for the MuJoCo scene.

How it watches the robot: it lives in the same process as the ``ur_ff`` robot's MuJoCo backend and
holds a handle to that :class:`lerobot_ff.sim.driver.MujocoDriver`: the one given to
:meth:`FfScripted.attach` (a ``ur_ff`` robot or the driver itself). The stock CLIs never link the
two; the rendezvous (:mod:`lerobot_ff.rendezvous`) does: the newest ``ur_ff`` on the MuJoCo backend
connected in this process is attached, whichever of the two connects first. Each perception reads the TCP pose (``read_state``), the cube pose and the gripper from it,
on the simulated clock, which lock-step and real time share.

The operator looks and decides from the driver's period hook (every control period, on the
simulated clock, in lock-step and in real time alike), so how often ``get_action`` is called does
not limit how quickly it reacts. Outputs: ``get_action()`` publishes and returns ``ur_ff``'s action
keys (the pose target or B-spline control point, and the gripper). With
``attach(robot, stream=True)`` the operator instead publishes from the period hook and feeds the
robot's ``feed_stream`` at ``rate_hz`` (every control period when None), so the robot gets
references at the operator's rate whatever rate the recording runs at. The hook runs in the
control thread in real time; a lock keeps it and ``get_action`` apart.

DART-style noise near the hole (``dart_noise_m`` > 0, :mod:`.perturbation`): ``get_action`` still
returns the operator's own action, which the dataset records; :meth:`FfScripted.executed_action`
adds the offset to it for the robot. LeRobot's ``record_loop`` stores ``teleop_action_processor``'s
output and sends ``robot_action_processor``'s, so :func:`.processor.executed_action_processor` as
``record(cfg, robot_action_processor=...)`` is the seam; the stock ``lerobot-record`` CLI builds
identity pipelines, and there the operator's next ``get_action`` raises rather than record
demonstrations that were never perturbed. The operator knows the offset it made the robot execute
and judges its arrival and the cube's alignment without it: its actions stay the plan it follows
unperturbed, the on-axis targets, which from the off-axis states the robot visits point back to
the axis.
"""

from __future__ import annotations

import logging
import threading
from functools import cached_property
from typing import Any

import numpy as np
from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected

from lerobot_ff import rendezvous
from lerobot_ff.contracts import ACTION_KEYS, GRIPPER_KEY, POSE_KEYS
from lerobot_ff.teleoperators.ff_scripted.config_ff_scripted import FfScriptedConfig
from lerobot_ff.teleoperators.ff_scripted.operator import ScriptedOperator
from lerobot_ff.teleoperators.ff_scripted.perturbation import LateralNoise
from lerobot_ff.teleoperators.ff_scripted.planner import Perception, Skill
from lerobot_ff.trajectory.so3 import RotvecUnwrapper

logger = logging.getLogger(__name__)


class FfScripted(Teleoperator):
    """A closed-loop expert that picks the cube wherever it lies and inserts it (see the module doc)."""

    config_class = FfScriptedConfig
    name = "ff_scripted"

    def __init__(self, config: FfScriptedConfig):
        super().__init__(config)
        self.config = config
        self.operator: ScriptedOperator | None = None
        self._driver = None
        self._stream_robot = None
        self._lock = threading.Lock()  # the period hook (control thread) vs get_action
        self._connected = False
        self._action_rotvec = RotvecUnwrapper()  # recorded actions stay continuous through |r| = pi
        self._trial_start: float | None = None
        self.trials_started = 0  # operators made (one per scene reset), numbering their seeds
        self._noise: LateralNoise | None = None  # the DART offset's process (None: off)
        self._offset = np.zeros(2)  # m: the offset of the latest action get_action returned
        self._executed_offset = np.zeros(2)  # m: the offset in the action the robot executes now
        self._offset_pending = False  # get_action returned an action executed_action has not seen

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys(ACTION_KEYS, float)

    @cached_property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate: the operator sees the simulation directly."""

    def configure(self) -> None:
        """Nothing to configure."""

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        """Ready to operate; the simulation comes with the robot (already connected, or connecting later)."""
        self._connected = True
        self._action_rotvec.reset()
        rendezvous.join_teleoperator(self)  # a connected ur_ff on the MuJoCo backend is attached now
        logger.info(
            f"{self} connected (rate {self.config.rate_hz or 'stream'} Hz, {self.config.action_space})."
        )

    @check_if_not_connected
    def disconnect(self) -> None:
        rendezvous.leave(self)
        self.attach(None)
        self._connected = False

    def attach(self, robot: Any, stream: bool = False) -> None:
        """Watch ``robot`` (a ``ur_ff`` robot with the mujoco backend, or a ``MujocoDriver``; None to
        let go). With ``stream`` the operator also feeds ``robot.feed_stream`` at its rate."""
        self._use(None)
        self._stream_robot = None
        if robot is None:
            return
        driver = getattr(robot, "driver", robot)
        if not _has_simulation(driver):
            raise ValueError(f"ff_scripted needs the MuJoCo cube-in-hole simulation, got {robot!r}")
        if stream and self.config.dart_noise_m > 0:
            raise ValueError("dart_noise_m > 0 perturbs get_action's actions: it cannot feed a stream")
        if stream and not callable(getattr(robot, "feed_stream", None)):
            raise ValueError(
                f"attach(stream=True) needs a robot with feed_stream(t, pose, gripper), got {robot!r}"
            )
        self._use(driver)
        if stream:
            self._stream_robot = robot

    def meet(self, robot: Any, stream: bool) -> None:
        """Rendezvous (:mod:`lerobot_ff.rendezvous`): a robot connected in this process; attach it if it
        runs the simulation (a ``ur_ff`` on the MuJoCo backend), feeding it in ``stream`` mode."""
        if _has_simulation(getattr(robot, "driver", None)):
            self.attach(robot, stream=stream)

    @check_if_not_connected
    def get_action(self) -> dict[str, float]:
        with self._lock:
            driver = self._sim()
            if self._stream_robot is None or self.operator.output_pose is None:
                self._advance(driver, driver.now())
            pose, gripper = self.operator.output_pose.copy(), self.operator.gripper
            if self._noise is not None:
                self._next_offset()
        pose[3:] = self._action_rotvec(pose[3:])
        return {**dict(zip(POSE_KEYS, pose.tolist(), strict=True)), GRIPPER_KEY: gripper}

    def executed_action(self, action: dict[str, float]) -> dict[str, float]:
        """The action the robot should execute for ``action`` (the latest of ``get_action``): the
        same dict without DART noise; with it, a copy whose x and y carry the offset (m; a pose
        target or B-spline control point alike: a spline shifts with its control points)."""
        if self._noise is None:
            return action
        with self._lock:
            offset = self._offset.copy()
            self._executed_offset, self._offset_pending = offset, False
        executed = dict(action)
        for key, delta in zip(POSE_KEYS[:2], offset, strict=True):
            executed[key] = float(action[key] + delta)
        return executed

    @property
    def executed_offset_m(self) -> np.ndarray:
        """(2,) m: the DART offset (x, y) in the action the robot executes now (zeros when off)."""
        return self._executed_offset.copy()

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """The operator needs no feedback: it watches the simulation."""

    # --- internals ------------------------------------------------------------------------------

    def _sim(self):
        if self._driver is None:
            raise RuntimeError(
                "ff_scripted operates the MuJoCo cube-in-hole scene, and no simulation is connected in this "
                "process: use it with --robot.type=ur_ff --robot.backend=mujoco"
            )
        if self.operator is None or self._driver.trial_start_s != self._trial_start:
            self._new_operator()
        return self._driver

    def _use(self, driver) -> None:
        """Watch ``driver`` (None: none): the operator looks and decides from its period hook."""
        if self._driver is not None and self._on_period in self._driver.period_hooks:
            self._driver.period_hooks.remove(self._on_period)
        self._driver = driver
        self.operator = None
        if driver is not None:
            driver.period_hooks.append(self._on_period)

    def _new_operator(self) -> None:
        """A fresh operator for a new trial (the scene was reset)."""
        cfg, driver = self.config, self._driver
        skill = Skill(
            speed_mps=cfg.speed_mps,
            near_speed_mps=cfg.near_speed_mps,
            fine_speed_mps=cfg.fine_speed_mps,
            perception_error_m=cfg.perception_error_m,
            search_step_m=cfg.search_step_m,
        )
        fingertips = float(driver.default_tcp_offset[2] - driver.tcp_offset[2])
        self.operator = ScriptedOperator(
            driver.hole,
            skill,
            rate_hz=cfg.rate_hz,
            reaction_delay_s=cfg.reaction_delay_s,
            fingertip_offset_m=fingertips,
            action_space=cfg.action_space,
            lookahead=cfg.lookahead,
            seed=None if cfg.seed is None else [cfg.seed, self.trials_started],
        )
        self._noise = None
        if cfg.dart_noise_m > 0:
            noise_seed = None if cfg.seed is None else [cfg.seed, self.trials_started, 1]
            self._noise = LateralNoise(cfg.dart_noise_m, cfg.dart_segment_s, noise_seed)
        self._offset, self._executed_offset, self._offset_pending = np.zeros(2), np.zeros(2), False
        self.trials_started += 1
        self._trial_start = driver.trial_start_s
        self._observe(driver, driver.now())

    def _observe(self, driver, t: float) -> None:
        tcp, cube = driver.read_state().tcp_pose, driver.cube_pose()
        if self._executed_offset.any():  # judged without its own offset (the cube is in the hand)
            tcp, cube = tcp.copy(), cube.copy()
            tcp[:2] -= self._executed_offset
            cube[:2] -= self._executed_offset
        self.operator.observe(Perception(t, tcp, cube, driver.gripper.position()))

    def _next_offset(self) -> None:
        """The DART offset of the action just published: the noise inside the bottleneck (from zero
        at each entry), none outside it."""
        if self._offset_pending:
            raise RuntimeError(
                "ff_scripted with dart_noise_m > 0: the robot never executed the last action's offset. "
                "Send teleop.executed_action(action) to the robot: in record(), "
                "robot_action_processor=lerobot_ff.teleoperators.ff_scripted.processor.executed_action_processor() "
                "(the stock lerobot-record CLI cannot)"
            )
        if self.operator.near_hole(self.config.dart_radius_m):
            self._offset = self._noise.advance(1.0 / self.config.rate_hz)
        else:
            self._noise.reset()
            self._offset = np.zeros(2)
        self._offset_pending = True

    def _advance(self, driver, t: float, publish: bool = True) -> bool:
        if self.operator.decision_due(t, publish):
            self._observe(driver, t)
        return self.operator.step(t, publish)

    def _on_period(self, t: float) -> None:
        """Driver period hook: look and decide; in stream mode also publish and feed the robot."""
        with self._lock:
            robot = self._stream_robot
            driver = self._sim()
            if not self._advance(driver, t, publish=robot is not None) or robot is None:
                return
            pose, gripper = np.array(self.operator.output_pose), self.operator.gripper
        robot.feed_stream(t, pose, gripper)


def _has_simulation(driver: Any) -> bool:
    """Whether ``driver`` is the cube-in-hole simulation (:class:`lerobot_ff.sim.driver.MujocoDriver`)."""
    return hasattr(driver, "cube_pose") and hasattr(driver, "period_hooks")
