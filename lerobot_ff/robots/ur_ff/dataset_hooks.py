"""The dataset tells the robot where episodes are: thin wrappers around three ``LeRobotDataset``
methods that notify every connected robot.

Stock ``lerobot-record`` (and ``lerobot-rollout``'s recording strategies) never tell a robot that
an episode starts, ends or is re-recorded; the dataset knows. This module is the one place that
patches LeRobot for it. :func:`install` (``UrFf.connect()`` calls it; once per process,
idempotent) replaces ``add_frame``, ``save_episode`` and ``clear_episode_buffer`` on the
``LeRobotDataset`` class by wrappers that call the original first (its result or exception passes
through untouched) and then notify the episode telemetry (``robot.episodes``, a
:class:`DatasetListener`) of every robot connected in this process
(:func:`lerobot_ff.rendezvous.robots`):

    frame_added(dataset, frame)      after ``frame`` (the dict add_frame took) joined the episode buffer
    episode_saved(dataset, index)    after the buffered episode was saved as episode ``index``
    episode_cleared(dataset)         after the buffered episode was discarded (re-record)

A listener that fails is logged with the cause, never raised into the dataset's caller. The
wrappers read ``dataset.meta.total_episodes``, ``dataset.fps`` and ``dataset.root`` besides.

Pinned: :func:`install` refuses (RuntimeError, before anything is patched) a LeRobot other than
:data:`lerobot_ff.contracts.LEROBOT_VERSION` and wrapped methods whose signatures differ from
:data:`WRAPPED_SIGNATURES`; tests/robots/test_dataset_hooks.py checks them against the installed
LeRobot, so an upgrade fails loudly instead of losing telemetry quietly.
"""

from __future__ import annotations

import functools
import inspect
import logging
import threading
from typing import Protocol, runtime_checkable

from lerobot_ff import rendezvous
from lerobot_ff.contracts import require_lerobot_version

logger = logging.getLogger(__name__)

HOOK_MARK = "__lerobot_ff_hook__"  # set on a wrapper: a method carrying it is never wrapped again
WRAPPED_SIGNATURES = {  # LeRobot 0.6.1's, as inspect.signature prints them
    "add_frame": "(self, frame: dict) -> None",
    "save_episode": "(self, episode_data: dict | None = None, parallel_encoding: bool = True) -> None",
    "clear_episode_buffer": "(self, delete_images: bool = True) -> None",
}

_lock = threading.Lock()  # guards the installation


@runtime_checkable
class DatasetListener(Protocol):
    """What a robot's ``episodes`` implements to hear of a dataset's episodes."""

    def frame_added(self, dataset, frame: dict) -> None: ...

    def episode_saved(self, dataset, index: int) -> None: ...

    def episode_cleared(self, dataset) -> None: ...


def install() -> None:
    """Wrap ``LeRobotDataset.add_frame``, ``save_episode`` and ``clear_episode_buffer`` (idempotent);
    RuntimeError, with nothing patched, on another LeRobot or another signature of them."""
    # Imported here, not at the top: LeRobot's dataset module (pyarrow, HF datasets, video codecs)
    # added 2.2-2.8 s to a 33-44 s `import lerobot_ff` (~7 %, measured), and only a
    # recording needs it, which has imported it by then.
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    require_lerobot_version("telemetry episodes (robots/ur_ff/dataset_hooks.py)")
    wrappers = {
        "add_frame": _wrap_add_frame,
        "save_episode": _wrap_save_episode,
        "clear_episode_buffer": _wrap_clear_episode_buffer,
    }
    with _lock:
        originals = {name: _original(LeRobotDataset, name) for name in WRAPPED_SIGNATURES}
        for name, method in originals.items():
            signature = str(inspect.signature(method))
            if signature != WRAPPED_SIGNATURES[name]:
                raise RuntimeError(
                    f"LeRobotDataset.{name}{signature} is not the {WRAPPED_SIGNATURES[name]} that "
                    "lerobot-ff's telemetry hooks wrap: port robots/ur_ff/dataset_hooks.py to this LeRobot"
                )
        for name, method in originals.items():
            if not getattr(getattr(LeRobotDataset, name), HOOK_MARK, False):
                wrapper = functools.wraps(method)(wrappers[name](method))
                setattr(wrapper, HOOK_MARK, True)
                setattr(LeRobotDataset, name, wrapper)


def _original(dataset_class: type, name: str):
    """``dataset_class.<name>`` as LeRobot defines it (under our wrapper, if installed)."""
    method = getattr(dataset_class, name)
    return method.__wrapped__ if getattr(method, HOOK_MARK, False) else method


def listeners() -> list[DatasetListener]:
    """The episode telemetry of every connected robot that has one."""
    found = []
    for robot in rendezvous.robots():
        listener = getattr(robot, "episodes", None)
        if isinstance(listener, DatasetListener):
            found.append(listener)
    return found


def _notify(event: str, dataset, *arguments) -> None:
    """Call ``listener.<event>(dataset, *(argument(dataset) for each argument))`` on every listener."""
    for listener in listeners():
        try:
            getattr(listener, event)(dataset, *(argument(dataset) for argument in arguments))
        except Exception:  # noqa: BLE001 - the dataset's caller must never see a listener's failure
            logger.exception(
                "ur_ff telemetry: %s of the dataset at %s failed in %r",
                event,
                getattr(dataset, "root", "?"),
                listener,
            )


def _wrap_add_frame(add_frame):
    def wrapper(self, frame, *args, **kwargs):
        result = add_frame(self, frame, *args, **kwargs)
        _notify("frame_added", self, lambda _dataset: frame)
        return result

    return wrapper


def _wrap_save_episode(save_episode):
    def wrapper(self, episode_data=None, *args, **kwargs):
        result = save_episode(self, episode_data, *args, **kwargs)
        if episode_data is None:  # the buffered episode (a pre-built one is not what listeners saw)
            _notify("episode_saved", self, _last_episode_index)
        return result

    return wrapper


def _wrap_clear_episode_buffer(clear_episode_buffer):
    def wrapper(self, *args, **kwargs):
        result = clear_episode_buffer(self, *args, **kwargs)
        _notify("episode_cleared", self)
        return result

    return wrapper


def _last_episode_index(dataset) -> int:
    """The index ``save_episode`` just gave the buffered episode: the buffer is created with index
    ``meta.total_episodes`` (a mismatch is refused) and the save counts it."""
    return dataset.meta.total_episodes - 1
