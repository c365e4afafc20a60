"""``lerobot-ff report PATH``: the table and plots of a saved experiment.

``PATH`` is a results file, or a directory: the shards below a Hydra multirun directory (one
``results.json`` per job) are merged (:func:`lerobot_ff.experiments.results.merge_results`) into
``PATH/results.json``, and their Rerun files into ``PATH/tracking.rrd`` (``rerun rrd merge``). The
statistics are always recomputed from the episodes (so a file edited or merged by hand is reported
consistently); plots go next to the results unless ``--output-dir`` says otherwise. A policy
study's file (:mod:`lerobot_ff.experiments.policy_study`) gets its own table, Table II beside the
paper's (``table_ii.md``), and its plots. Several study files that differ in their training seed alone
are pooled with the seed as a block (:mod:`lerobot_ff.experiments.policy_study.seeds`).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from lerobot_ff.experiments.plots import plot_all
from lerobot_ff.experiments.policy_study import table as study_table
from lerobot_ff.experiments.results import RESULTS_FILE, load_results, read_results, write_results
from lerobot_ff.experiments.stats import format_table
from lerobot_ff.experiments.sweep import RERUN_FILE


def report(
    path: Path, output_dir: Path | None = None, plots: bool = True, allow_incomplete: bool = False
) -> tuple[dict, dict[str, Path]]:
    """Load (or merge and write) the results at ``path`` and draw their plots; returns the document
    and the files written by name (``results`` and ``rerun`` when merged, one per plot)."""
    single = path / RESULTS_FILE if path.is_dir() else path
    if single.is_file() and study_table.is_study(read_results(single, required=())):
        document = _study(single)
        return document, study_table.write_report(document, output_dir or single.parent, plots)
    document, sources = load_results(path, allow_incomplete=allow_incomplete)
    if not document["episodes"]:
        raise ValueError(f"{path} holds no episodes")
    folder = path if path.is_dir() else path.parent
    files: dict[str, Path] = {}
    if len(sources) > 1 or sources[0].parent != folder:
        files["results"] = write_results(document, folder / RESULTS_FILE)
        recordings = [shard.parent / RERUN_FILE for shard in sources if (shard.parent / RERUN_FILE).exists()]
        if recordings:
            files["rerun"] = merge_recordings(recordings, folder / RERUN_FILE)
    if plots:
        files.update({plot.stem: plot for plot in plot_all(document, output_dir or folder)})
    return document, files


def merge_recordings(paths: list[Path], output: Path) -> Path:
    """One ``.rrd`` file of the recordings ``paths``, by Rerun's own ``rerun rrd merge``."""
    done = subprocess.run(
        [sys.executable, "-m", "rerun", "rrd", "merge", "-o", str(output), *map(str, paths)],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise ValueError(f"rerun rrd merge of {len(paths)} files failed: {done.stderr[-2000:]}")
    return output


def _study(results: Path) -> dict:
    """A policy study's results document, its statistics recomputed from its episodes."""
    return load_results(results, study_table.STUDY_EPISODE_KEYS, study_table.summarise_study)[0]


def pooled_report(paths: list[Path], output_dir: Path | None = None) -> tuple[str, dict[str, Path]]:
    """The pooled table of the policy studies at ``paths`` (one per training seed) and its files."""
    from lerobot_ff.experiments.policy_study.seeds import write_pooled_report

    documents = []
    for path in paths:
        single = path / RESULTS_FILE if path.is_dir() else path
        if not study_table.is_study(read_results(single, required=())):
            raise ValueError(f"{single} is not a policy study's results: only studies pool")
        documents.append(_study(single))
    folder = output_dir or (paths[0] if paths[0].is_dir() else paths[0].parent)
    return write_pooled_report(documents, folder)


def run(args: argparse.Namespace) -> int:
    if len(args.results) > 1:
        try:
            table, files = pooled_report(args.results, args.output_dir)
        except ValueError as error:
            print(f"lerobot-ff report: {error}")
            return 2
        print(table)
        for path in files.values():
            print(f"wrote {path}")
        return 0
    try:
        document, files = report(args.results[0], args.output_dir, not args.no_plots, args.allow_incomplete)
    except ValueError as error:
        print(f"lerobot-ff report: {error}")
        return 2
    if "results" in files:
        shards = document["run"]["shards"]
        missing = document["run"]["episodes_missing"]
        note = f", {missing} of the experiment's episodes missing" if missing else ""
        print(
            f"merged {len(shards)} shards ({len(document['episodes'])} episodes{note}) into {files['results']}"
        )
    print(
        study_table.table_ii(document["summary"])
        if study_table.is_study(document)
        else format_table(document["summary"])
    )
    for kind, path in files.items():
        if kind != "results":
            print(f"wrote {path}" + (f"  (open with: rerun {path})" if kind == "rerun" else ""))
    return 0
