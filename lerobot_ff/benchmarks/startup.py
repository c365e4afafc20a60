"""``lerobot-ff bench cli``: how long ``lerobot-ff --help`` and ``lerobot-ff SUB --help`` take.

Each command is a fresh interpreter (``python -m lerobot_ff.cli ...``, what the ``lerobot-ff``
script runs), timed from start to exit. The baseline is ``python -c "import lerobot"`` (LeRobot's
own import, the least a LeRobot plugin's command can cost), measured in the same run: the
commands and the baseline take turns, :data:`REPEATS` rounds (``--quick``: :data:`QUICK_REPEATS`),
after one untimed round (the first process pays a cold file cache). Reported per command: the
median and the slowest wall time, the ratio of the median to the baseline's, and whether the
median meets :data:`TARGET_S`.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

from lerobot_ff.benchmarks.report import machine_info, write_report

REPEATS = 15
QUICK_REPEATS = 1
TARGET_S = 1.0  # issue 24: --help answers at once
BASELINE = "import lerobot"


def subcommands() -> list[str]:
    """The CLI's subcommands, asked of a fresh interpreter (the benchmarks sit below the CLI and
    import none of it)."""
    listed = subprocess.run(
        [sys.executable, "-c", "from lerobot_ff.cli import SUBCOMMANDS; print(*SUBCOMMANDS)"],
        check=True,
        capture_output=True,
        text=True,
    )
    return listed.stdout.split()


def commands() -> dict[str, list[str]]:
    """The baseline and every help command, by name, as argument lists."""
    cli = [sys.executable, "-m", "lerobot_ff.cli"]
    return {
        "baseline": [sys.executable, "-c", BASELINE],
        "--help": [*cli, "--help"],
        **{f"{name} --help": [*cli, name, "--help"] for name in subcommands()},
    }


def wall_time_s(command: list[str]) -> float:
    """Seconds from starting ``command`` to its exit (it must succeed)."""
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    return time.perf_counter() - start


def measure(repeats: int) -> dict[str, list[float]]:
    """``repeats`` wall times (s) of every command, the commands taking turns, after one untimed round."""
    to_run = commands()
    times: dict[str, list[float]] = {name: [] for name in to_run}
    for round_ in range(repeats + 1):
        for name, command in to_run.items():
            elapsed = wall_time_s(command)
            if round_:
                times[name].append(elapsed)
    return times


def main(output: str, quick: bool = False) -> int:
    """Run the benchmark, print its table and write the JSON report to ``output``."""
    repeats = QUICK_REPEATS if quick else REPEATS
    times = measure(repeats)
    baseline_s = statistics.median(times["baseline"])
    runs = {
        name: {
            "median_s": statistics.median(samples),
            "max_s": max(samples),
            "ratio_to_baseline": statistics.median(samples) / baseline_s,
            "samples_s": samples,
        }
        for name, samples in times.items()
    }
    helps = {name: run for name, run in runs.items() if name != "baseline"}
    slowest = max(helps, key=lambda name: helps[name]["median_s"])
    metrics = {
        "baseline_median_s": baseline_s,
        "help_median_s": runs["--help"]["median_s"],
        "help_ratio": runs["--help"]["ratio_to_baseline"],
        "slowest_command": slowest,
        "slowest_median_s": helps[slowest]["median_s"],
        "slowest_ratio": helps[slowest]["ratio_to_baseline"],
    }
    passed = {name: run["median_s"] <= TARGET_S for name, run in helps.items()}
    report = {
        "benchmark": "cli",
        "quick": quick,
        "settings": {"repeats": repeats, "interpreter": sys.executable, "untimed_rounds": 1},
        "baseline": f'python -c "{BASELINE}", alternating with the commands',
        "machine": machine_info(),
        "runs": runs,
        "metrics": metrics,
        "targets": {"median_s_max": TARGET_S},
        "passed": passed,
    }
    print(f"{'command':<22} {'median s':>9} {'max s':>7} {'x baseline':>11} {'<= 1 s':>7}")
    for name, run in runs.items():
        met = "" if name == "baseline" else ("pass" if passed[name] else "FAIL")
        print(
            f"{name:<22} {run['median_s']:>9.3f} {run['max_s']:>7.3f} "
            f"{run['ratio_to_baseline']:>11.2f} {met:>7}"
        )
    write_report(report, output)
    return 0
