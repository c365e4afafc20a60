"""``lerobot-ff bench seams``: reference velocity and acceleration jumps at RTC chunk seams versus
inside chunks, LeRobot 0.6.1's ``rtc`` queue logic versus ``ff_rtc``'s, in ``finite_difference`` and
``spline`` mode, on the simulated ``ur_ff``.

What is real: the queues, delays and prefixes are the real classes of both engines (stock:
``ActionQueue``, ``LatencyTracker``'s maximum, ``_normalize_prev_actions_length``,
``merge(real_delay=ceil(latency * fps))``, ``get()`` returning None on an empty queue; ff_rtc:
:class:`FFActionQueue` (an empty queue repeats the last executed action),
:class:`ConsumedDelayEstimator`, :func:`rtc_prefix`), the prefix weights are LeRobot's
``RTCProcessor.get_prefix_weights``, and the executed actions go to the robot: a lock-step MuJoCo
``ur_ff`` (default gains and limits, ``action_fps`` 15) through ``send_action`` (pose keys; in
spline mode the same keys carry control points), each advancing one action period of 500 Hz
control. When the engine has no action, nothing is sent, as lerobot-rollout sends nothing, and
:meth:`UrFf.step_without_action` runs the period's control ticks (what the real-time control thread
does meanwhile). Every number comes from the robot's control telemetry: the reference twist
``xd_d``, its acceleration ``xdd_d`` and the measured TCP twist ``xd`` of every tick.

What stands in: the policy. Each chunk is the demonstration's target motion, starting at the
robot's measured start pose (:func:`motion`), from where the executed actions are in it (the motion
time of the last executed action, carried as a 7th action column), off by a per-chunk error (a
smooth random offset, what two consecutive chunks of a learned policy disagree by), then pulled
towards the prefix with the prefix weights in quantile-normalised space (ideal inpainting, the
limit RTC guidance approaches). Inference runs lock-step: the first computation takes ``COLD_S``
(cold start), later ones ``LATENCY_S`` with jitter; the robot executes one action per period
meanwhile (none before the first chunk; ``floor(latency * fps + U(0, 1))`` periods, the control
loop's phase against the computation).

Per action period (its 33 or 34 ticks) the largest tick-to-tick change of the reference twist
(m/s, linear part), of its acceleration (m/s^2) and of the measured TCP twist (m/s, linear part) is
measured; a period is a *seam* period when it is among the first :data:`SEAM_PERIODS` periods
after a new chunk's first action (a spline point shapes four segments), otherwise *inside*. The
first :data:`STARTUP_S` after the first executed action are neither. Also reported: the largest
TCP position error after the start-up, and the ticks on which a speed, step, acceleration or
workspace limit shaped the command.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from lerobot_ff.benchmarks.report import write_benchmark
from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.control import TelemetryLog
from lerobot_ff.control.safety import Limit
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig

FPS = 15.0  # Hz: actions, knots (sim_rollout_pi05_rtc*.yaml)
CONTROL_HZ = 500.0
CHUNK = 50  # actions per chunk (pi05)
QUEUE_THRESHOLD = 25  # actions (sim_rollout_pi05_rtc*.yaml)
EXECUTION_HORIZON = 20  # actions
COLD_S = 1.5  # s: first inference (weights to the device, allocator, kernels)
LATENCY_S = 0.25  # s: later inferences, +- JITTER_S
JITTER_S = 0.1
CHUNK_ERROR_M = 0.003  # m: std of a chunk's offset from the motion (per axis)
CHUNK_ERROR_RAD = 0.01  # rad
SEAM_PERIODS = 4
# The safety limits that shape a command (counted per tick after the start-up)
SHAPING_LIMITS = Limit.WORKSPACE | Limit.SPEED | Limit.STEP | Limit.ACCELERATION
STARTUP_S = 1.0  # s from the first executed action that count neither as seam nor as inside
DURATION_S = 30.0
BOX_HALF_WIDTH = np.array([0.15, 0.15, 0.15, 0.5, 0.5, 0.5])  # m, rad: the normaliser's q01/q99 about home
ENGINES = ("rtc", "ff_rtc")
MODES = ("finite_difference", "spline")
QUANTITIES = (("velocity", "mps"), ("acceleration", "mps2"), ("tcp_velocity", "mps"))
"""Telemetry columns: ``xd_d`` (reference twist), ``xdd_d`` (its acceleration), ``xd`` (measured TCP twist)."""
AMPLITUDE_M, AMPLITUDE_RAD = 0.06, 0.2
PHASES_POSITION = np.array([0.0, 1.0, 2.0])  # rad, per axis
PHASES_ROTATION = np.array([0.5, 1.5, 2.5])


def motion(t: np.ndarray, home: np.ndarray) -> np.ndarray:
    """The demonstrated target motion (N,) s -> (N, 6): 6 cm / 0.2 rad (per rotation-vector
    component) at 0.25 Hz, from ``home`` (6,) at t = 0 (the simulated robot's start pose)."""
    t = np.asarray(t, dtype=float)[:, None]
    w = 0.5 * np.pi
    pose = np.repeat(np.asarray(home, float)[None], len(t), axis=0)
    pose[:, :3] += AMPLITUDE_M * (np.sin(w * t + PHASES_POSITION) - np.sin(PHASES_POSITION))
    pose[:, 3:] += AMPLITUDE_RAD * (np.sin(w * t + PHASES_ROTATION) - np.sin(PHASES_ROTATION))
    return pose


def normalise(pose: np.ndarray, home: np.ndarray) -> np.ndarray:
    """Quantile normalisation to [-1, 1] over the box ``home +- BOX_HALF_WIDTH``."""
    return (np.asarray(pose) - home) / BOX_HALF_WIDTH


def denormalise(values: np.ndarray, home: np.ndarray) -> np.ndarray:
    return home + np.asarray(values) * BOX_HALF_WIDTH


class StandInPolicy:
    """Chunks of :data:`CHUNK` normalised poses, inpainted towards the prefix with RTC's weights."""

    def __init__(self, rng: np.random.Generator, home: np.ndarray):
        from lerobot.configs import RTCAttentionSchedule
        from lerobot.policies.rtc import RTCConfig
        from lerobot.policies.rtc.modeling_rtc import RTCProcessor

        self.rng = rng
        self.home = np.asarray(home, float)
        self.rtc = RTCProcessor(
            RTCConfig(execution_horizon=EXECUTION_HORIZON, prefix_attention_schedule=RTCAttentionSchedule.EXP)
        )

    def chunk(self, phase_s: float, delay: int, prefix: torch.Tensor | None) -> torch.Tensor:
        """Rows ``[normalised pose (6), motion time (s)]``: the motion from ``phase_s``, the motion
        time of the last executed action (where the observed robot is in the task)."""
        error = np.concatenate([self.rng.normal(0, CHUNK_ERROR_M, 3), self.rng.normal(0, CHUNK_ERROR_RAD, 3)])
        times = phase_s + np.arange(1, CHUNK + 1) / FPS
        plan = np.concatenate(
            [normalise(motion(times, self.home) + error, self.home), times[:, None]], axis=1
        )
        plan = torch.as_tensor(plan, dtype=torch.float64)
        if prefix is not None:
            weights = self.rtc.get_prefix_weights(delay, EXECUTION_HORIZON, CHUNK)[:, None]
            padded = torch.zeros_like(plan)
            padded[: len(prefix)] = prefix
            plan = weights * padded + (1 - weights) * plan
        return plan


class StockEngine:
    """LeRobot 0.6.1's RTC queue logic (``RTCInferenceEngine._rtc_loop``), lock-step."""

    def __init__(self):
        from lerobot.policies.rtc import ActionQueue, LatencyTracker, RTCConfig

        self.queue = ActionQueue(RTCConfig(execution_horizon=EXECUTION_HORIZON))
        self.latency = LatencyTracker()

    def begin(self):
        from lerobot.rollout.inference.rtc import _normalize_prev_actions_length

        index = self.queue.get_action_index()
        leftover = self.queue.get_left_over()
        worst = self.latency.max()
        delay = math.ceil(worst * FPS) if worst else 0
        if leftover is not None:
            leftover = _normalize_prev_actions_length(leftover, target_steps=EXECUTION_HORIZON)
        return index, delay, leftover

    def finish(self, chunk: torch.Tensor, index: int, latency_s: float) -> None:
        self.latency.add(latency_s)
        self.queue.merge(chunk, chunk, math.ceil(latency_s * FPS), index)

    def get(self):
        return self.queue.get()

    def wants_inference(self) -> bool:
        return self.queue.qsize() <= QUEUE_THRESHOLD


class FFEngine:
    """ff_rtc's queue logic (:meth:`FFRTCInferenceEngine.produce_chunk`), lock-step."""

    def __init__(self):
        from lerobot.policies.rtc import RTCConfig

        from lerobot_ff.rollout.queue import ConsumedDelayEstimator, FFActionQueue

        self.queue = FFActionQueue(RTCConfig(execution_horizon=EXECUTION_HORIZON))
        self.delay = ConsumedDelayEstimator(window=10, cold=1)

    def begin(self):
        from lerobot_ff.rollout.queue import rtc_prefix

        snapshot = self.queue.snapshot()
        prefix, _ = rtc_prefix(snapshot, EXECUTION_HORIZON)
        return snapshot.index, self.delay.estimate(), prefix

    def finish(self, chunk: torch.Tensor, index: int, latency_s: float) -> None:
        merged = self.queue.merge(chunk, chunk, action_index_before_inference=index)
        self.delay.add(merged.consumed)

    def get(self):
        return self.queue.get()

    def wants_inference(self) -> bool:
        return self.queue.qsize() <= QUEUE_THRESHOLD


def make_robot(mode: str, seed: int) -> UrFf:
    """The lock-step MuJoCo ``ur_ff`` in ``mode`` at :data:`FPS` (default gains and limits), connected."""
    robot = UrFf(
        UrFfConfig(
            backend="mujoco",
            reference_mode=mode,
            action_fps=FPS,
            control_rate_hz=CONTROL_HZ,
            sim_cameras={},
            sim_seed=seed,
            telemetry_dir=None,
            id=f"seams_{mode}",
        )
    )
    robot.connect()
    return robot


def jerk_outliers(t: np.ndarray, xdd: np.ndarray) -> tuple[int, float]:
    """(ticks whose jerk leaves its neighbours' range, largest ratio to that range) of a reference
    linear acceleration ``xdd`` (N, 3) m/s^2 sampled at times ``t`` (N,) s. (The angular part is
    not piecewise linear in time: the spline runs on rotation vectors.)"""
    jerk = np.diff(xdd, axis=0) / np.diff(t)[:, None]  # (N-1, 3) m/s^3
    scale = np.abs(jerk).max() + 1e-12
    left, mid, right = jerk[:-4], jerk[2:-2], jerk[4:]  # neighbours two ticks away: across a knot
    low, high = np.minimum(left, right), np.maximum(left, right)
    excess = np.maximum(low - mid, mid - high).clip(min=0)
    tolerance = 1e-6 * scale
    ratio = float((excess / (high - low + tolerance)).max())
    return int((excess > tolerance).any(axis=1).sum()), ratio


def tick_jumps(values: np.ndarray, period_of: np.ndarray, periods: int) -> np.ndarray:
    """Per action period, the largest tick-to-tick change of ``values`` (N, 3) (norm); a tick's
    change (from the tick before) counts in the period of the tick."""
    jumps = np.zeros(periods)
    np.maximum.at(jumps, period_of[1:], np.linalg.norm(np.diff(values, axis=0), axis=1))
    return jumps


def run_one(engine_name: str, mode: str, seed: int = 0, duration_s: float = DURATION_S, engine=None) -> dict:
    """One lock-step rollout on the simulated ``ur_ff``; the per-period jumps of its telemetry and the
    seams. ``engine``: the queue logic (``begin``, ``finish``, ``get``, ``wants_inference``, ``queue``);
    None: ``engine_name``'s of :data:`ENGINES`."""
    rng = np.random.default_rng(seed)
    if engine is None:
        engine = StockEngine() if engine_name == "rtc" else FFEngine()
    robot = make_robot(mode, seed)
    try:
        observation = robot.get_observation()
        home = np.array([observation[key] for key in POSE_KEYS])  # the motion starts where the robot is
        policy = StandInPolicy(rng, home)
        robot.loop.swap_telemetry(TelemetryLog())  # from here on: the ticks of the rollout
        periods = int(duration_s * FPS)
        starts = np.zeros(periods)  # s, driver clock: each period's first tick
        pending = None  # (ready period, chunk, index, latency)
        phase = 0.0  # s: motion time of the last executed action
        chunk_of: list[int] = []  # per period: merged chunks so far (the executed action's chunk)
        merged = 0
        executed_none = 0
        for period in range(periods):
            if pending is not None and period >= pending[0]:
                _, chunk, index, latency = pending
                engine.finish(chunk, index, latency)
                merged += 1
                pending = None
            if pending is None and engine.wants_inference():
                index, delay, prefix = engine.begin()
                latency = COLD_S if merged == 0 else LATENCY_S + rng.uniform(-JITTER_S, JITTER_S)
                chunk = policy.chunk(phase, delay, prefix)
                # the control loop's phase against the computation: floor or ceil of latency * fps periods
                pending = (period + math.floor(latency * FPS + rng.uniform()), chunk, index, latency)
            action = engine.get()  # ff_rtc's queue repeats the last executed action when empty
            starts[period] = robot.now()
            if action is None:  # lerobot-rollout sends nothing; the control loop runs on
                executed_none += 1
                chunk_of.append(-1)
                robot.step_without_action()
            else:
                phase = float(action[6])
                pose = denormalise(action[:6].numpy(), home)
                robot.send_action(dict(zip(POSE_KEYS, pose.tolist(), strict=True)))  # + one period of ticks
                chunk_of.append(merged)
        rows = robot.loop.swap_telemetry(TelemetryLog()).arrays()
    finally:
        robot.disconnect()
    return {
        "engine": engine_name,
        "mode": mode,
        "empty_queue_periods": executed_none,
        "held_actions": int(getattr(engine.queue, "held", 0)),
        "home": home,
        **period_statistics(rows, starts, np.array(chunk_of)),
    }


def period_statistics(
    rows: dict[str, np.ndarray], starts: np.ndarray, chunk_of: np.ndarray, fps: float = FPS
) -> dict:
    """The seams and per-period jumps of a control log ``rows`` (``t`` s on the clock of ``starts``)
    cut into action periods: ``starts`` (P,) s, each period's first tick (the ticks before the first
    period are not counted, a tick counts in the last period it is at or after); ``chunk_of`` (P,)
    the chunk the period's executed action came from (1 the first, -1 none executed). A seam is the
    first period of a chunk after the first one; the :data:`SEAM_PERIODS` from it are seam periods,
    the others inside ones, the :data:`STARTUP_S` from the first executed action neither."""
    periods = len(starts)
    counted = rows["t"] >= starts[0]
    rows = {name: values[counted] for name, values in rows.items()}
    period_of = np.searchsorted(starts, rows["t"], side="right") - 1
    ticks = np.bincount(period_of, minlength=periods)
    v_jump = tick_jumps(rows["xd_d"][:, :3], period_of, periods)
    a_jump = tick_jumps(rows["xdd_d"][:, :3], period_of, periods)
    tcp_jump = tick_jumps(rows["xd"][:, :3], period_of, periods)
    # The start-up (STARTUP_S from the first executed action: the step from rest onto the first chunk,
    # the four spline segments it shapes, the admittance's transient) is neither seam nor inside.
    settled_from = int(np.flatnonzero(chunk_of >= 1)[0]) + round(STARTUP_S * fps)
    first = np.flatnonzero((chunk_of[1:] != chunk_of[:-1]) & (chunk_of[1:] > 1)) + 1  # seams (not the start)
    seam = np.zeros(periods, dtype=bool)
    for f in first:
        seam[f : f + SEAM_PERIODS] = True
    inside = ~seam
    inside[:settled_from] = False
    seam[:settled_from] = False
    first = first[first >= settled_from]
    settled = period_of >= settled_from
    tracking_error = np.linalg.norm(rows["x_d"][settled, :3] - rows["x"][settled, :3], axis=1)
    return {
        "seams": int(len(first)),
        "ticks_per_period": (int(ticks.min()), int(ticks.max())),
        "tracking_error_max_m": float(tracking_error.max()) if settled.any() else 0.0,
        "stale_ticks": int(np.count_nonzero(rows["limit_flags"][settled] & Limit.STALE)),
        "ticks_after_start": int(np.count_nonzero(settled)),
        "limited_ticks": int(np.count_nonzero(rows["limit_flags"][settled] & SHAPING_LIMITS)),
        "velocity_jumps_seam": v_jump[seam],
        "velocity_jumps_inside": v_jump[inside],
        "acceleration_jumps_seam": a_jump[seam],
        "acceleration_jumps_inside": a_jump[inside],
        "tcp_velocity_jumps_seam": tcp_jump[seam],
        "tcp_velocity_jumps_inside": tcp_jump[inside],
    }


def main(output: str, quick: bool = False) -> int:
    duration = 8.0 if quick else DURATION_S
    seeds = (0,) if quick else (0, 1, 2, 3, 4)
    rows = []
    for mode in MODES:
        for engine in ENGINES:
            runs = [run_one(engine, mode, seed, duration) for seed in seeds]
            row = {"engine": engine, "mode": mode, "seeds": len(seeds)}
            row["seams"] = sum(r["seams"] for r in runs)
            row["empty_queue_periods"] = sum(r["empty_queue_periods"] for r in runs)
            row["held_actions"] = sum(r["held_actions"] for r in runs)
            row["stale_ticks_after_start"] = sum(r["stale_ticks"] for r in runs)
            row["ticks_per_period_min"] = min(r["ticks_per_period"][0] for r in runs)
            row["ticks_per_period_max"] = max(r["ticks_per_period"][1] for r in runs)
            row["tracking_error_max_m"] = max(r["tracking_error_max_m"] for r in runs)
            row["limited_ticks_after_start"] = sum(r["limited_ticks"] for r in runs)
            row["ticks_after_start"] = sum(r["ticks_after_start"] for r in runs)
            row["seeds_limited"] = sum(r["limited_ticks"] > 0 for r in runs)
            for quantity, unit in QUANTITIES:
                for where in ("seam", "inside"):
                    values = np.concatenate([r[f"{quantity}_jumps_{where}"] for r in runs])
                    row[f"{quantity}_jump_{where}_max_{unit}"] = float(values.max())
                    row[f"{quantity}_jump_{where}_p90_{unit}"] = float(np.percentile(values, 90))
            rows.append(row)
    print(
        "tick-to-tick jump (linear part) in the simulated ur_ff's telemetry, max / p90 over action periods: "
        "reference v m/s, reference a m/s^2, measured TCP v m/s"
    )
    print(
        f"{'mode':<18} {'engine':<7} {'seams':>5} {'v seam':>15} {'v inside':>15} {'a seam':>15} {'a inside':>15}"
        f" {'tcp v seam':>15} {'tcp v inside':>15} {'track mm':>8} {'empty':>5} {'held':>5} {'limited (seeds)':>16}"
    )
    for r in rows:
        cells = [
            f"{r[f'{q}_jump_{w}_max_{u}']:.4f}/{r[f'{q}_jump_{w}_p90_{u}']:.4f}"
            for q, u in QUANTITIES
            for w in ("seam", "inside")
        ]
        print(
            f"{r['mode']:<18} {r['engine']:<7} {r['seams']:>5} "
            + " ".join(f"{c:>15}" for c in cells)
            + f" {r['tracking_error_max_m'] * 1e3:>8.2f} {r['empty_queue_periods']:>5} {r['held_actions']:>5}"
            + f" {100 * r['limited_ticks_after_start'] / r['ticks_after_start']:>9.1f}% ({r['seeds_limited']}/{r['seeds']})"
        )
    metrics = {
        f"{r['mode']}/{r['engine']}/{k}": v
        for r in rows
        for k, v in r.items()
        if k.endswith(("_mps", "_mps2"))
    }
    for mode in MODES:
        stock, ours = (next(r for r in rows if r["mode"] == mode and r["engine"] == e) for e in ENGINES)
        metrics[f"{mode}/acceleration_jump_seam_ratio_rtc_over_ff_rtc"] = stock[
            "acceleration_jump_seam_max_mps2"
        ] / max(ours["acceleration_jump_seam_max_mps2"], 1e-12)
        metrics[f"{mode}/tcp_velocity_jump_seam_ratio_rtc_over_ff_rtc"] = stock[
            "tcp_velocity_jump_seam_max_mps"
        ] / max(ours["tcp_velocity_jump_seam_max_mps"], 1e-12)
        metrics[f"{mode}/velocity_jump_seam_ratio_rtc_over_ff_rtc"] = stock[
            "velocity_jump_seam_max_mps"
        ] / max(ours["velocity_jump_seam_max_mps"], 1e-12)
    settings = {
        "fps": FPS,
        "control_hz": CONTROL_HZ,
        "chunk": CHUNK,
        "queue_threshold": QUEUE_THRESHOLD,
        "execution_horizon": EXECUTION_HORIZON,
        "cold_s": COLD_S,
        "latency_s": LATENCY_S,
        "jitter_s": JITTER_S,
        "chunk_error_m": CHUNK_ERROR_M,
        "chunk_error_rad": CHUNK_ERROR_RAD,
        "duration_s": duration,
        "seeds": list(seeds),
        "robot": "ur_ff, MuJoCo backend, lock-step, default gains and limits",
        "home": runs[0]["home"].tolist(),
    }
    write_benchmark("seams", quick, settings, rows, metrics, output)
    return 0
