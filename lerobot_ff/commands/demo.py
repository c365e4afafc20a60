"""The arguments of ``lerobot-ff demo`` (run by :mod:`lerobot_ff.demo`)."""

from __future__ import annotations

import argparse
from pathlib import Path

# The sizes are lerobot_ff.demo.FULL and QUICK (tests/test_package.py checks that these agree).
FULL_SEEDS, QUICK_SEEDS = 20, 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--output-dir",
        type=Path,
        default=None,
        help="where to write everything (default: outputs/demo/<timestamp>)",
    )
    parser.add_argument(
        "--seeds",
        type=int,
        default=None,
        help=f"episodes per controller (default {FULL_SEEDS}, --quick {QUICK_SEEDS})",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="run the experiments as a Hydra multirun on N joblib processes, its shards merged as "
        "`lerobot-ff report` merges them (default 1: in this process; needs the launchers extra)",
    )
    parser.add_argument("--quick", action="store_true", help="a tiny run (for tests and smoke runs)")
