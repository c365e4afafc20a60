"""Where the devices of one process find each other.

LeRobot's CLIs (``lerobot-record``, ``-teleoperate``, ``-rollout``) build a robot and a teleoperator,
connect them (the teleoperator first) and never link the two. Some of ours need their partner: the
OMY-L100 leader anchors its clutch on the robot's TCP pose and, in ``stream`` mode, feeds the robot
at its own rate; the scripted operator watches the simulation behind a ``ur_ff`` robot on the MuJoCo
backend. So a device registers here when it connects and leaves when it disconnects:

- a robot calls :func:`join_robot` (``stream``: it takes device samples through
  ``feed_stream(t, pose, gripper)``, ``ur_ff``'s ``stream`` reference mode);
- a teleoperator calls :func:`join_teleoperator`; it has ``meet(robot, stream)``, in which it links
  the robot if it can use it and ignores it otherwise (:class:`Teleoperator`);
- whichever of the two connects second introduces them: a joining robot meets every connected
  teleoperator, a joining teleoperator meets every connected robot, oldest first (the newest last).

The ``LeRobotDataset`` hooks (:mod:`lerobot_ff.robots.ur_ff.dataset_hooks`) tell the connected
robots (:func:`robots`) where a recording's episodes start and end.

A policy meets the robot here too: loading a checkpoint's preprocessor (the stock
``make_pre_post_processors``), or configuring LeRobot's async-inference client for a policy that
runs on a policy server, joins a :class:`LoadedPolicy` (:func:`join_policy`,
:mod:`lerobot_ff.policy_provenance` installs both hooks), and a robot asks :func:`policy` for the
newest one before it executes an action (``ur_ff``'s policy guard).

Nothing here imports the project or LeRobot, so robots and teleoperators never import each other.
Devices are held weakly (one dropped without ``disconnect()`` leaves by itself); a lock orders joins
and leaves, and the introductions run outside it (``meet`` may take the device's own locks).
"""

from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from typing import Any, Protocol


class Teleoperator(Protocol):
    """What a teleoperator that wants its robot implements."""

    def meet(self, robot: Any, stream: bool) -> None:
        """``robot`` is connected in this process (``stream``: it takes ``feed_stream`` samples)."""


@dataclass(eq=False)
class LoadedPolicy:
    """A policy this process runs: loaded here, or on a policy server (``remote``).

    Attributes:
        source: the checkpoint's ``pretrained_model`` folder or hub repo id, as the loader was given
            it (remote: as the client names it, a path on the server's machine or a repo id).
        remote: the policy runs on another process (LeRobot's async inference); the provenance is
            read where this machine can (``source``, or a robot's own setting).
        provenance: what the checkpoint carries (None: nothing, or not read yet for a remote one).
        unavailable: why the provenance could not be read here (None: it was).
    """

    source: str
    remote: bool = False
    provenance: dict | None = None
    unavailable: str | None = None


_robots: list[tuple[weakref.ref, bool]] = []  # (robot, stream), in the order they joined
_teleoperators: list[weakref.ref] = []
_policies: list[weakref.ref] = []  # the LoadedPolicy records, oldest first (their loader holds them)
_lock = threading.Lock()


def join_robot(robot: Any, stream: bool = False) -> None:
    """``robot`` connected (``stream``: it takes ``feed_stream``): every connected teleoperator meets it."""
    with _lock:
        _forget(robot)
        _robots.append((weakref.ref(robot), bool(stream)))
        teleoperators = _alive(_teleoperators)
    for teleoperator in teleoperators:
        teleoperator.meet(robot, bool(stream))


def join_teleoperator(teleoperator: Teleoperator) -> None:
    """``teleoperator`` connected: it meets every connected robot, oldest first."""
    with _lock:
        _forget(teleoperator)
        _teleoperators.append(weakref.ref(teleoperator))
        robots = [(robot, stream) for ref, stream in _robots if (robot := ref()) is not None]
    for robot, stream in robots:
        teleoperator.meet(robot, stream)


def leave(device: Any) -> None:
    """``device`` (robot or teleoperator) disconnected: no one meets it any more (no-op if unknown)."""
    with _lock:
        _forget(device)


def robots() -> list[Any]:
    """The connected robots of this process, oldest first."""
    with _lock:
        return [robot for ref, _ in _robots if (robot := ref()) is not None]


def teleoperators() -> list[Any]:
    """The connected teleoperators of this process, oldest first."""
    with _lock:
        return _alive(_teleoperators)


def join_policy(loaded: LoadedPolicy) -> None:
    """A policy was loaded; ``loaded`` is held weakly (whoever loaded the policy keeps it alive)."""
    with _lock:
        _policies[:] = [ref for ref in _policies if _kept(ref, loaded)]
        _policies.append(weakref.ref(loaded))


def policy() -> LoadedPolicy | None:
    """The newest policy still loaded in this process, or None."""
    with _lock:
        alive = _alive(_policies)
    return alive[-1] if alive else None


def _alive(refs: list[weakref.ref]) -> list[Any]:
    return [device for ref in refs if (device := ref()) is not None]


def _forget(device: Any) -> None:
    """Drop ``device`` and every collected entry (the caller holds the lock)."""
    _robots[:] = [(ref, stream) for ref, stream in _robots if _kept(ref, device)]
    _teleoperators[:] = [ref for ref in _teleoperators if _kept(ref, device)]


def _kept(ref: weakref.ref, device: Any) -> bool:
    alive = ref()
    return alive is not None and alive is not device
