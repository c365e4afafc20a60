"""The arguments of ``lerobot-ff convert`` (run by :mod:`lerobot_ff.datasets.convert`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lerobot_ff.datasets.attach import add_telemetry_from_argument
from lerobot_ff.datasets.defaults import (
    DEFAULT_SMOOTHING,
    FIT_ON_CHOICES,
    TELEMETRY_MISMATCH_CHOICES,
    TELEMETRY_SMOOTHING,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repo-id", required=True, help="repo id of the source dataset")
    parser.add_argument(
        "--root", type=Path, default=None, help="source dataset folder (default: $HF_LEROBOT_HOME/<repo-id>)"
    )
    parser.add_argument("--output-root", type=Path, required=True, help="folder of the converted dataset")
    parser.add_argument(
        "--output-repo-id", default=None, help="repo id of the converted dataset (default: <repo-id>_bspline)"
    )
    parser.add_argument(
        "--smoothing",
        type=float,
        default=DEFAULT_SMOOTHING,
        help="second-difference penalty (> 0) for episodes fitted on frame-rate actions "
        f"(default {DEFAULT_SMOOTHING}); fits on the control-rate log use {TELEMETRY_SMOOTHING:g}",
    )
    add_telemetry_from_argument(parser)
    parser.add_argument(
        "--telemetry-mismatch",
        choices=TELEMETRY_MISMATCH_CHOICES,
        default="error",
        help="an episode whose log is missing (ur_ff recordings) or belongs to another episode: 'error' "
        "(default) refuses the conversion, 'actions' fits that episode on its frame-rate actions and "
        "records why in the provenance",
    )
    parser.add_argument(
        "--fit-on",
        choices=FIT_ON_CHOICES,
        default="telemetry",
        help="'telemetry' (default): each episode on its control-rate log where it has one; 'actions': "
        "every episode on its frame-rate actions, no log read (for recordings whose logged reference "
        "is not the recorded action, e.g. DART noise injection)",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing output folder")
