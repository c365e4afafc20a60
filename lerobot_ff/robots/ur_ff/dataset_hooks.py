"""The dataset tells the robot where episodes are: thin wrappers around ``LeRobotDataset``'s
``add_frame``, ``save_episode`` and ``clear_episode_buffer`` that notify every connected robot.

Stock ``lerobot-record`` (and ``lerobot-rollout``'s recording strategies) never tell a robot that
an episode starts, ends or is re-recorded; the dataset knows. :func:`install` wraps the three
methods (once per process, idempotently); each wrapper then notifies the episode telemetry
(``robot.episodes``, a :class:`DatasetListener`) of every robot connected in this process
(:func:`lerobot_ff.rendezvous.robots`):

    frame_added(dataset)             after a frame was added to the episode buffer
    episode_saved(dataset, index)    after the buffered episode was saved as episode ``index``
    episode_cleared(dataset)         after the buffered episode was discarded (re-record)

Each wrapper calls the original first; its result or exception passes through untouched, and a
listener that fails is logged with the cause, never raised into the dataset's caller.
"""

from __future__ import annotations

import functools
import logging
import threading
from typing import Protocol, runtime_checkable

from lerobot_ff import rendezvous

logger = logging.getLogger(__name__)

HOOK_MARK = "__lerobot_ff_hook__"  # set on a wrapper: a method carrying it is never wrapped again

_lock = threading.Lock()  # guards the installation


@runtime_checkable
class DatasetListener(Protocol):
    """What a robot's ``episodes`` implements to hear of a dataset's episodes."""

    def frame_added(self, dataset) -> None: ...

    def episode_saved(self, dataset, index: int) -> None: ...

    def episode_cleared(self, dataset) -> None: ...


def install() -> None:
    """Wrap ``LeRobotDataset.add_frame``, ``save_episode`` and ``clear_episode_buffer`` (idempotent)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    with _lock:
        for name, wrap in (
            ("add_frame", _wrap_add_frame),
            ("save_episode", _wrap_save_episode),
            ("clear_episode_buffer", _wrap_clear_episode_buffer),
        ):
            method = getattr(LeRobotDataset, name)
            if not getattr(method, HOOK_MARK, False):
                wrapper = functools.wraps(method)(wrap(method))
                setattr(wrapper, HOOK_MARK, True)
                setattr(LeRobotDataset, name, wrapper)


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
    def wrapper(self, *args, **kwargs):
        result = add_frame(self, *args, **kwargs)
        _notify("frame_added", self)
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
