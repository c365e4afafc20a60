"""The stock ``RobotClient`` in this process, run the way ``robot_client``'s ``async_client`` runs it
(``start()``, the action receiver thread, ``control_loop``, ``stop()`` in a ``finally``), bounded:
for the benchmarks and tests, beside :mod:`lerobot_ff.async_inference.local_server`."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

FIRST_ACTION_TIMEOUT_S = 120.0  # s: the server loads the policy and infers once, cold


class ClientRun:
    """One run of the stock client: ``start()``, the receiver thread and ``control_loop`` in threads.

    ``prepare``: called with the client (its robot connected) before it starts."""

    def __init__(self, module, config, prepare: Callable | None = None):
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
        if prepare is not None:
            prepare(self.client)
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
