"""Recording the simulated cell through LeRobot's ``record()`` (what ``lerobot-record`` runs), for
the demo and the policy study's demonstrations: one recording config, episodes of exactly the
frames asked for, what LeRobot prints sent to a log.

``record()`` paces its loop by the wall clock and ends an episode after ``episode_time_s`` of wall
time, so an episode would get a few frames more or, on a CPU too busy to keep up with real time,
fewer than asked for (the robot is lock-step: the simulation advances by one action period per
frame, whatever the wall clock does). :func:`record_exactly` ends each episode after its
``round(episode_time_s * fps)`` frames (:func:`frames_limit`) and gives the wall clock room to take
them (``stretch``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
from collections.abc import Iterator
from pathlib import Path

from lerobot_ff.envs.cube_in_hole import TASK_DESCRIPTION

# s of wall time record() gets beyond an episode's duration: its first frame (connecting, the first
# parquet write) eats into it
RECORD_SLACK_S = 0.5
MAX_STRETCH = 2.0  # at most this many seconds of wall time per second of episode


class FramesLimit(dict):
    """``record()``'s event flags, ending each of its episodes after ``frames`` frames. Its loop
    (``record_loop``) reads ``exit_early`` once before each frame and no other flag; ``record()``
    reads ``stop_recording`` before and after each episode, which starts the count again. Stands in
    for the keyboard listener's flags, which a non-interactive run never sets."""

    def __init__(self, frames: int):
        super().__init__(exit_early=False, rerecord_episode=False, stop_recording=False)
        self.frames = frames
        self.frames_left = frames

    def __getitem__(self, key: str) -> bool:
        if key == "stop_recording":
            self.frames_left = self.frames
        elif key == "exit_early" and not super().__getitem__(key):
            if self.frames_left <= 0:
                return True
            self.frames_left -= 1
        return super().__getitem__(key)


@contextlib.contextmanager
def frames_limit(frames: int) -> Iterator[None]:
    """Within it, ``record()`` ends each episode after ``frames`` frames, or when its wall time
    (``episode_time_s``) runs out if that comes first; no keyboard listener is started."""
    import lerobot.scripts.lerobot_record as lerobot_record

    stock = lerobot_record.init_keyboard_listener
    lerobot_record.init_keyboard_listener = lambda: (None, FramesLimit(frames))
    try:
        yield
    finally:
        lerobot_record.init_keyboard_listener = stock


@contextlib.contextmanager
def stderr_to(path: Path) -> Iterator[None]:
    """Send this process's standard error (Python's and C libraries', file descriptor 2) to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with path.open("a") as log:
            os.dup2(log.fileno(), 2)
            try:
                yield
            finally:
                sys.stderr.flush()
                os.dup2(saved, 2)
    finally:
        os.close(saved)


def record_config(
    root: Path,
    repo_id: str,
    robot,
    teleop,
    episodes: int,
    episode_time_s: float,
    video: bool = True,
    resume: bool = False,
):
    """lerobot-record's configuration: ``episodes`` episodes of ``episode_time_s`` s in a row (no
    reset time, no sounds, nothing pushed) of the cube-in-hole task with the ``robot`` and
    ``teleop`` configs, at the robot's action rate as the dataset's fps (an integer)."""
    from lerobot.configs.dataset import DatasetRecordConfig
    from lerobot.scripts.lerobot_record import RecordConfig

    if round(robot.action_fps) != robot.action_fps:
        raise ValueError(f"a dataset's fps is an integer, got action_fps = {robot.action_fps}")
    return RecordConfig(
        robot=robot,
        teleop=teleop,
        dataset=DatasetRecordConfig(
            repo_id=repo_id,
            single_task=TASK_DESCRIPTION,
            root=root,
            fps=round(robot.action_fps),
            episode_time_s=episode_time_s,
            reset_time_s=0,
            num_episodes=episodes,
            video=video,
            push_to_hub=False,
            no_stamp=True,
        ),
        play_sounds=False,
        resume=resume,
    )


def episode_frames(config) -> int:
    """The frames of each episode of a recording ``config``: ``round(episode_time_s * fps)``."""
    return round(config.dataset.episode_time_s * config.dataset.fps)


def record_exactly(config, stretch: float = MAX_STRETCH, log: Path | None = None, **processors):
    """``record(config, **processors)`` with each episode ending after its :func:`episode_frames`;
    record() gets ``episode_time_s * stretch + RECORD_SLACK_S`` s of wall time per episode to take
    them (an episode comes out short only on a CPU slower than that; the dataset says how many it
    has). ``log``: where standard error goes meanwhile. Returns the dataset."""
    # LeRobot's record script and its config load in the functions that use them, not at the top:
    # 10.8 s and 2.6 s of import (measured with -X importtime after `import lerobot_ff`), and
    # `lerobot-ff` imports the demo, which imports this module, for every command.
    from lerobot.scripts.lerobot_record import record

    if config.dataset.reset_time_s:
        raise ValueError("record_exactly counts every frame of an episode: reset_time_s must be 0")
    wall_time_s = config.dataset.episode_time_s * stretch + RECORD_SLACK_S
    paced = dataclasses.replace(
        config, dataset=dataclasses.replace(config.dataset, episode_time_s=wall_time_s)
    )
    with (
        stderr_to(log) if log is not None else contextlib.nullcontext(),
        frames_limit(episode_frames(config)),
    ):
        return record(paced, **processors)
