"""The ``lerobot-ff`` command.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and ``run(args)``;
the module is imported only when its subcommand runs, so ``--help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "convert": (
        "lerobot_ff.datasets.convert",
        "Convert a LeRobot dataset of pose actions to B-spline control points (spline action space).",
    ),
    "telemetry": (
        "lerobot_ff.datasets.attach",
        "Give a dataset edited by lerobot-edit-dataset its episodes' control-rate logs back, under the new indices.",
    ),
    "bench": (
        "lerobot_ff.benchmarks.cli",
        "Run a benchmark (fit, control, sim), print a table and write JSON.",
    ),
    "demo": (
        "lerobot_ff.demo",
        "Simulation demo: controllers compared, Rerun + plots, a recorded dataset converted to splines.",
    ),
    "report": (
        "lerobot_ff.experiments.report",
        "Print the table and write the plots of an experiment's results (a file, or a multirun's shards merged).",
    ),
    "view": (
        "lerobot_ff.view",
        "Open a recorded episode in Rerun: its frames and its 500 Hz telemetry (--save FILE.rrd headless).",
    ),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lerobot-ff",
        description="Velocity and acceleration feedforward for LeRobot policies on compliant UR robots.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in SUBCOMMANDS.items():
        sub_parser = sub.add_parser(name, help=help_text, description=help_text)
        sub_parser.set_defaults(_module=module_name)
        importlib.import_module(module_name).add_arguments(sub_parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(importlib.import_module(args._module).run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
