"""``lerobot-ff bench async-seams-grpc``: :mod:`lerobot_ff.benchmarks.async_seams`' measurement through
the real transport. The stock ``policy_server`` on 127.0.0.1 (a process of its own, no lerobot_ff
loaded there) serves an ACT to the stock ``RobotClient`` in this process (its action receiver and
``control_loop`` threads, gRPC over localhost), which drives ``ur_ff`` on MuJoCo in real time, for
each of the client's aggregate functions, in ``finite_difference`` and ``spline`` mode; beside it
the same checkpoint through the stock ``lerobot-rollout`` (its ``rollout`` entry point in this
process, ``--inference.type=sync``, the base strategy), on the same robot.

What is measured is the control telemetry the robot saves (``telemetry_dir``): the robot's
``send_action`` is recorded (its driver time, and the chunk the action came from), the first
action opens the log's episode at its time, and :func:`seams.period_statistics` cuts the log into
action periods (one per action; a wait of more than 1.5 periods without one, while the client's
queue is empty or the policy infers, into empty periods of ``1 / fps``) and measures what ``bench
async-seams`` measures. The chunk of an action: the client's, the chunks merged into its queue so
far (counted at ``_aggregate_action_queues``); ``lerobot-rollout``'s sync engine, the policy's
``select_action`` pops ``n_action_steps`` actions per chunk, so action ``k``'s is
``k // n_action_steps``.

The policy: by default the quick ACT of ``bench async`` (:func:`async_hop.save_checkpoint`, random
weights, actions within millimetres of the start pose, chunks of 10); ``--checkpoint`` takes
another ACT for ``ur_ff`` (its cameras simulated at the sizes its config names). Random weights
make chunks that disagree everywhere, inside a chunk too, unlike ``bench async-seams``' stand-in
policy (a smooth motion, chunks off by millimetres): compare the seam-over-inside ratios and the
modes and engines, not the absolute jumps.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

from lerobot_ff.async_inference import robot_client_module
from lerobot_ff.async_inference.local_client import ClientRun
from lerobot_ff.async_inference.local_server import LocalPolicyServer
from lerobot_ff.benchmarks import async_seams, seams
from lerobot_ff.benchmarks.async_hop import save_checkpoint
from lerobot_ff.benchmarks.report import write_benchmark
from lerobot_ff.contracts import telemetry_file_name
from lerobot_ff.robots.ur_ff import UrFf, UrFfConfig

FPS = 15  # Hz: the client's and the rollout's actions, the robot's action_fps
RUN_S = 8.0  # s of robot time per run after its first action (quick: QUICK_RUN_S)
QUICK_RUN_S = 3.0
ROLLOUT_COLD_S = 2.0  # s: lerobot-rollout's duration counts from before its first (cold) inference
CHECKPOINT_SEED = 0  # the random weights of the default ACT (its jumps depend on them)
GAP_PERIODS = 1.5  # a wait longer than this many periods between two actions holds empty periods
IMAGE_PREFIX = "observation.images."


class SentActions:
    """While entered, every ``UrFf.send_action`` of this process is recorded: the driver time (s)
    before it and :attr:`chunks` (set by the caller: the chunks merged so far). The first one opens
    the robot's telemetry episode 0 at its time, so the log's ``t`` is s since the first action."""

    def __init__(self):
        self.times: list[float] = []
        self.chunk_of: list[int] = []
        self.chunks = 0

    def __enter__(self) -> SentActions:
        stock = self._stock = UrFf.send_action
        recorder = self

        def send_action(robot, action):
            t = robot.now()
            if not recorder.times:
                robot.start_episode(0, t0=t)
            accepted = stock(robot, action)
            recorder.times.append(t)
            recorder.chunk_of.append(recorder.chunks)
            return accepted

        UrFf.send_action = send_action
        return self

    def __exit__(self, *exc) -> None:
        UrFf.send_action = self._stock

    def count_chunks(self, client) -> None:
        """Count the chunks entering ``client``'s queue (a ``ClientRun`` ``prepare``)."""
        aggregate = client._aggregate_action_queues

        def counted(actions, aggregate_fn=None):
            result = aggregate(actions, aggregate_fn)
            self.chunks += 1
            return result

        client._aggregate_action_queues = counted  # an instance attribute: the stock method beneath


def action_periods(times: np.ndarray, chunk_of: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray, int]:
    """(period starts s, chunk per period, empty periods) from the times of the sent actions (s since
    the first) and their chunks: a period per action, and a wait longer than :data:`GAP_PERIODS`
    periods filled with empty periods (chunk -1) of ``1 / fps`` from the action before it."""
    period = 1.0 / fps
    starts, chunks = [], []
    for i, t in enumerate(times):
        starts.append(t)
        chunks.append(chunk_of[i])
        end = times[i + 1] if i + 1 < len(times) else t + period
        if end - t > GAP_PERIODS * period:
            empty = np.arange(t + period, end - 0.5 * period, period)
            starts += list(empty)
            chunks += [-1] * len(empty)
    return np.array(starts), np.array(chunks), int(np.sum(np.array(chunks) == -1))


def measured(telemetry_dir: Path, recorder: SentActions, fps: float, seconds: float) -> dict:
    """:func:`seams.period_statistics` of the saved episode's log, cut at the recorded actions of the
    first ``seconds`` s from the first one."""
    with np.load(Path(telemetry_dir) / telemetry_file_name(0)) as log:
        rows = {key: log[key] for key in log.files}
    times = np.array(recorder.times) - recorder.times[0]
    kept = times < seconds
    starts, chunk_of, empty = action_periods(times[kept], np.array(recorder.chunk_of)[kept], fps)
    end = starts[-1] + 1.0 / fps  # the last action's period: the disconnect's rest is not measured
    rows = {key: values[rows["t"] < end] for key, values in rows.items() if len(values) == len(rows["t"])}
    stats = seams.period_statistics(rows, starts, chunk_of, fps)
    return {**stats, "empty_queue_periods": empty, "actions": int(kept.sum()), "chunks": int(chunk_of.max())}


def checkpoint_cameras(checkpoint: Path) -> dict[str, tuple[int, int]]:
    """{camera: (width, height) px} of the image inputs in the checkpoint's ``config.json``."""
    features = json.loads((Path(checkpoint) / "config.json").read_text())["input_features"]
    return {
        key.removeprefix(IMAGE_PREFIX): (feature["shape"][2], feature["shape"][1])
        for key, feature in features.items()
        if key.startswith(IMAGE_PREFIX)
    }


def robot_config(checkpoint: Path, mode: str, telemetry_dir: Path) -> UrFfConfig:
    return UrFfConfig(
        backend="mujoco",
        sim_realtime=True,
        sim_seed=0,
        reference_mode=mode,
        action_fps=FPS,
        sim_cameras=checkpoint_cameras(checkpoint),
        telemetry_dir=str(telemetry_dir),
    )


def client_run(
    address: str, checkpoint: Path, mode: str, aggregate: str, seconds: float, workdir: Path, module=None
) -> dict:
    """The stock client against the server at ``address`` for ``seconds`` s after its first action;
    the measurement of its telemetry."""
    from lerobot.async_inference.configs import RobotClientConfig

    telemetry = Path(tempfile.mkdtemp(prefix=f"client_{mode}_{aggregate}_", dir=workdir))
    config = RobotClientConfig(
        policy_type="act",
        pretrained_name_or_path=str(checkpoint),
        robot=robot_config(checkpoint, mode, telemetry),
        actions_per_chunk=json.loads((Path(checkpoint) / "config.json").read_text())["chunk_size"],
        server_address=address,
        fps=FPS,
        aggregate_fn_name=aggregate,
    )
    module = module or robot_client_module(workdir)
    with SentActions() as recorder:
        run = ClientRun(module, config, prepare=recorder.count_chunks)
        if not run.started or run.run(seconds):
            raise RuntimeError(f"robot_client did not run against {address} ({mode}, {aggregate})")
    return measured(telemetry, recorder, FPS, seconds)


@contextlib.contextmanager
def _as_command(args: list[str]):
    """``sys.argv`` as ``lerobot-rollout args`` has it; the signal handlers its ``rollout`` installs
    (Ctrl-C sets its shutdown event) put back afterwards."""
    saved, sys.argv = sys.argv, ["lerobot-rollout", *args]
    handlers = {number: signal.getsignal(number) for number in signal.valid_signals()}
    try:
        yield
    finally:
        sys.argv = saved
        for number, handler in handlers.items():
            if handler is not None and signal.getsignal(number) is not handler:
                signal.signal(number, handler)


def rollout_run(checkpoint: Path, mode: str, seconds: float, workdir: Path) -> dict:
    """The stock ``lerobot-rollout`` (``rollout``, what its console script runs after registering the
    plugins, which ``import lerobot_ff`` has done) with the sync engine for ``seconds`` s; the
    measurement of its telemetry."""
    from lerobot.scripts.lerobot_rollout import rollout

    telemetry = Path(tempfile.mkdtemp(prefix=f"rollout_{mode}_", dir=workdir))
    steps = json.loads((Path(checkpoint) / "config.json").read_text())["n_action_steps"]
    cameras = ", ".join(f"{name}: [{w}, {h}]" for name, (w, h) in checkpoint_cameras(checkpoint).items())
    args = [
        "--strategy.type=base",
        "--inference.type=sync",
        f"--policy.path={checkpoint}",
        "--robot.type=ur_ff",
        "--robot.backend=mujoco",
        "--robot.sim_realtime=true",
        "--robot.sim_seed=0",
        f"--robot.reference_mode={mode}",
        f"--robot.action_fps={FPS}",
        f"--robot.sim_cameras={{{cameras}}}",
        f"--robot.telemetry_dir={telemetry}",
        f"--fps={FPS}",
        f"--duration={seconds + ROLLOUT_COLD_S}",
        "--device=cpu",
        "--return_to_initial_position=false",
        "--play_sounds=false",
    ]
    with contextlib.chdir(workdir), _as_command(args), SentActions() as recorder:
        rollout()
    recorder.chunk_of = [k // steps + 1 for k in range(len(recorder.times))]
    return measured(telemetry, recorder, FPS, seconds)


def measure(
    address: str, checkpoint: Path, seconds: float, workdir: Path, aggregates, modes=seams.MODES
) -> list[dict]:
    """One run per mode of ``sync`` (lerobot-rollout) and of each aggregate function (the stock
    client behind the server at ``address``): the rows of the table (:func:`async_seams.summarise`)."""
    module = robot_client_module(workdir)
    rows = []
    for mode in modes:
        runs = {"sync": rollout_run(checkpoint, mode, seconds, workdir)}
        for aggregate in aggregates:
            runs[f"stock/{aggregate}"] = client_run(
                address, checkpoint, mode, aggregate, seconds, workdir, module
            )
        for engine, run in runs.items():
            row = async_seams.summarise(engine, mode, [run])
            rows.append({**row, "actions": run["actions"], "chunks": run["chunks"]})
    return rows


def main(output: str, quick: bool = False, checkpoint: str | None = None) -> int:
    from lerobot.async_inference.configs import AGGREGATE_FUNCTIONS

    seconds = QUICK_RUN_S if quick else RUN_S
    load_at_start = list(os.getloadavg())  # the real-time runs share the machine (JSON machine: at the end)
    aggregates = async_seams.QUICK_AGGREGATES if quick else tuple(AGGREGATE_FUNCTIONS)
    with tempfile.TemporaryDirectory(prefix="lerobot_ff_bench_async_grpc_") as tmp:
        workdir = Path(tmp)
        if checkpoint is None:
            torch.manual_seed(CHECKPOINT_SEED)
        model = Path(checkpoint) if checkpoint else save_checkpoint(workdir / "act")
        server = LocalPolicyServer(workdir, FPS)
        try:
            server.wait_ready()
            rows = measure(server.address, model, seconds, workdir, aggregates)
            inferences = [
                line.endswith("(must_go: True)")
                for line in server.log.read_text().splitlines()
                if "Running inference for observation" in line
            ]
        finally:
            server.kill()
    async_seams.print_table(
        rows, "the real-time simulated (stock policy_server + robot_client, lerobot-rollout)"
    )
    print(f"the server inferred {len(inferences)} observations, {sum(inferences)} of them must-go")
    metrics = async_seams.seam_metrics(rows)
    metrics["server_inferences"] = len(inferences)
    metrics["server_must_go_inferences"] = sum(inferences)
    settings = {
        "fps": FPS,
        "control_hz": UrFfConfig().control_rate_hz,
        "run_s": seconds,
        "startup_s": seams.STARTUP_S,
        "seam_periods": seams.SEAM_PERIODS,
        "checkpoint": str(checkpoint)
        if checkpoint
        else f"bench async's quick ACT, random weights, seed {CHECKPOINT_SEED}",
        "load_average_start": load_at_start,
        "robot": "ur_ff, MuJoCo backend, real time, default gains and limits",
    }
    write_benchmark("async-seams-grpc", quick, settings, rows, metrics, output)
    return 0
