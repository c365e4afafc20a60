"""The ``ur_ff`` LeRobot robot: a Universal Robot under admittance control with feedforward.

Life cycle: ``connect()`` opens the control stack (:mod:`lerobot_ff.robots.ur_ff.stack`: the
backend's driver with TCP, payload and zeroed F/T sensor, the gripper, the reference at rest at the
measured pose, the telemetry episodes, the 500 Hz control thread; with the control process, the
default on a real UR, all of this runs in a child process:
:mod:`lerobot_ff.robots.ur_ff.control_process`), then the cameras. ``send_action`` turns each
action into a reference update (:mod:`lerobot_ff.robots.ur_ff.targets`); ``get_observation`` reads
the control loop's latest measurement. ``disconnect()`` lets a spline come to rest at its last
control point, stops the thread and leaves the robot stopped. What differs between ur_rtde and
MuJoCo is :mod:`lerobot_ff.robots.ur_ff.backends`; the math lives in ``lerobot_ff.control`` and
``lerobot_ff.trajectory``; this file only wires it to LeRobot.

Actions (``x.pos .. rz.pos``, ``gripper.pos``): the TCP pose in the base frame (m, rotation vector
rad; in spline mode a B-spline control point) and the gripper in [0, 1]. Validation:

- a missing pose key, a key that is neither an action key nor an observation-style ``*.pos`` /
  ``*.vel`` scalar, or a value that is not a finite number raises ``ValueError`` in the caller;
  nothing reaches the reference, and the robot keeps tracking the previous one;
- a position outside the workspace box is clipped onto it and a gripper value outside [0, 1] is
  clipped; the returned action is what was accepted;
- an all-zero pose (0.6.1's RTC queue zero-pads its prefix; the base origin is unreachable) is
  read as "no new target": the previous accepted action is repeated (before any, the measured pose
  is held); in stream mode an all-zero ``feed_stream`` pose is dropped as no sample;
- extra observation keys that lerobot-rollout sends when it returns home are ignored;
- a loaded policy trained for another action space or recording controller is refused
  (:mod:`lerobot_ff.robots.ur_ff.policy_guard`; ``allow_mismatched_policy`` runs it);
- spline mode takes one control point per knot (``1 / action_fps``): a point that arrives before
  the curve has used the newest one replaces it (lerobot-rollout returns home at 50 Hz), so the
  curve stays C2 and follows the latest pose; a warning says so once per burst (until the actions
  pause and the reference restarts).

Observations (``observation.state``): the measured TCP pose and gripper, and what the config asks
for (:mod:`lerobot_ff.robots.ur_ff.observation`), all from the control loop's latest tick.

Stream mode: a teleoperator in the same process calls :meth:`UrFf.feed_stream` at its own rate;
``send_action`` then only sets the gripper.

Telemetry: the control-rate log is saved per episode as ``episode_XXXXXX.npz``
(:mod:`lerobot_ff.robots.ur_ff.episodes`). The dataset being recorded says where episodes are:
connecting installs hooks on ``LeRobotDataset`` (:mod:`lerobot_ff.robots.ur_ff.dataset_hooks`), so
stock lerobot-record writes each episode's log into ``<dataset root>/meta/ff_telemetry`` (or
``telemetry_dir``). Scripts call :meth:`UrFf.start_episode` / :meth:`UrFf.end_episode`.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from functools import cached_property
from pathlib import Path

from lerobot.robots.robot import Robot
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected
from lerobot.utils.errors import DeviceNotConnectedError

from lerobot_ff import rendezvous
from lerobot_ff.contracts import GRIPPER_KEY, POSE_KEYS, check_pose, real_number

from . import dataset_hooks, exit_safety
from .actions import parse_action
from .backends import make_backend
from .config_ur_ff import UrFfConfig, safety_limits
from .control_process import ProcessStack
from .observation import StateObserver
from .policy_guard import PolicyGuard
from .stack import ControlStack
from .targets import ReferenceTargets

logger = logging.getLogger(__name__)


class UrFf(Robot):
    """A UR (ur_rtde) or its MuJoCo twin, tracking action references with feedforward."""

    config_class = UrFfConfig
    name = "ur_ff"

    def __init__(self, config: UrFfConfig):
        super().__init__(config)
        self.config = config
        self.limits = safety_limits(config)
        self.backend = make_backend(config)
        self.cameras = self.backend.cameras  # LeRobot cameras (rtde); the simulation renders its own
        self.policy_guard = PolicyGuard(config)  # refuses a policy trained for another controller
        self.targets = ReferenceTargets(self.limits, config.action_fps, logger, name=str(self))
        self.stack: ControlStack | ProcessStack | None = None  # while connected
        self.state = StateObserver(config)  # observation.state's entries

    # --- features and the stack's parts ----------------------------------------------------

    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        return {**dict.fromkeys(self.state.keys, float), **self.backend.camera_features()}

    @cached_property
    def action_features(self) -> dict[str, type]:
        return dict.fromkeys((*POSE_KEYS, GRIPPER_KEY), float)

    @property
    def is_connected(self) -> bool:
        return self.stack is not None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        """Nothing to calibrate: a UR's kinematics are calibrated at the factory."""

    # The stack's parts (with the control process: the clients of the child's), None unconnected.
    driver = property(lambda self: self._part("driver"))
    gripper = property(lambda self: self._part("gripper"))
    loop = property(lambda self: self._part("loop"))
    runner = property(lambda self: self._part("runner"))
    episodes = property(lambda self: self._part("episodes"))  # this connection's telemetry episodes
    control_process = property(lambda self: self._part("process"))  # the loop's process, if it has one

    def _part(self, name: str):
        return getattr(self.stack, name, None)

    # --- life cycle ------------------------------------------------------------------------

    @check_if_already_connected
    def connect(self, calibrate: bool = True) -> None:
        dataset_hooks.install()  # a LeRobotDataset's episodes delimit the logs (refuses another LeRobot)
        self.policy_guard.check_remote()  # a policy on a policy server is named before the robot connects
        self.state.reset()
        self.targets.reset()
        if self.config.runs_control_process:
            stack = ProcessStack(self.config, self.limits, self.backend, name=f"{self}-control")
        else:
            stack = ControlStack(self.config, self.limits, self.backend)
        stack.open()
        try:
            self.backend.connect_cameras(stack.driver)
        except BaseException:
            self._close(stack)
            raise
        self.stack = stack
        # The stock CLIs never link the teleoperator to the robot: the connected ones meet it here.
        rendezvous.join_robot(self, stream=self.config.reference_mode == "stream")
        exit_safety.stop_at_exit(self)  # a process that ends without disconnect() disconnects it
        process = self.control_process
        logger.info(
            "%s connected (%s backend, %s mode%s).",
            self,
            self.config.backend,
            self.config.reference_mode,
            f", control process {process.pid}" if process is not None else "",
        )

    def configure(self) -> None:
        """TCP offset, payload, and F/T zeroing (the robot must be at rest, nothing touching the tool)."""
        self.stack.configure()

    @check_if_not_connected
    def disconnect(self) -> None:
        """Let the reference come to rest, stop the control thread, save the open episode, stop the
        robot and close everything (the control process, with ``control_process``)."""
        rendezvous.leave(self)  # no more teleoperators or dataset events
        stack, self.stack = self.stack, None
        try:
            stack.come_to_rest()
        finally:
            self._close(stack)
            logger.info("%s disconnected.", self)

    def _close(self, stack) -> None:
        try:
            stack.close()
        finally:
            self.backend.disconnect_cameras()

    # --- observation and action -----------------------------------------------------------------

    def now(self) -> float:
        """Seconds on the driver clock (the clock of reference updates and telemetry)."""
        return self.driver.now()

    @check_if_not_connected
    def get_observation(self) -> dict:
        self.stack.check()
        self.episodes.observed(self.driver.now())
        observation = self.state.observe(self.loop.snapshot(), self.driver, str(self))
        observation.update(self.backend.images(self.driver))
        return observation

    @check_if_not_connected
    def send_action(self, action: Mapping) -> dict:
        """Validate ``action``, update the reference (and gripper); return what was accepted."""
        self.stack.check()
        self.policy_guard.check()  # PolicyMismatchError before a mismatched policy's action moves the robot
        stream = self.config.reference_mode == "stream"
        pose, gripper = parse_action(action, require_pose=not stream)
        accepted = self.targets.act(self.loop, self.driver.now, None if stream else pose, gripper)
        if not self.backend.realtime:
            self.stack.step(self.config.control_rate_hz / self.config.action_fps)
        return accepted

    @check_if_not_connected
    def step_without_action(self) -> None:
        """Lock-step simulation only: one action period of control ticks without an action, what the
        real-time control thread runs while the caller sends none (lerobot-rollout skips
        ``send_action`` while the policy has no action ready). The reference runs on, and after
        ``stale_timeout_s`` the robot rests. The period is counted as :meth:`send_action` counts its
        periods, so the actions that follow stay on the same tick grid."""
        self.stack.check()
        if self.backend.realtime:
            raise RuntimeError(
                "step_without_action is for the lock-step simulation (backend 'mujoco', sim_realtime "
                "False); in real time the control thread runs on by itself"
            )
        self.stack.step(self.config.control_rate_hz / self.config.action_fps)

    @check_if_not_connected
    def feed_stream(self, t: float | None, pose, gripper: float | None = None) -> None:
        """Stream mode: one device sample, pose (6,) base frame (m, rad), at time t (s on :meth:`now`'s
        clock; None = on receipt). Call from any thread at the device's rate."""
        self.stack.check()
        if self.config.reference_mode != "stream":
            raise ValueError(
                f"feed_stream needs reference_mode='stream', this robot uses {self.config.reference_mode!r}"
            )
        pose = check_pose(pose, "stream pose")
        gripper = None if gripper is None else real_number(gripper, "gripper")
        t = self.driver.now() if t is None else real_number(t, "t")
        self.targets.feed(self.loop, t, pose, gripper)

    # --- telemetry episodes (scripts; a recorded dataset delimits its own) ------------------------

    def start_episode(self, index: int, t0: float | None = None) -> None:
        """Start logging episode ``index``; ``t0`` (s, :meth:`now`'s clock, default now) is its first frame."""
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        self.episodes.start(index, t0)

    @check_if_not_connected
    def end_episode(self, path: str | Path | None = None) -> Path | None:
        """Save the episode's control-rate log to ``path`` (default ``<telemetry_dir>/episode_XXXXXX.npz``).

        Returns the file written, or None without an episode or without a place to save it.
        """
        return self.episodes.end(path)
