"""The arguments of ``lerobot-ff report`` (run by :mod:`lerobot_ff.experiments.report`)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "results",
        type=Path,
        nargs="+",
        help="results JSON written by a sweep, the demo or the policy study, or a multirun directory of "
        "shards to merge; several policy studies that differ in their train_seed alone: pooled, the seed "
        "as a block (table_ii_pooled.md, cumulative_success_seeds.png)",
    )
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=None,
        help="where to write the PNG plots (default: the results' folder; the first one's when pooling)",
    )
    parser.add_argument("--no-plots", action="store_true", help="print the table only")
    parser.add_argument(
        "--allow-incomplete",
        action="store_true",
        help="merge the shards that are there even if some of the experiment's episodes are missing",
    )
