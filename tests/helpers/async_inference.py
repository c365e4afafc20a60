"""LeRobot's async inference in tests: the stock ``policy_server`` as a subprocess on 127.0.0.1 and
the stock ``RobotClient`` in this process, run the way ``robot_client``'s ``async_client`` runs it
(``start()``, the action receiver thread, ``control_loop``, ``stop()`` in a ``finally``), bounded."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

FIRST_ACTION_TIMEOUT_S = 120.0  # s: the server loads the policy and infers once, cold
SERVER_START_TIMEOUT_S = 300.0  # s: the server imports torch and LeRobot (minutes on a loaded 2-core box)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def robot_client_module(cwd: Path):
    """``lerobot.async_inference.robot_client``, imported with ``cwd`` as the working directory (its
    logger writes ``logs/`` there at import)."""
    with contextlib.chdir(cwd):
        import lerobot.async_inference.robot_client as module
    return module


class PolicyServer:
    """The stock ``python -m lerobot.async_inference.policy_server`` on 127.0.0.1 in a process of its
    own, without lerobot_ff on its path beyond what is installed (the server loads no plugins)."""

    def __init__(self, workdir: Path, fps: float, port: int | None = None):
        self.port = port or free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.log = workdir / f"policy_server_{self.port}.log"
        env = {**os.environ, "HF_HUB_OFFLINE": "1", "PYTHONPATH": ""}
        with open(self.log, "w") as log:
            self.process = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "lerobot.async_inference.policy_server",
                    "--host=127.0.0.1",
                    f"--port={self.port}",
                    f"--fps={int(fps)}",
                    "--inference_latency=0",
                    "--obs_queue_timeout=1",
                ],
                cwd=workdir,
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
            )

    def wait_ready(self, timeout_s: float = SERVER_START_TIMEOUT_S) -> None:
        """Block until the server answers ``Ready`` (the same handshake the client starts with)."""
        import grpc
        from lerobot.transport import services_pb2, services_pb2_grpc

        deadline = time.monotonic() + timeout_s
        with grpc.insecure_channel(self.address) as channel:
            stub = services_pb2_grpc.AsyncInferenceStub(channel)
            while True:
                assert self.process.poll() is None, f"policy server exited:\n{self.log.read_text()[-3000:]}"
                try:
                    stub.Ready(services_pb2.Empty(), timeout=5.0)
                    return
                except grpc.RpcError:
                    assert time.monotonic() < deadline, (
                        f"policy server not ready:\n{self.log.read_text()[-3000:]}"
                    )

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=30)


@contextlib.contextmanager
def policy_server(workdir: Path, fps: float) -> Iterator[PolicyServer]:
    server = PolicyServer(workdir, fps)
    try:
        server.wait_ready()
        yield server
    finally:
        server.kill()


class ClientRun:
    """One run of the stock client: ``start()``, the receiver thread and ``control_loop`` in threads."""

    def __init__(self, module, config):
        self.client = module.RobotClient(config)
        self.actions: list[dict] = []  # what the robot accepted, in order
        self.first_action = threading.Event()
        send = self.client.robot.send_action

        def recorded(action):
            accepted = send(action)
            self.actions.append(accepted)
            self.first_action.set()
            return accepted

        self.client.robot.send_action = recorded  # the robot object's, seen by the client: a record
        self.started = self.client.start()
        self.receiver = threading.Thread(target=self.client.receive_actions, daemon=True)
        self.loop = threading.Thread(target=self.client.control_loop, kwargs={"task": ""}, daemon=True)
        if self.started:
            self.receiver.start()
            self.loop.start()

    def run(self, seconds: float, first_action_timeout_s: float = FIRST_ACTION_TIMEOUT_S) -> bool:
        """Let the client run until it stops by itself or ``seconds`` s pass after the robot's first
        action (the server loads the policy and infers cold first: waited up to
        ``first_action_timeout_s``); returns whether it stopped by itself. Then stop it as
        ``async_client``'s ``finally`` does."""
        deadline = time.monotonic() + first_action_timeout_s
        while not self.first_action.is_set() and time.monotonic() < deadline:
            if self.client.shutdown_event.wait(0.05):
                break
        stopped_itself = self.client.shutdown_event.wait(seconds)
        self.client.shutdown_event.set()
        self.loop.join(timeout=30)
        self.client.stop()
        self.receiver.join(timeout=30)
        return stopped_itself
