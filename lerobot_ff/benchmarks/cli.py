"""``lerobot-ff bench NAME --output FILE.json``: run one benchmark, print its table, write JSON."""

from __future__ import annotations

import argparse
import importlib

BENCHMARKS: dict[str, str] = {
    "control": "lerobot_ff.benchmarks.control",
    "fit": "lerobot_ff.benchmarks.fit",
    "fuzz": "lerobot_ff.benchmarks.fuzz",
    "seams": "lerobot_ff.benchmarks.seams",
    "sim": "lerobot_ff.benchmarks.sim",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="which benchmark to run")
    parser.add_argument("--output", required=True, help="path of the JSON file to write")
    parser.add_argument("--quick", action="store_true", help="small sizes only (for tests and smoke runs)")


def run(args: argparse.Namespace) -> int:
    return int(importlib.import_module(BENCHMARKS[args.name]).main(output=args.output, quick=args.quick) or 0)
