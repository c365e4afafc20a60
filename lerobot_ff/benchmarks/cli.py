"""``lerobot-ff bench NAME --output FILE.json``: run one benchmark, print its table, write JSON."""

from __future__ import annotations

import argparse
import importlib

BENCHMARKS: dict[str, str] = {
    "cli": "lerobot_ff.benchmarks.startup",
    "async": "lerobot_ff.benchmarks.async_hop",
    "async-seams": "lerobot_ff.benchmarks.async_seams",
    "async-seams-grpc": "lerobot_ff.benchmarks.async_grpc",
    "control": "lerobot_ff.benchmarks.control",
    "fit": "lerobot_ff.benchmarks.fit",
    "fuzz": "lerobot_ff.benchmarks.fuzz",
    "seams": "lerobot_ff.benchmarks.seams",
    "sim": "lerobot_ff.benchmarks.sim",
    "telemetry": "lerobot_ff.benchmarks.telemetry",
    "train-data": "lerobot_ff.benchmarks.train_data",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", choices=sorted(BENCHMARKS), help="which benchmark to run")
    parser.add_argument("--output", required=True, help="path of the JSON file to write")
    parser.add_argument("--quick", action="store_true", help="small sizes only (for tests and smoke runs)")
    parser.add_argument(
        "--load",
        action="store_true",
        help="control only: also run the 500 Hz loop beside a policy (ACT on the CPU) and camera rendering",
    )
    parser.add_argument(
        "--checkpoint",
        help="async-seams-grpc only: the ACT (a pretrained_model folder for ur_ff) to serve instead of the "
        "benchmark's random-weight one",
    )


def run(args: argparse.Namespace) -> int:
    options = {"quick": args.quick}
    if getattr(args, "load", False):
        if args.name != "control":
            print(f"lerobot-ff bench {args.name}: --load is an option of `bench control` only")
            return 2
        options["load"] = True
    if getattr(args, "checkpoint", None):
        if args.name != "async-seams-grpc":
            print(f"lerobot-ff bench {args.name}: --checkpoint is an option of `bench async-seams-grpc` only")
            return 2
        options["checkpoint"] = args.checkpoint
    return int(importlib.import_module(BENCHMARKS[args.name]).main(output=args.output, **options) or 0)
