"""How ``ur_ff`` recorded a dataset: the ``recording`` entry of its provenance sidecar.

Every episode a connected ``ur_ff`` saves into a ``LeRobotDataset`` (the dataset hooks tell
:class:`lerobot_ff.robots.ur_ff.episodes.EpisodeTelemetry`) adds its index to
``recording["episodes"]`` of ``<dataset root>/meta/lerobot_ff.json``; the first one writes the
robot's :func:`recording_settings` there and the dataset's ``action_space``. The conversion keeps the
entry, a policy trained on the dataset carries it in its checkpoint
(:mod:`lerobot_ff.policy_provenance`), and the policy guard compares it with the robot that rolls the
policy out (:mod:`lerobot_ff.robots.ur_ff.policy_guard`).
"""

from __future__ import annotations

import logging
from pathlib import Path

from lerobot_ff.contracts import read_provenance_file, write_provenance_file

from .config_ur_ff import UrFfConfig

logger = logging.getLogger(__name__)

VELOCITY_FEEDFORWARD_MODES = ("finite_difference", "spline", "stream")  # the modes whose reference moves
ENTRY_KEYS = ("episodes", "other_settings")  # what a recording entry holds besides the settings


def action_space_of(reference_mode: str) -> str | None:
    """What a policy's actions must be to drive ``reference_mode``: "bspline" control points (spline),
    "pose" targets (position, finite_difference), None for stream (it executes a teleoperator's
    samples, not actions)."""
    if reference_mode == "spline":
        return "bspline"
    return None if reference_mode == "stream" else "pose"


def recording_settings(config: UrFfConfig) -> dict:
    """The controller settings a demonstration depends on (units: Hz, N/m, N m/rad, kg, kg m^2);
    ``interpolation`` and ``acceleration_feedforward`` are None outside the mode that has them
    (finite_difference, spline)."""
    return {
        "robot": "ur_ff",
        "backend": config.backend,
        "reference_mode": config.reference_mode,
        "interpolation": config.interpolation if config.reference_mode == "finite_difference" else None,
        "velocity_feedforward": config.reference_mode in VELOCITY_FEEDFORWARD_MODES,
        "acceleration_feedforward": config.acceleration_feedforward
        if config.reference_mode == "spline"
        else None,
        "action_fps": float(config.action_fps),
        "control_rate_hz": float(config.control_rate_hz),
        "stiffness_translation": float(config.stiffness_translation),
        "stiffness_rotation": float(config.stiffness_rotation),
        "mass_translation": float(config.mass_translation),
        "mass_rotation": float(config.mass_rotation),
    }


def settings_of(recording: dict) -> dict:
    """A recording entry's settings (without its episode bookkeeping)."""
    return {key: value for key, value in recording.items() if key not in ENTRY_KEYS}


def record_episode(root: str | Path, settings: dict, index: int) -> Path:
    """Episode ``index`` of the dataset at ``root`` was recorded with ``settings``: add it to the sidecar.

    An episode recorded with other settings than the entry's (a resumed recording with another
    controller) is listed under ``recording["other_settings"]["<index>"]`` with a warning: the entry
    keeps the first settings.
    """
    provenance = read_provenance_file(root) or {}
    recording = provenance.get("recording")
    if recording is None:
        provenance["recording"] = {**settings, "episodes": [int(index)]}
        # The actions the robot received: control points in spline mode, else pose targets (stream: the device's).
        provenance.setdefault("action_space", "bspline" if settings["reference_mode"] == "spline" else "pose")
    elif settings_of(recording) == settings:
        recording["episodes"] = sorted({*recording.get("episodes", []), int(index)})
    else:
        first = settings_of(recording)
        changed = {key: (first.get(key), value) for key, value in settings.items() if first.get(key) != value}
        logger.warning(
            "ur_ff: episode %d of %s is recorded with other controller settings than its episodes %s "
            "(first, now): %s; the provenance keeps the first",
            index,
            root,
            recording.get("episodes", []),
            changed,
        )
        recording.setdefault("other_settings", {})[str(index)] = settings
    return write_provenance_file(root, provenance)
