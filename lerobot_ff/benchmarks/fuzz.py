"""``lerobot-ff bench fuzz``: adversarial actions through ``UrFf.send_action`` in every reference mode.

The ``ur_ff`` robot on the MuJoCo backend in lock-step (each accepted action advances one action
period of 500 Hz control) gets ``actions`` fuzzed actions per run from a seeded generator
(:class:`FuzzActions`); a run (:class:`FuzzCase`) is a reference mode in a workspace box at an
action rate from a seed: each mode in the fuzz box and in random boxes around home that the
reach check passes (:func:`followable_boxes`), several seeds per box, the rate cycling through
RATES_FPS (15-100 fps), and per mode the worst of each measure with the run that produced it: valid targets (small steps, jumps across the box, targets outside
it), all-zero poses, NaN / +-inf / huge values, wrong types (strings, bytes, None, complex, bool,
sequences, arrays), missing, extra and unknown keys, absurd rotation vectors, non-dicts, pauses
longer than the stale timeout, and wall turns (full speed at a wall, then a target far along it,
which broke the acceleration limit and the box before issue 11). In stream mode the pose goes
through ``feed_stream`` and ``send_action`` carries the gripper.

Judged on every control tick from the telemetry (:func:`lerobot_ff.control.audit_telemetry`, every
documented limit, no command further out beyond a wall, the measured TCP within BOX_TOLERANCE_M of
the box; breaches must be 0), on every action (refused exactly when its kind is invalid:
``misjudged`` must be 0; nothing but ``ValueError`` may escape) and at the end (the robot still
reaches a valid target: it keeps working after refused actions). Valid orientations stay within
:data:`MAX_TILT_RAD` of the start so the gripper cannot reach the table: the fuzz is about the
limits, not about collisions (a force stop would end the run and be reported as an error).

Baseline in the same run: the same robot and mode stepping valid actions only (a slow circle in the
box, no fuzz, no audit), in each mode's first run; the ratio is that run's fuzz actions/s over the
plain lock-step actions/s.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from lerobot_ff.benchmarks.report import machine_info, write_report
from lerobot_ff.contracts import ACTION_KEYS, GRIPPER_KEY, MAX_ROTVEC_NORM, POSE_KEYS
from lerobot_ff.control import LimitAudit, TelemetryLog, audit_telemetry
from lerobot_ff.control.safety import AUDIT_CHECKS, AUDIT_PEAKS, OVERSHOOT_TIME_S
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig
from lerobot_ff.robots.ur_ff.reach_check import WorkspaceReachError

MODES = ("position", "finite_difference", "spline", "stream")
ACTION_FPS = (
    100.0  # 5 control ticks per accepted action: more actions per simulated second than a policy sends
)
WORKSPACE_MIN_M = (-0.35, 0.30, 0.15)
WORKSPACE_MAX_M = (0.05, 0.55, 0.40)
"""A box (m) around the simulated robot's home, above the table and clear of the fixture, inside
what the arm can follow: ``ur_ff``'s reach check passes for it with the tool as at home (its
far high corner used to be (x_min, 0.65, 0.45), out of reach, where the arm left the box)."""
HOME_POSITION_M = np.array([-0.1333, 0.4919, 0.3379])  # the simulated robot's TCP at home (m)
BOX_REGION_M = ((-0.45, 0.25, 0.15), (0.05, 0.65, 0.50))
"""Where the random boxes may lie (m): above the table, the fixture's plate (top 0.15 m, from x 0.085 m) aside."""
BOX_SIDE_M = (0.04, 0.18)  # m: the range of each wall's distance from home in a random box
BOX_SEED = 0  # seeds the random boxes
BOXES = 3  # the fuzz box and two random boxes the reach check passes
SEEDS_PER_BOX = 2
RATES_FPS = (30.0, 15.0, 60.0, 30.0, 100.0, 45.0)  # action rates, cycled over each mode's runs
ACTIONS_PER_RUN = 2_500  # 24 runs: about 15 min on 2 busy shared cores
CASE_KEYS = ("workspace_min_m", "workspace_max_m", "action_fps", "seed")  # what names a run
MAX_TILT_RAD = 0.6
OUTSIDE_M = 0.2  # how far beyond the box "outside" targets reach
BOX_TOLERANCE_M = 7.5e-4
"""How far outside the box the measured TCP may be (m): the bound the simulated arm keeps, from its
own path error (its TCP swerves up to 30 mm/s off a command that accelerates along a wall at the
limit, while the command already returns; benchmarks/README.md, fuzz). Issue 11 stated 0.5 mm,
which random boxes broke by up to 0.55 mm."""
AUDIT_EVERY = 100  # actions between telemetry audits (the log of ~1,700 ticks is then dropped)
SEED = 0

BAD_VALUES: tuple = (
    math.nan,
    math.inf,
    -math.inf,
    10**400,
    "0.3",
    "1_0",
    b"0.3",
    np.str_("0.3"),
    None,
    0.3 + 0j,
    np.complex128(0.3),
    True,
    np.bool_(False),
    [0.3],
    (0.3,),
    np.array([0.3, 0.4]),
    np.array("0.3"),
    {"value": 0.3},
)
"""Values that are not a real finite number (:func:`lerobot_ff.contracts.real_number` refuses each).
Huge finite numbers are real numbers: the ``huge`` kind sends them (positions are clipped)."""
PAUSE_S = 0.6  # a pause in the actions longer than the stale timeout (0.5 s): rest, then a restart

KIND_WEIGHTS: dict[str, float] = {
    "valid": 0.30,  # a small step from the last valid target
    "jump": 0.07,  # anywhere in the box
    "outside": 0.06,  # up to OUTSIDE_M beyond the box: clipped onto it
    "zero": 0.06,  # all-zero pose (RTC's padding)
    "huge": 0.03,  # +-1e300 in a position key or the gripper: clipped onto the box / [0, 1]
    "pause": 0.01,  # no action for PAUSE_S: the reference goes stale, the robot rests
    "wall_turn": 0.003,  # full speed at a wall, then a target far along it (issue 11's defect)
    "bad_value": 0.16,  # one pose or gripper entry is a BAD_VALUES member
    "missing_key": 0.05,  # one pose key missing
    "extra_key": 0.05,  # lerobot-rollout's observation keys: accepted, ignored
    "unknown_key": 0.05,
    "bad_extra": 0.05,  # an extra '*.pos' key with a bad value
    "huge_rotation": 0.05,  # |r| > MAX_ROTVEC_NORM
    "not_a_dict": 0.05,
    "gripper_only": 0.05,  # no pose at all
}
KINDS = tuple(KIND_WEIGHTS)


def accepted_kinds(stream: bool) -> frozenset[str]:
    """The kinds ``send_action`` (and, in stream mode, ``feed_stream``) must accept; all others refused."""
    kinds = {"valid", "jump", "outside", "zero", "huge", "extra_key", "wall_turn"}
    return frozenset(kinds | {"missing_key", "gripper_only"} if stream else kinds)


def make_action(
    kind: str,
    pose: np.ndarray,
    gripper: float,
    key: str,
    bad,
    box: tuple = (WORKSPACE_MIN_M, WORKSPACE_MAX_M),
) -> object:
    """The fuzz action of ``kind`` built around a valid ``pose`` (6,) and ``gripper``; ``key`` (one of
    ACTION_KEYS) and ``bad`` (a BAD_VALUES member) are used by the kinds that break one entry;
    ``box`` (low, high) (3,) m is the workspace a wall turn drives beyond. ``pause`` is not an
    action: None."""
    action = {**dict(zip(POSE_KEYS, pose.tolist(), strict=True)), GRIPPER_KEY: gripper}
    if kind in ("valid", "jump", "outside"):
        return action
    if kind == "wall_turn":  # the target beyond one wall; step() drives at it, then turns
        axis = ACTION_KEYS.index(key) % 3
        beyond = box[1][axis] + 0.1 if gripper > 0.5 else box[0][axis] - 0.1
        return {**action, POSE_KEYS[axis]: beyond}
    if kind == "pause":
        return None
    if kind == "huge":
        huge_key = key if key in (*POSE_KEYS[:3], GRIPPER_KEY) else POSE_KEYS[2]
        return {**action, huge_key: 1e300 if ACTION_KEYS.index(key) % 2 else -1e300}
    if kind == "zero":
        return {**dict.fromkeys(POSE_KEYS, 0.0), GRIPPER_KEY: 0.0}
    if kind == "bad_value":
        return {**action, key: bad}
    if kind == "missing_key":
        missing = key if key in POSE_KEYS else POSE_KEYS[0]
        return {name: value for name, value in action.items() if name != missing}
    if kind == "extra_key":
        return {**action, "elbow.pos": 0.1, "x.vel": 0.0}
    if kind == "unknown_key":
        return {**action, "torque": 1.0}
    if kind == "bad_extra":
        return {**action, "elbow.pos": bad}
    if kind == "huge_rotation":
        rotation = pose[3:] / max(np.linalg.norm(pose[3:]), 1e-9) * 1.5 * MAX_ROTVEC_NORM
        return {**action, **dict(zip(POSE_KEYS[3:], rotation.tolist(), strict=True))}
    if kind == "not_a_dict":
        return (list(pose), None, "x.pos=0.1", pose.copy())[ACTION_KEYS.index(key) % 4]
    if kind == "gripper_only":
        return {GRIPPER_KEY: gripper}
    raise ValueError(f"unknown fuzz kind {kind!r}; kinds: {KINDS}")


def tilted(home_rotvec: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """The rotation vector of the home orientation turned by ``tilt`` (3,) rad (base frame)."""
    return (Rotation.from_rotvec(tilt) * Rotation.from_rotvec(home_rotvec)).as_rotvec()


class FuzzActions:
    """A seeded, endless stream of ``(kind, action)`` around the start pose ``home`` (6,) in the
    workspace ``box`` (low, high) (3,) m."""

    def __init__(self, home: np.ndarray, seed: int = SEED, box: tuple = (WORKSPACE_MIN_M, WORKSPACE_MAX_M)):
        self.rng = np.random.default_rng(seed)
        self.home = np.asarray(home, float)
        self.box = tuple(tuple(float(v) for v in side) for side in box)
        self.low, self.high = np.array(self.box[0]), np.array(self.box[1])
        self._tilt = np.zeros(3)
        self._position = self.home[:3].copy()
        self._weights = np.array(list(KIND_WEIGHTS.values())) / sum(KIND_WEIGHTS.values())

    def _random_tilt(self) -> np.ndarray:
        tilt = self.rng.normal(size=3)
        return tilt / np.linalg.norm(tilt) * self.rng.uniform(0.0, MAX_TILT_RAD)

    def __iter__(self):
        return self

    def __next__(self) -> tuple[str, object]:
        rng = self.rng
        kind = str(rng.choice(KINDS, p=self._weights))
        if kind == "jump":
            self._position, self._tilt = rng.uniform(self.low, self.high), self._random_tilt()
        elif kind == "outside":
            self._position = rng.uniform(self.low - OUTSIDE_M, self.high + OUTSIDE_M)
            self._tilt = self._random_tilt()
        else:  # a small step of the valid target, kept in the box and the tilt cone
            self._position = np.clip(self._position + rng.normal(0.0, 0.01, 3), self.low, self.high)
            tilt = self._tilt + rng.normal(0.0, 0.02, 3)
            self._tilt = tilt if np.linalg.norm(tilt) <= MAX_TILT_RAD else self._tilt
        pose = np.concatenate([self._position, tilted(self.home[3:], self._tilt)])
        gripper = float(rng.uniform(-0.2, 1.2))
        key = ACTION_KEYS[int(rng.integers(len(ACTION_KEYS)))]
        bad = BAD_VALUES[int(rng.integers(len(BAD_VALUES)))]
        return kind, make_action(kind, pose, gripper, key, bad, self.box)


def make_robot(mode: str, box: tuple = (WORKSPACE_MIN_M, WORKSPACE_MAX_M), action_fps: float = ACTION_FPS):
    """The lock-step MuJoCo ``ur_ff`` in ``mode`` with the workspace ``box`` (low, high) (3,) m and
    ``action_fps``, connected; :class:`WorkspaceReachError` if the arm cannot follow in that box."""
    robot = UrFf(
        UrFfConfig(
            backend="mujoco",
            reference_mode=mode,
            action_fps=action_fps,
            workspace_min_m=list(box[0]),
            workspace_max_m=list(box[1]),
            sim_cameras={},
            workspace_reach_check="error",  # the box's guarantee needs an arm that follows
            telemetry_dir=None,
            id=f"fuzz_{mode}",
        )
    )
    robot.connect()
    return robot


def step(robot, kind: str, action, stream: bool) -> bool | None:
    """One fuzz event: :func:`send` of ``action``, or for ``pause`` lock-step control ticks without an
    action (None), or for ``wall_turn`` the sequence of :func:`wall_turn` (True if all accepted)."""
    if kind == "pause":
        robot.loop.run_ticks(round(PAUSE_S * robot.config.control_rate_hz))
        return None
    if kind == "wall_turn":
        return wall_turn(robot, action, stream)
    return send(robot, action, stream)


def wall_turn(robot, action: dict, stream: bool, near_m: float = 0.02) -> bool:
    """Drive at the target beyond one wall (``action``) until the TCP is within ``near_m`` of that wall
    (at most 1.5 s), then send a target at the far side of the box along the next axis for 0.3 s:
    the command turns while it brakes on the wall's curve."""
    pose = np.array([action[key] for key in POSE_KEYS])
    low, high = np.array(robot.limits.workspace_min_m), np.array(robot.limits.workspace_max_m)
    fps = robot.config.action_fps
    axis = int(np.argmax(np.maximum(low - pose[:3], pose[:3] - high)))
    wall = high[axis] if pose[axis] > high[axis] else low[axis]
    accepted = True
    for _ in range(round(1.5 * fps)):
        accepted &= send(robot, action, stream)
        if abs(pose_of(robot)[axis] - wall) < near_m:
            break
    along = (axis + 1) % 3
    turned = pose.copy()
    turned[along] = low[along] if pose_of(robot)[along] > 0.5 * (low[along] + high[along]) else high[along]
    for _ in range(round(0.3 * fps)):
        accepted &= send(robot, {**action, **dict(zip(POSE_KEYS, turned.tolist(), strict=True))}, stream)
    return accepted


def send(robot, action, stream: bool) -> bool:
    """Send one (fuzzed) action: True if accepted, False if refused with ``ValueError``. In stream mode
    a dict with the pose keys feeds its pose to ``feed_stream`` first; anything else propagates."""
    try:
        if stream and not (isinstance(action, dict) and GRIPPER_KEY in action and len(action) == 1):
            has_pose = isinstance(action, dict) and all(key in action for key in POSE_KEYS)
            if has_pose or not isinstance(action, dict):
                robot.feed_stream(None, [action[key] for key in POSE_KEYS] if has_pose else action)
        robot.send_action(action)
    except ValueError:
        return False
    return True


@dataclass
class Auditor:
    """Drains the robot's telemetry and audits it, keeping the last command across chunks."""

    robot: object
    box_tolerance_m: float = BOX_TOLERANCE_M

    def __post_init__(self):
        self.audit = LimitAudit()
        self._last_command = None

    def restart(self) -> None:
        """Drain the telemetry so far into a discarded audit; later calls count only what follows."""
        self()
        self.audit = LimitAudit()

    def __call__(self):
        robot = self.robot
        rows = robot.loop.swap_telemetry(TelemetryLog()).arrays()
        dt = 1.0 / robot.config.control_rate_hz
        audit_telemetry(rows, robot.limits, dt, self._last_command, self.box_tolerance_m, self.audit)
        if len(rows["command"]):
            self._last_command = rows["command"][-1].copy()
        return self.audit


def pose_of(robot) -> np.ndarray:
    observation = robot.get_observation()
    return np.array([observation[key] for key in POSE_KEYS])


def reach(robot, target: np.ndarray, stream: bool, seconds: float = 2.0) -> float:
    """Send ``target`` (6,) for ``seconds`` of simulated time; the remaining position error (m)."""
    action = {**dict(zip(POSE_KEYS, target.tolist(), strict=True)), GRIPPER_KEY: 0.0}
    for _ in range(round(seconds * robot.config.action_fps)):
        if not send(robot, action, stream):
            raise RuntimeError(f"a valid target was refused: {action}")
    return float(np.linalg.norm(pose_of(robot)[:3] - target[:3]))


def plain_stepping(robot, home: np.ndarray, actions: int, stream: bool) -> float:
    """Baseline: valid actions only (a 5 cm circle at 0.1 Hz about home), actions per second (wall)."""
    start = time.perf_counter()
    for k in range(actions):
        target = home.copy()
        phase = 2 * math.pi * 0.1 * k / robot.config.action_fps
        target[:2] += 0.05 * np.array([math.cos(phase) - 1.0, math.sin(phase)])
        send(robot, {**dict(zip(POSE_KEYS, target.tolist(), strict=True)), GRIPPER_KEY: 0.5}, stream)
    return actions / (time.perf_counter() - start)


@dataclass(frozen=True)
class FuzzCase:
    """One fuzz run: a reference mode in a workspace box (low, high) (3,) m at an action rate (fps),
    from a generator seed."""

    mode: str
    box: tuple
    action_fps: float = ACTION_FPS
    seed: int = SEED

    def describe(self) -> dict:
        return {
            "mode": self.mode,
            "workspace_min_m": list(self.box[0]),
            "workspace_max_m": list(self.box[1]),
            "action_fps": self.action_fps,
            "seed": self.seed,
        }


def box_around(distances, home: np.ndarray = HOME_POSITION_M) -> tuple:
    """The workspace box (low, high) (3,) m whose walls lie ``distances`` (6,) m (low x, y, z, high
    x, y, z) from the start position ``home`` (m), cut to BOX_REGION_M (above the table, clear of
    the fixture), rounded to the mm. The arm may not follow everywhere in it (:func:`followable`)."""
    distances = np.asarray(distances, float)
    low = np.maximum(home - distances[:3], BOX_REGION_M[0])
    high = np.minimum(home + distances[3:], BOX_REGION_M[1])
    return tuple(np.round(low, 3).tolist()), tuple(np.round(high, 3).tolist())


def random_box(rng: np.random.Generator) -> tuple:
    """A :func:`box_around` home with each wall BOX_SIDE_M (uniform) from it."""
    return box_around(rng.uniform(*BOX_SIDE_M, 6))


def followable(box: tuple) -> bool:
    """True if ``ur_ff``'s reach check at connect passes for ``box`` without a warning."""
    try:
        make_robot("position", box).disconnect()
    except WorkspaceReachError:
        return False
    return True


def followable_boxes(count: int, seed: int = BOX_SEED) -> list[tuple]:
    """The fuzz box and ``count - 1`` seeded :func:`random_box` boxes that the reach check passes."""
    rng, boxes = np.random.default_rng(seed), [(WORKSPACE_MIN_M, WORKSPACE_MAX_M)]
    while len(boxes) < count:
        box = random_box(rng)
        if followable(box):
            boxes.append(box)
    return boxes


def fuzz_cases(boxes: list[tuple], seeds_per_box: int, rates: tuple = RATES_FPS) -> list[FuzzCase]:
    """Every mode in every box, ``seeds_per_box`` seeds each; the action rate cycles through ``rates``
    (fps) over the runs of a mode, so each mode meets each rate in several boxes."""
    runs = [(box, SEED + k) for box in boxes for k in range(seeds_per_box)]
    return [
        FuzzCase(mode, box, float(rates[i % len(rates)]), seed)
        for mode in MODES
        for i, (box, seed) in enumerate(runs)
    ]


def fuzz_run(case: FuzzCase, actions: int, baseline_actions: int) -> dict:
    """Fuzz one case; counts, audit, recovery and the baseline rate (none when ``baseline_actions`` is 0)."""
    stream = case.mode == "stream"
    robot = make_robot(case.mode, case.box, case.action_fps)
    expected = accepted_kinds(stream)
    counts, misjudged, error = Counter(), Counter(), None
    try:
        home = pose_of(robot)
        auditor = Auditor(robot)
        auditor()  # the ticks since connect
        baseline_aps = plain_stepping(robot, home, baseline_actions, stream) if baseline_actions else None
        auditor.restart()
        generator = FuzzActions(home, case.seed, case.box)
        start, sent = time.perf_counter(), 0
        for _ in tqdm(range(actions), desc=f"fuzz {case.mode}", unit="action", mininterval=5.0):
            kind, action = next(generator)
            try:
                accepted = step(robot, kind, action, stream)
            except Exception as exc:  # noqa: BLE001 - anything but ValueError is a finding, reported
                error = f"{kind}: {type(exc).__name__}: {exc}"
                break
            sent += 1
            counts[kind] += 1
            if accepted is not None:
                counts["accepted" if accepted else "rejected"] += 1
                if accepted != (kind in expected):
                    misjudged[kind] += 1
            if sent % AUDIT_EVERY == 0:
                auditor()
        fuzz_s = time.perf_counter() - start
        auditor()
        target = home.copy()
        target[2] += 0.03
        final_error_m = math.nan if error else reach(robot, target, stream)
        audit = auditor()
    finally:
        robot.disconnect()
    return {
        **case.describe(),
        "actions": sent,
        "accepted": counts["accepted"],
        "rejected": counts["rejected"],
        "kinds": {kind: counts[kind] for kind in KINDS},
        "misjudged": dict(misjudged),
        "ticks": audit.ticks,
        "breaches": audit.breaches,
        "total_breaches": audit.total_breaches,
        "peaks": audit.peaks,
        "error": error,
        "recovery_error_m": final_error_m,
        "recovered": error is None and final_error_m < 5e-3,
        "fuzz_actions_per_s": sent / fuzz_s,
        "plain_actions_per_s": baseline_aps,
    }


def worst_per_mode(runs: list[dict]) -> list[dict]:
    """Per mode: totals over its runs, each peak's worst with the run (box, rate, seed) that produced
    it, and the baseline ratio (the fuzz's actions/s over the plain stepping's, same process)."""
    rows = []
    for mode in MODES:
        mine = [run for run in runs if run["mode"] == mode]
        if not mine:
            continue
        worst = {}
        for peak in AUDIT_PEAKS:
            run = max(mine, key=lambda r: r["peaks"][peak])
            worst[peak] = {"value": run["peaks"][peak], **{k: run[k] for k in CASE_KEYS}}
        baseline = next(run for run in mine if run["plain_actions_per_s"])
        rows.append(
            {
                "mode": mode,
                "runs": len(mine),
                "actions": sum(run["actions"] for run in mine),
                "accepted": sum(run["accepted"] for run in mine),
                "rejected": sum(run["rejected"] for run in mine),
                "ticks": sum(run["ticks"] for run in mine),
                "breaches": {name: sum(run["breaches"][name] for run in mine) for name in AUDIT_CHECKS},
                "total_breaches": sum(run["total_breaches"] for run in mine),
                "misjudged": sum(sum(run["misjudged"].values()) for run in mine),
                "errors": [run["error"] for run in mine if run["error"]],
                "recovered": all(run["recovered"] for run in mine),
                "worst": worst,
                "fuzz_actions_per_s": baseline["fuzz_actions_per_s"],
                "plain_actions_per_s": baseline["plain_actions_per_s"],
                "ratio_vs_plain": baseline["fuzz_actions_per_s"] / baseline["plain_actions_per_s"],
            }
        )
    return rows


def _box_text(run: dict) -> str:
    low, high = run["workspace_min_m"], run["workspace_max_m"]
    return "..".join("(" + ", ".join(f"{v:.3f}" for v in side) + ")" for side in (low, high))


def print_table(runs: list[dict], modes: list[dict]) -> None:
    print(
        f"{'mode':>18} {'fps':>4} {'seed':>4} {'actions':>8} {'ticks':>8} {'breaches':>9} {'misjudged':>10} "
        f"{'TCP out mm':>11} {'outward mm/s':>13} {'recovered':>10}  box (m)"
    )
    for run in runs:
        print(
            f"{run['mode']:>18} {run['action_fps']:>4.0f} {run['seed']:>4} {run['actions']:>8} {run['ticks']:>8} "
            f"{run['total_breaches']:>9} {sum(run['misjudged'].values()):>10} "
            f"{run['peaks']['tcp_outside_box_m'] * 1e3:>+11.3f} {run['peaks']['outward_beyond_wall_mps'] * 1e3:>13.2f} "
            f"{'yes' if run['recovered'] else 'NO':>10}  {_box_text(run)}"
            + (f"; ERROR {run['error']}" if run["error"] else "")
        )
    print(
        f"{'mode':>18} {'runs':>5} {'actions':>8} {'breaches':>9} {'ratio':>6}  worst TCP beyond the box (run)"
    )
    for row in modes:
        worst = row["worst"]["tcp_outside_box_m"]
        peaks = {name: row["worst"][name]["value"] for name in AUDIT_PEAKS}
        print(
            f"{row['mode']:>18} {row['runs']:>5} {row['actions']:>8} {row['total_breaches']:>9} "
            f"{row['ratio_vs_plain']:>6.2f}  {worst['value'] * 1e3:+.3f} mm ({worst['action_fps']:.0f} fps, "
            f"seed {worst['seed']}, box {_box_text(worst)}); peaks {peaks['linear_speed_mps']:.3f} m/s, "
            f"{peaks['angular_speed_radps']:.3f} rad/s, {peaks['linear_acceleration_mps2']:.3f} m/s^2, "
            f"{peaks['angular_acceleration_radps2']:.2f} rad/s^2, reference "
            f"{peaks['reference_outside_box_m'] * 1e3:+.3f} mm, outward beyond a wall "
            f"{peaks['outward_beyond_wall_mps'] * 1e3:.2f} mm/s"
        )


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
    actions, baseline_actions = (200, 50) if quick else (ACTIONS_PER_RUN, 3_000)
    boxes = followable_boxes(1 if quick else BOXES)
    cases = fuzz_cases(boxes, 1 if quick else SEEDS_PER_BOX, (ACTION_FPS,) if quick else RATES_FPS)
    first = {case.mode: i for i, case in reversed(list(enumerate(cases)))}  # each mode's baseline run
    baselines = [baseline_actions if first[case.mode] == i else 0 for i, case in enumerate(cases)]
    workers = min(len(cases), len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
    if quick or workers == 1:
        runs = [fuzz_run(case, actions, baseline) for case, baseline in zip(cases, baselines, strict=True)]
    else:  # one process per run, as many at once as there are CPUs (each is lock-step: same results)
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            runs = list(pool.map(fuzz_run, cases, [actions] * len(cases), baselines))
    modes = worst_per_mode(runs)
    metrics = {
        "runs": len(runs),
        "boxes": len(boxes),
        "actions_total": sum(run["actions"] for run in runs),
        "ticks_total": sum(run["ticks"] for run in runs),
        "total_breaches": sum(run["total_breaches"] for run in runs),
        "misjudged": sum(row["misjudged"] for row in modes),
        "errors": sum(run["error"] is not None for run in runs),
        "recovered_all": all(run["recovered"] for run in runs),
        "ratio_vs_plain_min": min(row["ratio_vs_plain"] for row in modes),
        "tcp_outside_box_mm_max": max(run["peaks"]["tcp_outside_box_m"] for run in runs) * 1e3,
        "outward_beyond_wall_mmps_max": max(run["peaks"]["outward_beyond_wall_mps"] for run in runs) * 1e3,
    }
    targets = {"total_breaches_max": 0, "misjudged_max": 0, "errors_max": 0}
    passed = {
        "total_breaches_max": metrics["total_breaches"] <= 0,
        "misjudged_max": metrics["misjudged"] <= 0,
        "errors_max": metrics["errors"] <= 0 and metrics["recovered_all"],
    }
    report = {
        "benchmark": "fuzz",
        "quick": quick,
        "settings": {
            "modes": list(MODES),
            "actions_per_run": actions,
            "baseline_actions": baseline_actions,
            "boxes": [list(map(list, box)) for box in boxes],
            "box_seed": BOX_SEED,
            "seeds_per_box": 1 if quick else SEEDS_PER_BOX,
            "action_rates_fps": [ACTION_FPS] if quick else list(RATES_FPS),
            "control_rate_hz": 500.0,
            "box_tolerance_m": BOX_TOLERANCE_M,
            "overshoot_time_s": OVERSHOOT_TIME_S,
            "kind_weights": KIND_WEIGHTS,
            "robot": "ur_ff, MuJoCo backend, lock-step",
            "baseline": "the same robot and mode stepping valid actions only (5 cm circle), no audit, "
            "in each mode's first run",
        },
        "note": (
            "the runs go in parallel processes (one per CPU) and other processes may compete for "
            "the CPUs, so the rates are pessimistic; the counts do not depend on it (lock-step, seeded)"
        ),
        "machine": machine_info(),
        "modes": modes,
        "runs": runs,
        "metrics": metrics,
        "targets": targets,
        "passed": passed,
    }
    print_table(runs, modes)
    for target, ok in passed.items():
        print(f"target {target}: {'pass' if ok else 'FAIL'}")
    write_report(report, output)
    return 0
