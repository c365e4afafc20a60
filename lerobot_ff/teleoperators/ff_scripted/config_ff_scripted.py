"""Configuration of the scripted operator (LeRobot teleoperator type ``ff_scripted``)."""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig


@TeleoperatorConfig.register_subclass("ff_scripted")
@dataclass
class FfScriptedConfig(TeleoperatorConfig):
    """A closed-loop expert for the MuJoCo cube-in-hole scene (``ur_ff`` with ``backend=mujoco``).

    Units: s, Hz, m/s. The operator moves like a practised human; see
    ``lerobot_ff.teleoperators.ff_scripted.planner.Skill`` for every motion parameter.
    """

    # Reference update rate (Hz): the operator publishes a new target this often on the simulated
    # clock and holds it in between (the paper's 5, 15, 60, 500 Hz). None: a stream, one sample per
    # control period, fed through the robot's feed_stream (attach(robot, stream=True); ur_ff in
    # reference_mode "stream"). Through get_action the robot sees at most one target per call:
    # record at --dataset.fps = rate_hz (and ur_ff action_fps = rate_hz) for a clean rate study.
    rate_hz: float | None = 15.0
    # How old what the operator acts on is (human visual reaction time). Whatever the rate, it looks
    # and decides every 10 ms of simulated time (pose targets; B-spline points: at every knot).
    reaction_delay_s: float = 0.2
    # "pose": pose targets (ur_ff modes position, finite_difference); "bspline": control points for
    # ur_ff's spline mode (knots 1 / rate_hz apart, ``lookahead`` knots ahead).
    action_space: str = "pose"
    lookahead: int = 2
    # Peak speeds of free moves, of the descent to just above the hole, of the alignment
    # corrections and the insertion.
    speed_mps: float = 0.45
    near_speed_mps: float = 0.12
    fine_speed_mps: float = 0.05
    # How well the operator judges where the cube is (standard deviation, m, of a fresh error at every
    # phase change), and the seed of those errors (with the trial number; None: fresh entropy).
    perception_error_m: float = 0.0006
    seed: int | None = 0
    # After a jam in the hole: 0 backs up and aligns again; > 0 searches (m between the points of a
    # peck search around where it jammed, ``planner.SEARCH_PATTERN``) before it aligns again.
    search_step_m: float = 0.0
    # DART-style noise near the hole (``perturbation.LateralNoise``): while the operator holds the
    # cube above the plate before inserting, its pose within ``dart_radius_m`` laterally of the hole
    # axis, the robot executes the operator's action plus a smoothly varying lateral offset (a fresh
    # draw of standard deviation ``dart_noise_m`` m, clipped at 2 standard deviations, every
    # ``dart_segment_s`` s, blended to), while the dataset records the operator's own action. 0: off. The robot side adds
    # the offset: ``processor.executed_action_processor()`` as record()'s ``robot_action_processor``.
    dart_noise_m: float = 0.0
    dart_segment_s: float = 1.0
    dart_radius_m: float = 0.03

    def __post_init__(self):
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0 Hz or None (stream), got {self.rate_hz}")
        if not self.reaction_delay_s >= 0:
            raise ValueError(f"reaction_delay_s must be >= 0 s, got {self.reaction_delay_s}")
        if self.action_space not in ("pose", "bspline"):
            raise ValueError(f"action_space must be 'pose' or 'bspline', got {self.action_space!r}")
        if not self.perception_error_m >= 0:
            raise ValueError(f"perception_error_m must be >= 0 m, got {self.perception_error_m}")
        if not self.search_step_m >= 0:
            raise ValueError(f"search_step_m must be >= 0 m, got {self.search_step_m}")
        if not self.dart_noise_m >= 0:
            raise ValueError(f"dart_noise_m must be >= 0 m, got {self.dart_noise_m}")
        if not self.dart_segment_s > 0:
            raise ValueError(f"dart_segment_s must be > 0 s, got {self.dart_segment_s}")
        if not self.dart_radius_m > 0:
            raise ValueError(f"dart_radius_m must be > 0 m, got {self.dart_radius_m}")
        if self.dart_noise_m > 0 and self.rate_hz is None:
            raise ValueError("dart_noise_m > 0 perturbs the actions get_action returns: it needs a rate_hz")
        for name in ("speed_mps", "near_speed_mps", "fine_speed_mps"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0 m/s, got {getattr(self, name)}")
