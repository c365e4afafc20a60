"""A process that ends with a ``ur_ff`` still connected disconnects it first.

A caller that raises, a Ctrl-C, or LeRobot's async ``robot_client`` giving up on its server
(``Failed to connect to policy server``: it returns without ``disconnect()``) would otherwise leave
the interpreter to tear down a running robot: the control thread (a daemon) steps the driver while
modules are being cleared, the simulation's camera renderers (``sim/cameras.py``, one GL context
per worker thread of a ``ThreadPoolExecutor``) lose their threads to ``concurrent.futures``' exit
hook with their contexts still open, a UR keeps its last command until the RTDE watchdog trips, and
the telemetry is lost (four runs of the stock client against no server, without this module: exit
status 0, no telemetry file; the issue saw a segmentation fault, exit status 139, in one of two).

:func:`stop_at_exit` (called by ``connect()``) keeps a weak reference to the robot; at interpreter
shutdown every robot still connected is disconnected as ``disconnect()`` does it (the reference
comes to rest, the control loop stops, the open episode is saved, the driver stops the robot: on a
UR ``speedStop`` and the script ends; the renderers are released on their threads). It runs from
``threading``'s exit hooks, which run before ``concurrent.futures`` joins its workers (hooks run in
reverse order of registration, and this one registers after ``concurrent.futures`` is imported)
and before the interpreter clears modules; ``atexit`` would run after the renderer threads are gone.
A process killed by a signal (SIGKILL, or SIGTERM without a handler) runs no hook: on a UR the
controller's watchdog stops the robot then.

A forked child forgets the robots (``os.register_at_fork``): it holds copies of them, not their
connections. Without that, a child of LeRobot's dataset writer (a fork-context process pool in
``save_episode``) "disconnected" the parent's simulated robot at its own exit and hung there.
"""

from __future__ import annotations

import atexit
import logging
import os
import threading
import weakref

logger = logging.getLogger(__name__)

_connected: weakref.WeakSet = weakref.WeakSet()
_lock = threading.Lock()
_registered = False


def _forget_in_child() -> None:
    """A forked child's copies of the robots are not its to disconnect (nor is the parent's lock)."""
    global _connected, _lock
    _connected = weakref.WeakSet()
    _lock = threading.Lock()


os.register_at_fork(after_in_child=_forget_in_child)


def stop_at_exit(robot) -> None:
    """Disconnect ``robot`` at interpreter shutdown if it is still connected then."""
    global _registered
    with _lock:
        _connected.add(robot)
        if not _registered:
            import concurrent.futures.thread  # noqa: F401  (its exit hook must be registered before ours)

            try:
                threading._register_atexit(disconnect_all)  # runs before concurrent.futures' hook
            except (AttributeError, RuntimeError):  # another Python, or already shutting down
                atexit.register(disconnect_all)
            _registered = True


def disconnect_all() -> None:
    """Disconnect every registered robot that is still connected (errors are logged, not raised)."""
    with _lock:
        robots = [robot for robot in _connected if robot.is_connected]
        _connected.clear()
    for robot in robots:
        logger.warning("%s: the process is ending without disconnect(): disconnecting it now", robot)
        try:
            robot.disconnect()
        except Exception:
            logger.exception("%s: disconnecting at exit failed", robot)
