"""``lerobot-ff bench seams``: reference velocity and acceleration jumps at RTC chunk seams versus
inside chunks, LeRobot 0.6.1's ``rtc`` queue logic versus ``ff_rtc``'s, in ``finite_difference`` and
``spline`` mode.

What is real and what stands in: the queues, delays and prefixes are the real classes of both
engines (stock: ``ActionQueue``, ``LatencyTracker``'s maximum, ``_normalize_prev_actions_length``,
``merge(real_delay=ceil(latency * fps))``, ``get()`` returning None on an empty queue;
ff_rtc: :class:`FFActionQueue`, :class:`ConsumedDelayEstimator`, :func:`rtc_prefix`), the prefix
weights are LeRobot's ``RTCProcessor.get_prefix_weights``, and the references are lerobot_ff's
(``make_reference``, sampled at 500 Hz as ``ur_ff``'s control loop samples them). The policy is a
stand-in: each chunk is the demonstration's target motion from where the observed robot is in it
(the motion time of the last executed action, carried as a 7th action column), off by
a per-chunk error (a smooth random offset, what two consecutive chunks of a learned policy disagree
by), then pulled towards the prefix with the prefix weights in quantile-normalised space (ideal
inpainting, the limit RTC guidance approaches). Inference runs lock-step: the first computation
takes ``COLD_S`` (cold start), later ones ``LATENCY_S`` with jitter; the robot executes one action
per period meanwhile (none before the first chunk; ``floor(latency * fps + U(0, 1))`` periods, the
control loop's phase against the computation). No trained π0.5 and no MuJoCo dynamics: the
numbers are about the *reference* the controller tracks and feeds forward.

Per action period the largest tick-to-tick change of the reference twist (m/s, linear part) and of
its acceleration (m/s^2) is measured; a period is a *seam* period when it is among the first
:data:`SEAM_PERIODS` periods after a new chunk's first action (a spline point shapes four
segments), otherwise *inside*.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from lerobot_ff.benchmarks.report import machine_info, write_report
from lerobot_ff.trajectory.reference import make_reference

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
DURATION_S = 30.0
HOME = np.array([0.45, 0.0, 0.3, 0.0, 3.1, 0.0])
LOW = HOME - np.array([0.15, 0.15, 0.15, 0.5, 0.5, 0.5])  # quantile box of the normaliser (q01)
HIGH = HOME + np.array([0.15, 0.15, 0.15, 0.5, 0.5, 0.5])  # (q99)
ENGINES = ("rtc", "ff_rtc")
MODES = ("finite_difference", "spline")


def motion(t: np.ndarray) -> np.ndarray:
    """The demonstrated target motion (N,) s -> (N, 6): 6 cm / 0.2 rad at 0.25 Hz about HOME."""
    t = np.asarray(t, dtype=float)[:, None]
    pose = np.repeat(HOME[None], len(t), axis=0)
    pose[:, :3] += 0.06 * np.sin(0.5 * np.pi * t + np.array([0.0, 1.0, 2.0]))
    pose[:, 3:] += 0.2 * np.sin(0.5 * np.pi * t + np.array([0.5, 1.5, 2.5]))
    return pose


def normalise(pose: np.ndarray) -> np.ndarray:
    return 2.0 * (pose - LOW) / (HIGH - LOW) - 1.0


def denormalise(values: np.ndarray) -> np.ndarray:
    return LOW + (np.asarray(values) + 1.0) * (HIGH - LOW) / 2.0


class StandInPolicy:
    """Chunks of :data:`CHUNK` normalised poses, inpainted towards the prefix with RTC's weights."""

    def __init__(self, rng: np.random.Generator):
        from lerobot.configs import RTCAttentionSchedule
        from lerobot.policies.rtc import RTCConfig
        from lerobot.policies.rtc.modeling_rtc import RTCProcessor

        self.rng = rng
        self.rtc = RTCProcessor(
            RTCConfig(execution_horizon=EXECUTION_HORIZON, prefix_attention_schedule=RTCAttentionSchedule.EXP)
        )

    def chunk(self, phase_s: float, delay: int, prefix: torch.Tensor | None) -> torch.Tensor:
        """Rows ``[normalised pose (6), motion time (s)]``: the motion from ``phase_s``, the motion
        time of the last executed action (where the observed robot is in the task)."""
        error = np.concatenate([self.rng.normal(0, CHUNK_ERROR_M, 3), self.rng.normal(0, CHUNK_ERROR_RAD, 3)])
        times = phase_s + np.arange(1, CHUNK + 1) / FPS
        plan = np.concatenate([normalise(motion(times) + error), times[:, None]], axis=1)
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


def run_one(engine_name: str, mode: str, seed: int = 0, duration_s: float = DURATION_S) -> dict:
    """One lock-step rollout; returns the per-period jumps and the seams."""
    rng = np.random.default_rng(seed)
    policy = StandInPolicy(rng)
    engine = StockEngine() if engine_name == "rtc" else FFEngine()
    reference = make_reference(mode, period_s=1 / FPS, interpolation="linear")
    reference.reset(motion(np.zeros(1))[0], 0.0)
    dt = 1.0 / CONTROL_HZ
    periods = int(duration_s * FPS)
    pending = None  # (ready period, chunk, index, latency)
    phase = 0.0  # s: motion time of the last executed action
    chunk_of: list[int] = []  # per period: merged chunks so far (the executed action's chunk)
    merged = 0
    executed_none = 0
    v_jump, a_jump = np.zeros(periods), np.zeros(periods)
    t = 0.0
    x_prev = reference.sample(t)
    for period in range(periods):
        if pending is not None and period >= pending[0]:
            _, chunk, index, latency = pending
            engine.finish(chunk, index, latency)
            merged += 1
            pending = None
        if pending is None and (engine.queue.qsize() <= QUEUE_THRESHOLD):
            index, delay, prefix = engine.begin()
            latency = COLD_S if merged == 0 else LATENCY_S + rng.uniform(-JITTER_S, JITTER_S)
            chunk = policy.chunk(phase, delay, prefix)
            # the control loop's phase against the computation: floor or ceil of latency * fps periods
            pending = (period + math.floor(latency * FPS + rng.uniform()), chunk, index, latency)
        action = engine.get()
        if action is None:
            executed_none += 1
            chunk_of.append(-1)
        else:
            phase = float(action[6])
            reference.offer(period / FPS, denormalise(action[:6].numpy()))  # the action time, exact
            chunk_of.append(merged)
        # the 500 Hz ticks up to the next action's time (33 or 34; the tick at that time follows it)
        while t + dt < (period + 1) / FPS - 1e-9:
            t += dt
            x = reference.sample(t)
            v_jump[period] = max(v_jump[period], float(np.linalg.norm(x[1][:3] - x_prev[1][:3])))
            a_jump[period] = max(a_jump[period], float(np.linalg.norm(x[2][:3] - x_prev[2][:3])))
            x_prev = x
    chunk_of = np.array(chunk_of)
    first = np.flatnonzero((chunk_of[1:] != chunk_of[:-1]) & (chunk_of[1:] > 1)) + 1  # seams (not the start)
    seam = np.zeros(periods, dtype=bool)
    for f in first:
        seam[f : f + SEAM_PERIODS] = True
    started = np.flatnonzero(chunk_of >= 1)
    inside = ~seam
    inside[: started[0] + SEAM_PERIODS] = False  # the start-up is neither
    return {
        "engine": engine_name,
        "mode": mode,
        "seams": int(len(first)),
        "empty_queue_periods": executed_none,
        "velocity_jumps_seam": v_jump[seam],
        "velocity_jumps_inside": v_jump[inside],
        "acceleration_jumps_seam": a_jump[seam],
        "acceleration_jumps_inside": a_jump[inside],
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
            for quantity, unit in (("velocity", "mps"), ("acceleration", "mps2")):
                for where in ("seam", "inside"):
                    values = np.concatenate([r[f"{quantity}_jumps_{where}"] for r in runs])
                    row[f"{quantity}_jump_{where}_max_{unit}"] = float(values.max())
                    row[f"{quantity}_jump_{where}_p90_{unit}"] = float(np.percentile(values, 90))
            rows.append(row)
    print("tick-to-tick jump of the reference (linear part), max / p90 over action periods: v m/s, a m/s^2")
    print(
        f"{'mode':<18} {'engine':<7} {'seams':>5} {'v seam':>15} {'v inside':>15} {'a seam':>15} {'a inside':>15}"
    )
    for r in rows:
        cells = [
            f"{r[f'{q}_jump_{w}_max_{u}']:.4f}/{r[f'{q}_jump_{w}_p90_{u}']:.4f}"
            for q, u in (("velocity", "mps"), ("acceleration", "mps2"))
            for w in ("seam", "inside")
        ]
        print(f"{r['mode']:<18} {r['engine']:<7} {r['seams']:>5} " + " ".join(f"{c:>15}" for c in cells))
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
    }
    write_report(
        {
            "benchmark": "seams",
            "quick": quick,
            "settings": settings,
            "rows": rows,
            "metrics": metrics,
            "machine": machine_info(),
        },
        output,
    )
    return 0
