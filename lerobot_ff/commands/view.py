"""The arguments of ``lerobot-ff view`` (run by :mod:`lerobot_ff.view`)."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("root", type=Path, help="dataset folder (recorded by lerobot-record, or converted)")
    parser.add_argument("--episode", type=int, default=0, help="episode index (default 0)")
    parser.add_argument(
        "--repo-id", default=None, help="the dataset's repo id (default: its provenance's, or local/<folder>)"
    )
    parser.add_argument(
        "--save", type=Path, default=None, help="write the recording to FILE.rrd instead of spawning a viewer"
    )
