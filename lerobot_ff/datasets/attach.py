"""``lerobot-ff telemetry``: give an edited dataset its episodes' control-rate logs back.

``lerobot-edit-dataset`` (delete_episodes, split, merge) renumbers and regroups episodes and writes
only LeRobot's own files, so the edited dataset has no ``meta/ff_telemetry`` (in place, the logs
stay in ``<root>_old``). This command finds each episode's own log by content
(:mod:`lerobot_ff.datasets.log_match`) in the dataset, ``<root>_old`` and ``--telemetry-from``
folders and writes ``<root>/meta/ff_telemetry`` anew, every log under its episode's new index: the
dataset then carries its logs again, to ``lerobot-ff convert``, ``lerobot-ff view`` and through
``push_to_hub`` (which uploads ``meta/``). Nothing is written unless every episode has its log.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_telemetry_from_argument(parser: argparse.ArgumentParser) -> None:
    """``--telemetry-from FOLDER`` (repeatable): where an edited dataset's logs are searched."""
    parser.add_argument(
        "--telemetry-from",
        type=Path,
        action="append",
        default=[],
        metavar="FOLDER",
        help="a dataset (its meta/ff_telemetry) or a folder of telemetry logs to find the episodes' logs "
        "in, e.g. the dataset an lerobot-edit-dataset delete/split/merge started from (repeatable; "
        "<root>_old, where an in-place edit leaves it, is searched without it)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--root", type=Path, required=True, help="the edited dataset's folder")
    add_telemetry_from_argument(parser)


def run(args: argparse.Namespace) -> int:
    from lerobot_ff.datasets.errors import DatasetConversionError

    try:
        logs = attach_telemetry(args.root, args.telemetry_from)
    except DatasetConversionError as error:
        print(f"lerobot-ff telemetry: {error}")
        return 1
    for index, path in logs.items():
        print(f"episode {index}: {path}")
    return 0


def attach_telemetry(root: str | Path, telemetry_from: list[str | Path] = ()) -> dict[int, Path]:
    """Write ``<root>/meta/ff_telemetry`` with every episode's own log under its index; returns
    episode index -> the log it was found as.

    Raises:
        DatasetConversionError: an episode without its own log (naming it and why), a corrupt log,
            a dataset that cannot be read; nothing is written then.
    """
    from lerobot_ff.datasets.errors import DatasetConversionError
    from lerobot_ff.datasets.log_match import EpisodeLogs, place_logs
    from lerobot_ff.datasets.source import load_source

    root = Path(root)
    source = load_source(root, min_frames=1)
    logs = EpisodeLogs(source, [Path(folder) for folder in telemetry_from], required=True)
    found = {episode.index: logs.find(episode) for episode in source.episodes}
    missing = [f"episode {index}: {match.refused}" for index, match in found.items() if match.log is None]
    if missing:
        raise DatasetConversionError(
            f"cannot pair the episodes of {root} with their logs:\n  " + "\n  ".join(missing)
        )
    paths = {index: match.path for index, match in found.items()}
    place_logs(root, paths)
    return paths
