"""``lerobot-ff bench async``: what LeRobot's async ``robot_client`` costs the 500 Hz control loop of
its process, and the observation-to-action latency of the hop to a ``policy_server``.

The server is the stock ``python -m lerobot.async_inference.policy_server`` on 127.0.0.1 in a process
of its own (standing in for the GPU machine), serving a small ACT with random weights (the control
load's ACT, :func:`lerobot_ff.benchmarks.control_load.make_act`, quick sizes, one 64 x 48 camera).
The client is the stock ``RobotClient`` in the benchmark's process with all its threads (the action
receiver, ``control_loop``), driving a lock-step MuJoCo ``ur_ff`` (its observations: the camera
rendered, pickled and sent; its actions step the simulation). Beside it, the 500 Hz loop of ``bench
control`` (:func:`lerobot_ff.benchmarks.control.real_time`, the spline reference on the plant
driver) runs in a thread of the same process, or with ``control_process`` in its own process (what
``ur_ff``'s ``control_process=true`` runs); each is measured without the client in the same run.

Latency: from the client sending a must-go observation (its queue empty) to the chunk inferred from
it entering its queue, wall clock; the server infers only such observations for ``ur_ff``
(:mod:`lerobot_ff.benchmarks.async_seams`).
"""

from __future__ import annotations

import contextlib
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from lerobot_ff.async_inference.local_server import LocalPolicyServer
from lerobot_ff.benchmarks.control import PRIORITY, real_time
from lerobot_ff.benchmarks.report import write_benchmark

FPS = 15  # Hz: the client's actions and the robot's action_fps
CAMERA = {"front": (64, 48)}  # px
CHUNK = 10  # actions per chunk (quick ACT)


def save_checkpoint(folder: Path) -> Path:
    """The control load's quick ACT for ur_ff's state and one camera, saved with its processors."""
    import torch
    from lerobot.policies.act.processor_act import make_act_pre_post_processors

    from lerobot_ff.benchmarks.control_load import act_stats, make_act
    from lerobot_ff.sim.driver import MujocoDriver

    policy, _ = make_act(next(iter(CAMERA.values())), quick=True, cameras=tuple(CAMERA))
    driver = MujocoDriver(camera_size=None, seed=0)
    driver.connect()
    try:
        start = driver.read_state().tcp_pose
    finally:
        driver.disconnect()
    home = torch.as_tensor(np.r_[start, 0.0], dtype=torch.float32)  # m, rad; gripper open
    stats = act_stats(policy.config)
    for key in ("observation.state", "action"):  # actions within millimetres of the start pose
        stats[key] = {"mean": home, "std": torch.full_like(home, 0.005)}
    policy.save_pretrained(folder)
    for processor in make_act_pre_post_processors(policy.config, dataset_stats=stats):
        processor.save_pretrained(folder)
    return folder


@contextlib.contextmanager
def policy_server(workdir: Path):
    """The stock server on 127.0.0.1:<free port>, ready; yields its address."""
    server = LocalPolicyServer(workdir, FPS)
    try:
        server.wait_ready()
        yield server.address
    finally:
        server.kill()


class ClientLoad:
    """The stock ``RobotClient`` and its threads in this process (``start`` / ``frame`` / ``stop``, the
    load interface of :func:`real_time`); records must-go observation-to-chunk latencies."""

    def __init__(self, address: str, checkpoint: Path, workdir: Path):
        from lerobot.async_inference.configs import RobotClientConfig

        from lerobot_ff.async_inference import robot_client_module

        RobotClient = robot_client_module(workdir).RobotClient  # noqa: N806  (a class)

        from lerobot_ff.robots.ur_ff import UrFfConfig

        robot = UrFfConfig(backend="mujoco", sim_seed=0, action_fps=FPS, sim_cameras=CAMERA, id="async_bench")
        config = RobotClientConfig(
            policy_type="act",
            pretrained_name_or_path=str(checkpoint),
            robot=robot,
            actions_per_chunk=CHUNK,
            server_address=address,
            fps=FPS,
            aggregate_fn_name="average",
        )
        self.client = client = RobotClient(config)
        self.sent: dict[int, float] = {}  # must-go observation timestep -> perf_counter s
        self.latencies_s: list[float] = []
        send, aggregate = client.send_observation, client._aggregate_action_queues

        def send_observation(obs):
            if obs.must_go:
                self.sent[obs.get_timestep()] = time.perf_counter()
            return send(obs)

        def aggregate_action_queues(actions, aggregate_fn=None):
            sent = self.sent.pop(actions[0].get_timestep(), None) if actions else None
            if sent is not None:
                self.latencies_s.append(time.perf_counter() - sent)
            return aggregate(actions, aggregate_fn)

        client.send_observation = send_observation  # instance attributes: timestamps, then the stock methods
        client._aggregate_action_queues = aggregate_action_queues
        if not client.start():
            client.stop()
            raise RuntimeError(f"robot_client could not start against {address}")
        self._threads = [
            threading.Thread(target=client.receive_actions, daemon=True),
            threading.Thread(target=client.control_loop, kwargs={"task": ""}, daemon=True),
        ]
        self.cold_latency_s: float | None = None

    def warm_up(self, timeout_s: float = 300.0) -> None:
        """Run until the first chunk arrived (the server loads the policy and infers cold)."""
        for thread in self._threads:
            thread.start()
        deadline = time.monotonic() + timeout_s
        while not self.latencies_s:
            if time.monotonic() > deadline or not self.client.running:
                raise RuntimeError("no action chunk from the policy server")
            time.sleep(0.05)
        self.cold_latency_s = self.latencies_s.pop(0)

    def start(self) -> None:
        self.latencies_s.clear()

    def frame(self) -> None:
        """Nothing in the benchmark's main thread: the client has its own threads."""

    def stop(self) -> dict:
        return {"chunks": len(self.latencies_s)}

    def close(self) -> None:
        self.client.shutdown_event.set()
        self._threads[1].join(timeout=30)
        self.client.stop()
        self._threads[0].join(timeout=30)


def loop_metrics(stats: dict) -> dict:
    return {
        "period_error_median_ms": stats["period_error_median_ms"],
        "period_error_p99_ms": stats["period_error_p99_ms"],
        "period_error_max_ms": stats["period_error_max_ms"],
        "longest_command_gap_ms": stats["longest_command_gap_ms"],
        "sched_fifo": stats["sched_fifo"],
    }


def main(output: str, quick: bool = False) -> int:
    duration = 1.0 if quick else 20.0  # s per run (quick: the report's structure, not its numbers)
    rows, latencies = [], []
    with tempfile.TemporaryDirectory(prefix="lerobot_ff_bench_async_") as tmp:
        workdir = Path(tmp)
        checkpoint = save_checkpoint(workdir / "act")
        with policy_server(workdir) as address:
            load = ClientLoad(address, checkpoint, workdir)
            try:
                load.warm_up()
                for control_process in (False, True):
                    where = "control_process" if control_process else "thread"
                    alone = real_time(duration, PRIORITY, None, control_process)
                    beside = real_time(duration, PRIORITY, load, control_process)
                    latencies += load.latencies_s
                    for client, stats in (("without", alone), ("with", beside)):
                        rows.append({"loop": where, "client": client, **loop_metrics(stats)})
            finally:
                load.close()
    print(f"500 Hz loop beside LeRobot's robot_client in its process ({duration:g} s each, same run)")
    print(
        f"{'loop':<16} {'client':<8} {'err med ms':>10} {'err p99 ms':>10} {'err max ms':>10} {'gap ms':>8}"
    )
    for r in rows:
        print(
            f"{r['loop']:<16} {r['client']:<8} {r['period_error_median_ms']:>10.3f} {r['period_error_p99_ms']:>10.3f}"
            f" {r['period_error_max_ms']:>10.3f} {r['longest_command_gap_ms']:>8.2f}"
        )
    latency_ms = np.array(latencies) * 1e3
    print(
        f"observation -> action chunk (must-go, {len(latency_ms)} chunks): median {np.median(latency_ms):.1f} ms,"
        f" p90 {np.percentile(latency_ms, 90):.1f} ms, max {latency_ms.max():.1f} ms;"
        f" the first (cold) {load.cold_latency_s * 1e3:.0f} ms"
    )
    metrics = {
        "latency_median_ms": float(np.median(latency_ms)),
        "latency_p90_ms": float(np.percentile(latency_ms, 90)),
        "latency_max_ms": float(latency_ms.max()),
        "latency_cold_ms": load.cold_latency_s * 1e3,
    }
    for where in ("thread", "control_process"):
        alone, beside = (
            next(r for r in rows if r["loop"] == where and r["client"] == c) for c in ("without", "with")
        )
        for key in (
            "period_error_median_ms",
            "period_error_p99_ms",
            "period_error_max_ms",
            "longest_command_gap_ms",
        ):
            metrics[f"{where}/with_client/{key}"] = beside[key]
            metrics[f"{where}/without_client/{key}"] = alone[key]
            metrics[f"{where}/{key}_ratio_with_over_without"] = beside[key] / max(alone[key], 1e-9)
    settings = {"fps": FPS, "camera": CAMERA, "actions_per_chunk": CHUNK, "duration_s": duration}
    write_benchmark("async", quick, settings, rows, metrics, output)
    return 0
