"""The stock ``python -m lerobot.async_inference.policy_server`` on 127.0.0.1 in a process of its
own, for the benchmarks and tests: a free port, its output in a log file, ready once it answers the
client's ``Ready`` handshake. The process imports LeRobot alone (``PYTHONPATH`` cleared: the server
loads no plugins, as on a GPU machine without lerobot-ff)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

START_TIMEOUT_S = 600.0  # s: the server imports torch and LeRobot (minutes on a loaded 2-core machine)


class PolicyServerError(RuntimeError):
    """The local policy server exited or did not become ready."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class LocalPolicyServer:
    """The stock server at ``fps`` Hz, its output in ``workdir/policy_server_<port>.log``."""

    def __init__(self, workdir: Path, fps: float):
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.log = Path(workdir) / f"policy_server_{self.port}.log"
        command = [sys.executable, "-m", "lerobot.async_inference.policy_server", "--host=127.0.0.1"]
        command += [
            f"--port={self.port}",
            f"--fps={int(fps)}",
            "--inference_latency=0",
            "--obs_queue_timeout=1",
        ]
        with open(self.log, "w") as log:
            self.process = subprocess.Popen(
                command,
                cwd=workdir,
                env={**os.environ, "HF_HUB_OFFLINE": "1", "PYTHONPATH": ""},
                stdout=log,
                stderr=subprocess.STDOUT,
            )

    def wait_ready(self, timeout_s: float = START_TIMEOUT_S) -> None:
        """Block until the server answers ``Ready``; :class:`PolicyServerError` with its log's end if
        it exits or ``timeout_s`` passes."""
        import grpc
        from lerobot.transport import services_pb2, services_pb2_grpc

        deadline = time.monotonic() + timeout_s
        with grpc.insecure_channel(self.address) as channel:
            stub = services_pb2_grpc.AsyncInferenceStub(channel)
            while True:
                if self.process.poll() is not None or time.monotonic() > deadline:
                    state = "exited" if self.process.poll() is not None else "not ready"
                    raise PolicyServerError(f"policy server {state}:\n{self.log.read_text()[-3000:]}")
                try:
                    stub.Ready(services_pb2.Empty(), timeout=5.0)
                    return
                except grpc.RpcError:
                    continue

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
        self.process.wait(timeout=30)
