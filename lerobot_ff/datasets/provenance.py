"""Provenance of a converted dataset: the sidecar ``meta/lerobot_ff.json`` (docs/ARCHITECTURE.md).

A sidecar rather than a key of ``meta/info.json``: LeRobot 0.6.1 drops unknown ``info.json`` keys
(with a warning on every load) whenever it rewrites that file.
"""

from __future__ import annotations

import json
from pathlib import Path

from lerobot_ff.contracts import PROVENANCE_PATH


def read_provenance(root: str | Path) -> dict | None:
    """The provenance of the dataset at ``root``, or ``None`` for an unconverted one.

    Keys: ``action_space`` ("bspline"), ``degree`` (3), ``knot_spacing_s`` (s), ``lookahead``
    (knots), ``source_repo_id``, ``source_root``, ``fit_source`` ("telemetry", "actions" or
    "mixed"), ``smoothing``, and ``episodes``: ``{"<index>": {"fit_source", "rms", "max_abs", ...}}``
    with per-dimension fit residuals in the action's units (m, rad); an episode fitted on a log has
    ``telemetry_log`` (the file it was found as) and ``telemetry_identity`` ("frames": its recorded
    frames matched; "reference": an older log, its reference matched the actions), one whose log was
    refused (``telemetry_mismatch="actions"``) has ``telemetry_refused`` (why).

    Raises:
        FileNotFoundError: ``root`` holds no ``meta/info.json``.
    """
    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise FileNotFoundError(f"no LeRobot dataset at {root}: meta/info.json is missing")
    path = root / PROVENANCE_PATH
    return json.loads(path.read_text()) if path.is_file() else None
