"""``lerobot-ff bench async-seams``: reference velocity and acceleration jumps at chunk changes when
LeRobot 0.6.1's async ``robot_client`` drives the simulated ``ur_ff``, for each of the client's
aggregate functions, in ``finite_difference`` and ``spline`` mode, beside ``lerobot-rollout``'s
``sync`` engine (the same policy, a chunk executed whole, then the next computed meanwhile the robot
waits).

Everything but the queue logic is :mod:`lerobot_ff.benchmarks.seams`' (the lock-step MuJoCo
``ur_ff`` at 15 Hz, the stand-in policy without a prefix, its latencies, the per-period jumps of the
telemetry, the seam and inside periods). The queue is the stock client's: chunks enter through
``RobotClient._aggregate_action_queues`` with the named ``AGGREGATE_FUNCTIONS`` entry, each chunk's
actions labelled from the observation's timestep (the latest executed action's, so the chunk's first
action is dropped) as the stock server's ``_time_action_chunk`` labels them.

When does the client get a chunk? Two servers:

- ``stock``: the stock server infers only an observation that is a *must-go* one (sent when the
  client's queue is empty) or not similar to the last one it inferred (``observations_similar``:
  the norm of the state difference under ``atol = 1``). ``ur_ff``'s state is in metres and radians,
  so every observation of a running task is "similar": the server infers only when the queue has
  run empty (the log of the stock server driving ``ur_ff`` in the e2e tests: every inference
  ``must_go: True``). Chunks never overlap and the aggregate function never acts;
- ``overlap``: a server that infers every observation the client sends once its queue is at or
  under ``chunk_size_threshold`` (what the client intends; with a state of larger numbers, or a
  patched filter): the new chunk overlaps the rest of the queue and the aggregate function blends.

``lerobot-ff bench async-seams-grpc`` (:mod:`lerobot_ff.benchmarks.async_grpc`) measures the same
through the stock server and client over gRPC and the stock ``lerobot-rollout``, in real time.
"""

from __future__ import annotations

import tempfile
import threading
from queue import Queue
from types import SimpleNamespace

import numpy as np
import torch

from lerobot_ff.benchmarks import seams
from lerobot_ff.benchmarks.report import write_benchmark

THRESHOLD = 0.5  # the client's chunk_size_threshold (its default)
SERVERS = ("stock", "overlap")
DURATION_S = 20.0  # s per run (18 engines and modes, 2 seeds: about 10 min on the shared 2-core machine)


class ClientQueue:
    """The stock ``RobotClient``'s queue and aggregation, lock-step (no threads, no gRPC)."""

    def __init__(self, aggregate_fn_name: str, server: str):
        from lerobot.async_inference.configs import get_aggregate_function

        from lerobot_ff.async_inference import robot_client_module
        from lerobot_ff.async_inference.hook import stock_of

        with tempfile.TemporaryDirectory() as log_dir:  # the client's import writes logs/ there
            RobotClient = robot_client_module(log_dir).RobotClient  # noqa: N806  (a class)

        self.aggregate = get_aggregate_function(aggregate_fn_name)
        self.server = server
        self._aggregate_action_queues = stock_of(RobotClient._aggregate_action_queues)
        # The attributes the stock method reads and writes on a client.
        self.client = SimpleNamespace(
            action_queue=Queue(),
            action_queue_lock=threading.Lock(),
            latest_action=-1,
            latest_action_lock=threading.Lock(),
        )
        self.queue = self.client.action_queue

    def qsize(self) -> int:
        return self.client.action_queue.qsize()

    def wants_inference(self) -> bool:
        queued = self.client.action_queue.qsize()
        if self.server == "stock":
            return queued == 0  # only a must-go observation passes the stock server's filter
        return queued <= THRESHOLD * seams.CHUNK

    def begin(self):
        return max(self.client.latest_action, 0), 0, None  # the observation's timestep, no delay, no prefix

    def finish(self, chunk: torch.Tensor, index: int, latency_s: float) -> None:
        from lerobot.async_inference.helpers import TimedAction

        timed = [TimedAction(timestamp=0.0, timestep=index + i, action=row) for i, row in enumerate(chunk)]
        self._aggregate_action_queues(self.client, timed, self.aggregate)
        self.queue = self.client.action_queue

    def get(self):
        if self.client.action_queue.empty():
            return None  # the client sends nothing
        timed = self.client.action_queue.get_nowait()
        self.client.latest_action = timed.get_timestep()
        return timed.get_action()


class SyncQueue:
    """``lerobot-rollout``'s ``sync`` engine with an action-chunking policy: the chunk's actions one
    per period from its first, the next chunk computed when they are spent (the robot waits)."""

    def __init__(self):
        self.rows: list[torch.Tensor] = []
        self.queue = self

    def qsize(self) -> int:
        return len(self.rows)

    def wants_inference(self) -> bool:
        return not self.rows

    def begin(self):
        return 0, 0, None

    def finish(self, chunk: torch.Tensor, index: int, latency_s: float) -> None:
        self.rows = list(chunk)

    def get(self):
        return self.rows.pop(0) if self.rows else None


QUICK_AGGREGATES = ("latest_only", "conservative")  # quick: two of the four


def engines(quick: bool = False) -> dict[str, object]:
    """{row name: a fresh queue}: ``sync`` and ``<server>/<aggregate function>``."""
    from lerobot.async_inference.configs import AGGREGATE_FUNCTIONS

    made = {"sync": SyncQueue}
    for server in SERVERS:
        for name in QUICK_AGGREGATES if quick else AGGREGATE_FUNCTIONS:
            made[f"{server}/{name}"] = lambda name=name, server=server: ClientQueue(name, server)
    return made


def summarise(engine_name: str, mode: str, runs: list[dict]) -> dict:
    """One table row of ``runs`` (:func:`seams.period_statistics` dicts with ``empty_queue_periods``)
    of one engine and mode: seams, periods without an action, worst tracking error, and per
    quantity the max and p90 of the per-period jumps at seams and inside chunks."""
    row = {"engine": engine_name, "mode": mode, "seeds": len(runs)}
    row["seams"] = sum(r["seams"] for r in runs)
    row["empty_queue_periods"] = sum(r["empty_queue_periods"] for r in runs)
    row["tracking_error_max_m"] = max(r["tracking_error_max_m"] for r in runs)
    for quantity, unit in seams.QUANTITIES:
        for where in ("seam", "inside"):
            values = np.concatenate([r[f"{quantity}_jumps_{where}"] for r in runs])
            row[f"{quantity}_jump_{where}_max_{unit}"] = float(values.max()) if len(values) else 0.0
            row[f"{quantity}_jump_{where}_p90_{unit}"] = (
                float(np.percentile(values, 90)) if len(values) else 0.0
            )
    return row


def print_table(rows: list[dict], what: str) -> None:
    print(
        f"tick-to-tick jump (linear part) of {what} ur_ff's reference at chunk changes (seam) and "
        "inside chunks, max / p90 over action periods: v m/s, a m/s^2; measured TCP v m/s"
    )
    print(
        f"{'mode':<18} {'engine':<26} {'seams':>5} {'v seam':>15} {'v inside':>15} {'a seam':>15}"
        f" {'a inside':>15} {'tcp v seam':>15} {'empty':>6} {'track mm':>8}"
    )
    for r in rows:
        cells = [
            f"{r[f'{q}_jump_{w}_max_{u}']:.4f}/{r[f'{q}_jump_{w}_p90_{u}']:.4f}"
            for q, u, w in (
                ("velocity", "mps", "seam"),
                ("velocity", "mps", "inside"),
                ("acceleration", "mps2", "seam"),
                ("acceleration", "mps2", "inside"),
                ("tcp_velocity", "mps", "seam"),
            )
        ]
        print(
            f"{r['mode']:<18} {r['engine']:<26} {r['seams']:>5} "
            + " ".join(f"{c:>15}" for c in cells)
            + f" {r['empty_queue_periods']:>6} {r['tracking_error_max_m'] * 1e3:>8.2f}"
        )


def seam_metrics(rows: list[dict]) -> dict[str, float]:
    """The JSON ``metrics``: every jump of every row, and each engine's worst seam jumps over the
    ``sync`` row's of its mode."""
    metrics = {
        f"{r['mode']}/{r['engine']}/{k}": v
        for r in rows
        for k, v in r.items()
        if k.endswith(("_mps", "_mps2"))
    }
    for mode in seams.MODES:
        sync = next((r for r in rows if r["mode"] == mode and r["engine"] == "sync"), None)
        for r in rows:
            if sync is not None and r["mode"] == mode and r["engine"] != "sync":
                for quantity, unit in (("velocity", "mps"), ("acceleration", "mps2")):
                    key = f"{quantity}_jump_seam_max_{unit}"
                    metrics[f"{mode}/{r['engine']}/{quantity}_jump_seam_ratio_over_sync"] = r[key] / max(
                        sync[key], 1e-12
                    )
    return metrics


def main(output: str, quick: bool = False) -> int:
    duration = 8.0 if quick else DURATION_S
    seeds = (0,) if quick else (0, 1)
    rows = []
    for mode in seams.MODES:
        for engine_name, make in engines(quick).items():
            runs = [seams.run_one(engine_name, mode, seed, duration, engine=make()) for seed in seeds]
            rows.append(summarise(engine_name, mode, runs))
    print_table(rows, "the lock-step simulated")
    metrics = seam_metrics(rows)
    settings = {
        "fps": seams.FPS,
        "control_hz": seams.CONTROL_HZ,
        "actions_per_chunk": seams.CHUNK,
        "chunk_size_threshold": THRESHOLD,
        "cold_s": seams.COLD_S,
        "latency_s": seams.LATENCY_S,
        "jitter_s": seams.JITTER_S,
        "chunk_error_m": seams.CHUNK_ERROR_M,
        "chunk_error_rad": seams.CHUNK_ERROR_RAD,
        "duration_s": duration,
        "seeds": list(seeds),
        "robot": "ur_ff, MuJoCo backend, lock-step, default gains and limits",
    }
    write_benchmark("async-seams", quick, settings, rows, metrics, output)
    return 0
