"""``lerobot-ff bench fuzz``: adversarial actions through ``UrFf.send_action`` in every reference mode.

The ``ur_ff`` robot on the MuJoCo backend in lock-step (each accepted action advances one action
period of 500 Hz control) gets ``actions`` fuzzed actions per reference mode from a seeded
generator (:class:`FuzzActions`): valid targets (small steps, jumps across the box, targets outside
it), all-zero poses, NaN / +-inf / huge values, wrong types (strings, bytes, None, complex, bool,
sequences, arrays), missing, extra and unknown keys, absurd rotation vectors, non-dicts, pauses
longer than the stale timeout, and wall turns (full speed at a wall, then a target far along it,
which broke the acceleration limit and the box before issue 11). In stream mode the pose goes
through ``feed_stream`` and ``send_action`` carries the gripper.

Judged on every control tick from the telemetry (:func:`lerobot_ff.control.audit_telemetry`, every
documented limit; breaches must be 0), on every action (refused exactly when its kind is invalid:
``misjudged`` must be 0; nothing but ``ValueError`` may escape) and at the end (the robot still
reaches a valid target: it keeps working after refused actions). Valid orientations stay within
:data:`MAX_TILT_RAD` of the start so the gripper cannot reach the table: the fuzz is about the
limits, not about collisions (a force stop would end the run and be reported as an error).

Baseline in the same run: the same robot and mode stepping valid actions only (a slow circle in the
box, no fuzz, no audit); the ratio is the fuzz's actions/s over the plain lock-step actions/s.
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
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig

MODES = ("position", "finite_difference", "spline", "stream")
ACTION_FPS = (
    100.0  # 5 control ticks per accepted action: more actions per simulated second than a policy sends
)
WORKSPACE_MIN_M = (-0.35, 0.30, 0.15)
WORKSPACE_MAX_M = (0.05, 0.55, 0.40)
"""A box (m) around the simulated robot's home, above the table and clear of the fixture, inside
what the arm can follow: ``ur_ff``'s reach check passes for it with the tool as at home (its
far high corner used to be (x_min, 0.65, 0.45), out of reach, where the arm left the box)."""
MAX_TILT_RAD = 0.6
OUTSIDE_M = 0.2  # how far beyond the box "outside" targets reach
BOX_TOLERANCE_M = 5e-4  # how far outside the box the measured TCP may be (issue 11's bound)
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


def make_action(kind: str, pose: np.ndarray, gripper: float, key: str, bad) -> object:
    """The fuzz action of ``kind`` built around a valid ``pose`` (6,) and ``gripper``; ``key`` (one of
    ACTION_KEYS) and ``bad`` (a BAD_VALUES member) are used by the kinds that break one entry.
    ``pause`` is not an action: None."""
    action = {**dict(zip(POSE_KEYS, pose.tolist(), strict=True)), GRIPPER_KEY: gripper}
    if kind in ("valid", "jump", "outside"):
        return action
    if kind == "wall_turn":  # the target beyond one wall; step() drives at it, then turns
        axis = ACTION_KEYS.index(key) % 3
        beyond = WORKSPACE_MAX_M[axis] + 0.1 if gripper > 0.5 else WORKSPACE_MIN_M[axis] - 0.1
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
    """A seeded, endless stream of ``(kind, action)`` around the start pose ``home`` (6,)."""

    def __init__(self, home: np.ndarray, seed: int = SEED):
        self.rng = np.random.default_rng(seed)
        self.home = np.asarray(home, float)
        self.low, self.high = np.array(WORKSPACE_MIN_M), np.array(WORKSPACE_MAX_M)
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
        return kind, make_action(kind, pose, gripper, key, bad)


def make_robot(mode: str):
    """The lock-step MuJoCo ``ur_ff`` in ``mode`` with the fuzz workspace, connected."""
    robot = UrFf(
        UrFfConfig(
            backend="mujoco",
            reference_mode=mode,
            action_fps=ACTION_FPS,
            workspace_min_m=list(WORKSPACE_MIN_M),
            workspace_max_m=list(WORKSPACE_MAX_M),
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
    low, high = np.array(WORKSPACE_MIN_M), np.array(WORKSPACE_MAX_M)
    axis = int(np.argmax(np.maximum(low - pose[:3], pose[:3] - high)))
    wall = high[axis] if pose[axis] > high[axis] else low[axis]
    accepted = True
    for _ in range(round(1.5 * ACTION_FPS)):
        accepted &= send(robot, action, stream)
        if abs(pose_of(robot)[axis] - wall) < near_m:
            break
    along = (axis + 1) % 3
    turned = pose.copy()
    turned[along] = low[along] if pose_of(robot)[along] > 0.5 * (low[along] + high[along]) else high[along]
    for _ in range(round(0.3 * ACTION_FPS)):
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
    for _ in range(round(seconds * ACTION_FPS)):
        if not send(robot, action, stream):
            raise RuntimeError(f"a valid target was refused: {action}")
    return float(np.linalg.norm(pose_of(robot)[:3] - target[:3]))


def plain_stepping(robot, home: np.ndarray, actions: int, stream: bool) -> float:
    """Baseline: valid actions only (a 5 cm circle at 0.1 Hz about home), actions per second (wall)."""
    start = time.perf_counter()
    for k in range(actions):
        target = home.copy()
        phase = 2 * math.pi * 0.1 * k / ACTION_FPS
        target[:2] += 0.05 * np.array([math.cos(phase) - 1.0, math.sin(phase)])
        send(robot, {**dict(zip(POSE_KEYS, target.tolist(), strict=True)), GRIPPER_KEY: 0.5}, stream)
    return actions / (time.perf_counter() - start)


def fuzz_mode(mode: str, actions: int, baseline_actions: int, seed: int = SEED) -> dict:
    """Fuzz one reference mode; counts, audit, recovery and the baseline rate."""
    stream = mode == "stream"
    robot = make_robot(mode)
    expected = accepted_kinds(stream)
    counts, misjudged, error = Counter(), Counter(), None
    try:
        home = pose_of(robot)
        auditor = Auditor(robot)
        auditor()  # the ticks since connect
        baseline_aps = plain_stepping(robot, home, baseline_actions, stream)
        auditor()
        generator = FuzzActions(home, seed)
        start, sent = time.perf_counter(), 0
        for _ in tqdm(range(actions), desc=f"fuzz {mode}", unit="action", mininterval=1.0):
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
        "mode": mode,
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
        "ratio_vs_plain": sent / fuzz_s / baseline_aps,
    }


def print_table(rows: list[dict]) -> None:
    print(
        f"{'mode':>18} {'actions':>8} {'accepted':>9} {'rejected':>9} {'breaches':>9} {'misjudged':>10} "
        f"{'ticks':>8} {'fuzz act/s':>11} {'plain act/s':>12} {'ratio':>6} {'recovered':>10}"
    )
    for row in rows:
        print(
            f"{row['mode']:>18} {row['actions']:>8} {row['accepted']:>9} {row['rejected']:>9} "
            f"{row['total_breaches']:>9} {sum(row['misjudged'].values()):>10} {row['ticks']:>8} "
            f"{row['fuzz_actions_per_s']:>11.0f} {row['plain_actions_per_s']:>12.0f} "
            f"{row['ratio_vs_plain']:>6.2f} {'yes' if row['recovered'] else 'NO':>10}"
        )
    for row in rows:
        peaks = row["peaks"]
        print(
            f"{row['mode']:>18} peaks: {peaks['linear_speed_mps']:.3f} m/s, {peaks['angular_speed_radps']:.3f} rad/s, "
            f"{peaks['linear_acceleration_mps2']:.3f} m/s^2, {peaks['angular_acceleration_radps2']:.2f} rad/s^2, "
            f"TCP {peaks['tcp_outside_box_m'] * 1e3:+.3f} mm / reference {peaks['reference_outside_box_m'] * 1e3:+.3f} mm "
            "beyond the box" + (f"; ERROR {row['error']}" if row["error"] else "")
        )


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
    actions, baseline_actions = (200, 50) if quick else (100_000, 3_000)
    workers = min(len(MODES), os.cpu_count() or 1)
    if quick or workers == 1:
        rows = [fuzz_mode(mode, actions, baseline_actions) for mode in MODES]
    else:  # one process per mode, as many at once as there are CPUs (each is lock-step: same results)
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            rows = list(pool.map(fuzz_mode, MODES, [actions] * len(MODES), [baseline_actions] * len(MODES)))
    metrics = {
        "actions_per_mode": min(row["actions"] for row in rows),
        "total_breaches": sum(row["total_breaches"] for row in rows),
        "misjudged": sum(sum(row["misjudged"].values()) for row in rows),
        "errors": sum(row["error"] is not None for row in rows),
        "recovered_all": all(row["recovered"] for row in rows),
        "ratio_vs_plain_min": min(row["ratio_vs_plain"] for row in rows),
        "tcp_outside_box_mm_max": max(row["peaks"]["tcp_outside_box_m"] for row in rows) * 1e3,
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
            "actions_per_mode": actions,
            "baseline_actions": baseline_actions,
            "seed": SEED,
            "action_fps": ACTION_FPS,
            "control_rate_hz": 500.0,
            "workspace_min_m": list(WORKSPACE_MIN_M),
            "workspace_max_m": list(WORKSPACE_MAX_M),
            "box_tolerance_m": BOX_TOLERANCE_M,
            "kind_weights": KIND_WEIGHTS,
            "robot": "ur_ff, MuJoCo backend, lock-step",
            "baseline": "the same robot and mode stepping valid actions only (5 cm circle), no audit",
        },
        "note": (
            "the modes run in parallel processes (one per CPU) and other processes may compete for "
            "the CPUs, so the rates are pessimistic; the counts do not depend on it (lock-step, seeded)"
        ),
        "machine": machine_info(),
        "modes": rows,
        "metrics": metrics,
        "targets": targets,
        "passed": passed,
    }
    print_table(rows)
    for target, ok in passed.items():
        print(f"target {target}: {'pass' if ok else 'FAIL'}")
    write_report(report, output)
    return 0
