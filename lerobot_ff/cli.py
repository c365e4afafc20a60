"""The ``lerobot-ff`` command.

Each subcommand has a module of its arguments, ``add_arguments(parser)``, which imports no LeRobot,
torch or MuJoCo (``lerobot_ff.commands`` where the work's own module is heavy), and a module that
runs it, ``run(args)``, imported only when the subcommand runs. ``lerobot-ff --help`` imports no
subcommand and ``lerobot-ff SUB --help`` only SUB's arguments, so both answer at once
(``lerobot-ff bench cli`` measures them). The benchmarks are ``bench control / fit / fuzz / seams /
sim / telemetry / train-data / cli / async / async-seams / async-seams-grpc`` (:data:`lerobot_ff.benchmarks.cli.BENCHMARKS`).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NamedTuple


class Subcommand(NamedTuple):
    arguments: str  # module of add_arguments(parser): light
    runner: str  # module of run(args): imported when the subcommand runs
    help: str


SUBCOMMANDS: dict[str, Subcommand] = {
    "convert": Subcommand(
        "lerobot_ff.commands.convert",
        "lerobot_ff.datasets.convert",
        "Convert a LeRobot dataset of pose actions to B-spline control points (spline action space).",
    ),
    "telemetry": Subcommand(
        "lerobot_ff.datasets.attach",
        "lerobot_ff.datasets.attach",
        "Give a dataset edited by lerobot-edit-dataset its episodes' control-rate logs back, under the new indices.",
    ),
    "bench": Subcommand(
        "lerobot_ff.benchmarks.cli",
        "lerobot_ff.benchmarks.cli",
        "Run a benchmark (control, fit, fuzz, seams, sim, telemetry, train-data, cli, async, async-seams, async-seams-grpc), print a table and write JSON.",
    ),
    "demo": Subcommand(
        "lerobot_ff.commands.demo",
        "lerobot_ff.demo",
        "Simulation demo: controllers compared, Rerun + plots, a recorded dataset converted to splines.",
    ),
    "report": Subcommand(
        "lerobot_ff.commands.report",
        "lerobot_ff.experiments.report",
        "Print the table and write the plots of an experiment's results (a file, or a multirun's shards merged).",
    ),
    "view": Subcommand(
        "lerobot_ff.commands.view",
        "lerobot_ff.view",
        "Open a recorded episode in Rerun: its frames and its 500 Hz telemetry (--save FILE.rrd headless).",
    ),
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand's name and help, with the arguments of ``command`` alone."""
    parser = argparse.ArgumentParser(
        prog="lerobot-ff",
        description="Velocity and acceleration feedforward for LeRobot policies on compliant UR robots.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, subcommand in SUBCOMMANDS.items():
        sub_parser = sub.add_parser(name, help=subcommand.help, description=subcommand.help)
        if name == command:
            importlib.import_module(subcommand.arguments).add_arguments(sub_parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = build_parser(argv[0] if argv else None).parse_args(argv)
    return int(importlib.import_module(SUBCOMMANDS[args.command].runner).run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
