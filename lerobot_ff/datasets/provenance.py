"""Provenance of a dataset: the sidecar ``meta/lerobot_ff.json`` (docs/ARCHITECTURE.md, *Provenance*).

A sidecar rather than a key of ``meta/info.json``: LeRobot 0.6.1 drops unknown ``info.json`` keys
(with a warning on every load) whenever it rewrites that file.
"""

from __future__ import annotations

from pathlib import Path

from lerobot_ff.contracts import read_provenance_file


def read_provenance(root: str | Path) -> dict | None:
    """The provenance of the dataset at ``root``, or ``None`` for one that neither ``ur_ff`` recorded
    nor ``lerobot-ff convert`` wrote (foreign data).

    A recording by ``ur_ff`` has ``recording`` (how the robot recorded it:
    :func:`lerobot_ff.robots.ur_ff.policy_guard.recording_settings` plus ``episodes``, the indices
    recorded so) and ``action_space`` ("pose"; "bspline" when recorded in spline mode: the robot took
    each action as a control point).
    A converted dataset keeps its source's ``recording`` and has ``action_space`` ("bspline"), ``degree`` (3), ``knot_spacing_s`` (s), ``lookahead``
    (knots), ``source_repo_id``, ``source_root``, ``fit_source`` ("telemetry", "actions" or
    "mixed"), ``smoothing``, and ``episodes``: ``{"<index>": {"fit_source", "rms", "max_abs"}}``
    with per-dimension fit residuals in the action's units (m, rad).

    Raises:
        FileNotFoundError: ``root`` holds no ``meta/info.json``.
        ValueError: the sidecar is not a JSON object.
    """
    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"no LeRobot dataset at {root}: meta/info.json is missing")
    return read_provenance_file(root)
