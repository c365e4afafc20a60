"""A control loop in its own process, out of reach of the caller's GIL.

:class:`RealTimeRunner` in a thread of the caller's process shares the GIL with everything else the
process runs (a policy's inference, camera reads): a Python thread preempted while it holds the GIL
holds the control thread off too (``lerobot-ff bench control --load``). :class:`ControlProcess`
forks a child process that builds the driver, the :class:`ControlLoop` and its
:class:`RealTimeRunner` (the same classes, unchanged) and answers the caller's requests over a pipe;
:class:`LoopClient`, :class:`RunnerClient` and :class:`DriverClient` give the caller the methods it
used on the loop, the runner and the driver clock, each a round trip to the child.

Failure semantics are the runner's: a failure in the child's control thread stops the robot there
and is raised as :class:`ControlLoopError` (same message, the original as ``__cause__``) by the
next :meth:`RunnerClient.check`. An exception raised by a request in the child is raised in the
caller. A child that died (killed, crashed) is reported as :class:`ControlLoopError` by the next
request; nothing in this process can then stop the robot (the robot's own watchdog must). A child
whose caller died (the pipe closes) or that is terminated (SIGTERM: multiprocessing ends daemonic
children so when the caller exits without closing it) closes what it hosts and exits.

Why fork: the child starts as a copy of the caller, so whatever builds the loop (a robot's own
methods, a test's fake SDK patched into its modules) runs there as it would here, in milliseconds
instead of the seconds a fresh interpreter takes to import numpy and the project. The child touches
only what it builds after the fork (driver, loop, runner), never the caller's threads' objects;
the locks of Python's logging and import machinery are reset by the interpreter at fork.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import pickle
import signal
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

from lerobot_ff.control.loop import ControlLoopError, LoopSnapshot
from lerobot_ff.trajectory.reference import Accepted

logger = logging.getLogger(__name__)

POLL_S = 0.05  # s between checks that the child is alive while a request waits for its answer
REQUEST_TIMEOUT_S = 30.0  # s a request may take (an episode's log is saved within one)
START_TIMEOUT_S = 60.0  # s the child may take to build what it hosts (connect a robot, estimate a bias)
JOIN_TIMEOUT_S = 5.0  # s to wait for the child to exit after it closed what it hosts


@dataclass
class Hosted:
    """What the child process hosts: the objects requests may address by name (at least ``loop``,
    ``runner`` and ``driver``) and ``close``, called once at the end (shutdown or caller gone)."""

    targets: dict[str, object]
    close: Callable[[], None] = field(default=lambda: None)


class ControlProcess:
    """Fork a child that runs ``build()`` (returns :class:`Hosted`, its runner started) and serves
    requests ``(target, method, args)`` on the objects it hosts until :meth:`close`.

    Args:
        build: called in the child after the fork; its exception is raised here by the constructor.
        name: the child process's name.
        start_timeout_s: how long ``build`` may take, s.
        serve_priority: SCHED_FIFO priority (1..99) of the child's thread that answers requests;
            None: normal scheduling. It holds the child's GIL while it answers: at normal priority,
            a busy machine can preempt it there and hold the control thread off (give it one below
            the control thread's). Refused by the OS: a warning, normal scheduling.
    """

    def __init__(
        self,
        build: Callable[[], Hosted],
        name: str = "lerobot-ff-control",
        start_timeout_s: float = START_TIMEOUT_S,
        serve_priority: int | None = None,
    ):
        context = multiprocessing.get_context("fork")
        self._conn, child_conn = context.Pipe(duplex=True)
        self._lock = threading.Lock()  # one request at a time on the pipe
        self._closed = False
        self.process = context.Process(
            target=_serve, args=(build, child_conn, self._conn, serve_priority), name=name, daemon=True
        )
        with warnings.catch_warnings():
            # Python 3.12 warns that fork() in a process with threads may deadlock the child: ours
            # touches no lock another thread may hold (module docstring, "Why fork").
            warnings.filterwarnings(
                "ignore", message=r".*use of fork\(\) may lead to deadlocks", category=DeprecationWarning
            )
            self.process.start()
        child_conn.close()
        try:
            self._answer(start_timeout_s)  # "ready", or build's exception
        except BaseException:
            self._conn.close()
            self.process.join(JOIN_TIMEOUT_S)
            if self.process.is_alive():
                self.process.kill()
                self.process.join(JOIN_TIMEOUT_S)
            raise

    @property
    def pid(self) -> int | None:
        return self.process.pid

    @property
    def alive(self) -> bool:
        """The child runs and has not been closed."""
        return not self._closed and self.process.exitcode is None

    def call(self, target: str, method: str, *args, timeout_s: float = REQUEST_TIMEOUT_S):
        """``hosted.targets[target].<method>(*args)`` in the child; its result, or its exception raised here.
        ControlLoopError if the child is gone or does not answer within ``timeout_s`` s."""
        with self._lock:
            if not self.alive:
                raise self._gone()
            try:
                self._conn.send((target, method, args))
            except OSError as exc:
                raise self._gone() from exc
            return self._answer(timeout_s)

    def attribute(self, target: str, name: str):
        """``hosted.targets[target].<name>`` (an attribute, not called) from the child."""
        return self.call(target, "__getattribute__", name)

    def close(self) -> None:
        """Close what the child hosts (``Hosted.close``), let it exit and join it. Idempotent; a child
        that died is only joined (an error is logged)."""
        if self._closed:
            return
        try:
            self.call("", "close")
        except ControlLoopError as exc:
            logger.error("%s", exc)
        finally:
            self._closed = True
            self._conn.close()
            self.process.join(JOIN_TIMEOUT_S)
            if self.process.is_alive():
                logger.error("the control process (pid %s) did not exit: killed", self.pid)
                self.process.kill()
                self.process.join(JOIN_TIMEOUT_S)

    def _answer(self, timeout_s: float):
        deadline = time.monotonic() + timeout_s
        try:
            while not self._conn.poll(POLL_S):
                if self.process.exitcode is not None:
                    raise self._gone()
                if time.monotonic() > deadline:
                    raise ControlLoopError(
                        f"the control process (pid {self.pid}) did not answer within {timeout_s:.0f} s"
                    )
            status, value, cause = self._conn.recv()
        except (EOFError, OSError) as exc:
            raise self._gone() from exc
        if status == "raise":
            raise value from cause
        return value

    def _gone(self) -> ControlLoopError:
        if self._closed:
            return ControlLoopError("the control process was closed")
        self.process.join(POLL_S)  # the pipe may close a moment before the exit status is known
        code = self.process.exitcode
        if code is None:
            how = "stopped answering"
        elif code < 0:
            how = f"died: killed by {signal.Signals(-code).name}"
        else:
            how = f"died: exit code {code}"
        return ControlLoopError(
            f"the control loop stopped: its process (pid {self.pid}) {how}; nothing in this process "
            "could stop the robot"
        )


def _serve(build: Callable[[], Hosted], conn, callers_end, priority: int | None) -> None:
    """The child: build, answer "ready" (or build's exception), then serve requests (at SCHED_FIFO
    ``priority`` if given) until "close" or until the caller's end of the pipe closes."""
    callers_end.close()  # the fork copied it: kept open here, the caller's death would never close the pipe
    # Ctrl-C reaches every process of the terminal's group: the caller decides when to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # SIGTERM (multiprocessing terminates daemonic children when the caller exits without closing
    # this one) ends the serving loop below, so what the child hosts is closed (the robot stopped).
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    try:
        hosted = build()
    except BaseException as exc:  # noqa: BLE001 - the caller raises it
        _reply(conn, "raise", exc, exc.__cause__)
        return
    if priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # this thread
        except (OSError, AttributeError) as exc:
            logger.warning(
                "the control process answers with normal scheduling (SCHED_FIFO %s refused: %s)",
                priority,
                exc,
            )
    _reply(conn, "ok", None)
    try:
        while True:
            try:
                target, method, args = conn.recv()
            except (EOFError, OSError):
                logger.error("the process that started the control process is gone: closing")
                return
            if method == "close" and not target:
                hosted.close()
                hosted.close = lambda: None
                _reply(conn, "ok", None)
                return
            try:
                value = getattr(hosted.targets[target], method)(*args)
            except BaseException as exc:  # noqa: BLE001 - raised in the caller
                _reply(conn, "raise", exc, exc.__cause__)
            else:
                _reply(conn, "ok", value)
    finally:
        hosted.close()
        conn.close()


def _exit_on_sigterm(signum, frame) -> None:
    raise SystemExit(f"signal {signal.Signals(signum).name}")


def _reply(conn, status: str, value, cause: BaseException | None = None) -> None:
    """Send ``(status, value, cause)``; an exception that does not pickle goes as a RuntimeError with its text."""
    try:
        payload = pickle.dumps((status, value, cause))
    except Exception:  # noqa: BLE001
        if status == "ok":
            raise
        payload = pickle.dumps((status, RuntimeError(f"{type(value).__name__}: {value}"), None))
    try:
        conn.send_bytes(payload)
    except OSError:
        pass  # the caller is gone; the next recv ends the loop


class LoopClient:
    """The caller's side of the child's :class:`ControlLoop`: the methods a robot uses between ticks."""

    def __init__(self, process: ControlProcess):
        self._process = process
        self.dt = float(process.attribute("loop", "dt"))  # s, control period

    def _call(self, method: str, *args):
        return self._process.call("loop", method, *args)

    def snapshot(self) -> LoopSnapshot:
        return self._call("snapshot")

    def offer_reference(self, t: float, pose) -> Accepted:
        return self._call("offer_reference", t, pose)

    def update_reference(self, t: float, pose) -> None:
        self._call("update_reference", t, pose)

    def reset_reference(self, t: float, pose=None) -> None:
        self._call("reset_reference", t, pose)

    def set_gripper(self, position: float) -> None:
        self._call("set_gripper", position)

    def reference_rest_time(self) -> float:
        return self._call("reference_rest_time")


class RunnerClient:
    """The caller's side of the child's :class:`RealTimeRunner`."""

    def __init__(self, process: ControlProcess):
        self._process = process

    @property
    def running(self) -> bool:
        """The control thread runs (False once the child is gone)."""
        try:
            return self._process.alive and bool(self._process.attribute("runner", "running"))
        except ControlLoopError:
            if self._process.alive:
                raise
            return False  # it died meanwhile

    def check(self) -> None:
        """ControlLoopError if the control thread failed (its message) or the child is gone."""
        self._process.call("runner", "check")

    def stop(self, timeout_s: float = 2.0) -> None:
        if self._process.alive:
            self._process.call("runner", "stop", timeout_s)

    def stats(self) -> dict[str, float]:
        return self._process.call("runner", "stats")

    @property
    def realtime_scheduling(self) -> bool:
        return bool(self._process.attribute("runner", "realtime_scheduling"))


class DriverClient:
    """The caller's side of the child's driver: its clock (s), and named driver calls.

    ``clock``: the driver's clock when it is one both processes read alike (``time.monotonic``:
    CLOCK_MONOTONIC is the system's), read here without a round trip; None asks the child.
    """

    def __init__(self, process: ControlProcess, clock: Callable[[], float] | None = None):
        self._process = process
        self._clock = clock

    def now(self) -> float:
        if self._clock is not None:
            return self._clock()
        return self._process.call("driver", "now")

    def call(self, method: str, *args):
        return self._process.call("driver", method, *args)
