"""``lerobot-ff convert``: a LeRobot dataset of pose actions -> the same dataset in the spline action space.

Every episode's pose is fitted over its whole length with the streaming cubic B-spline (knots on
the frame grid, labels with lookahead 2, see :mod:`lerobot_ff.datasets.episode_fit`), on the
control-rate reference log of that episode (``meta/ff_telemetry/episode_XXXXXX.npz``, or one found
in ``--telemetry-from`` folders: :mod:`lerobot_ff.datasets.log_match`) when there is one, otherwise
on the frame-rate actions with a small second-difference penalty. A log is used only once it is
shown to be the episode's; a log that is not, or a missing log of a ``ur_ff`` recording, is an
error unless ``--telemetry-mismatch=actions`` (then that episode is fitted on its actions and the
provenance says why). ``--fit-on=actions`` fits every episode on its actions and reads no log: for
a recording whose logged reference is what the robot executed, not what was recorded (the study's
DART demonstrations). Observations, videos
and images are copied without re-encoding; only the action column and its statistics change, and
the provenance goes to ``meta/lerobot_ff.json`` (:func:`read_provenance`).
Everything is validated before anything is written; the source is never modified.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from lerobot.utils.constants import HF_LEROBOT_HOME
from tqdm import tqdm

from lerobot_ff.contracts import POSE_KEYS
from lerobot_ff.datasets.defaults import DEFAULT_SMOOTHING, FIT_ON_CHOICES, TELEMETRY_MISMATCH_CHOICES
from lerobot_ff.datasets.episode_fit import (
    LOOKAHEAD,
    MIN_FRAMES,
    fit_episode,
)
from lerobot_ff.datasets.errors import DatasetConversionError
from lerobot_ff.datasets.log_match import EpisodeLogs, LogMatch
from lerobot_ff.datasets.provenance import read_provenance
from lerobot_ff.datasets.source import load_source

ACTION_SPACE = "bspline"


def run(args: argparse.Namespace) -> int:
    try:
        provenance = convert_dataset(
            repo_id=args.repo_id,
            root=args.root,
            output_root=args.output_root,
            output_repo_id=args.output_repo_id,
            smoothing=args.smoothing,
            overwrite=args.overwrite,
            telemetry_from=args.telemetry_from,
            telemetry_mismatch=args.telemetry_mismatch,
            fit_on=args.fit_on,
        )
    except DatasetConversionError as error:
        print(f"lerobot-ff convert: {error}")
        return 2
    worst = max(max(episode["rms"]) for episode in provenance["episodes"].values())
    print(
        f"wrote {provenance['repo_id']} to {args.output_root}: {len(provenance['episodes'])} episodes, "
        f"fit on {provenance['fit_source']}, largest per-dimension RMS residual {worst:.3g}"
    )
    return 0


def _check_paths(root: Path, output_root: Path, overwrite: bool) -> None:
    source, output = root.resolve(), output_root.resolve()
    if output == source or output.is_relative_to(source) or source.is_relative_to(output):
        raise DatasetConversionError(
            f"output {output_root} overlaps the source {root}; choose an output folder outside the source"
        )
    if output.exists() and not overwrite:
        raise DatasetConversionError(f"output {output_root} already exists; pass --overwrite to replace it")


def convert_dataset(
    repo_id: str,
    root: str | Path | None,
    output_root: str | Path,
    output_repo_id: str | None = None,
    smoothing: float = DEFAULT_SMOOTHING,
    overwrite: bool = False,
    telemetry_from: list[str | Path] = (),
    telemetry_mismatch: str = "error",
    fit_on: str = "telemetry",
) -> dict:
    """Convert the dataset ``repo_id`` at ``root`` into the spline action space at ``output_root``.

    Returns:
        The provenance written to the output's ``meta/lerobot_ff.json`` (see :func:`read_provenance`).

    Raises:
        DatasetConversionError: before writing anything, listing what is wrong: missing or
            unnamed action feature, NaN/inf actions (episode and frame), episodes shorter than
            the spline needs, non-uniform timestamps, a corrupt or inconsistent file (info.json,
            data or meta/episodes parquet, stats.json, a telemetry .npz, the provenance sidecar), an
            output that exists (without ``overwrite``) or overlaps the source, ``smoothing`` not
            finite and > 0; and (unless ``telemetry_mismatch="actions"``) an episode whose log is
            another episode's, or a ``ur_ff`` recording's episode without a log (``telemetry_from``
            is searched too); ``fit_on`` not one of ``FIT_ON_CHOICES`` (``"actions"``: no log is
            read, every episode is fitted on its frame-rate actions).
    """
    # Here, not at the top: the writer's LeRobot dataset modules (pyarrow, HF datasets, video codecs)
    # cost 3.8 s of import (measured with -X importtime after `import lerobot_ff`), and every
    # `lerobot-ff` command imports this module for its arguments.
    from lerobot_ff.datasets.writer import write_converted

    root = Path(root) if root is not None else HF_LEROBOT_HOME / repo_id
    output_root = Path(output_root)
    output_repo_id = output_repo_id or f"{repo_id}_{ACTION_SPACE}"
    if (
        isinstance(smoothing, bool)
        or not isinstance(smoothing, int | float)
        or not (math.isfinite(smoothing) and smoothing > 0)
    ):
        raise DatasetConversionError(
            f"smoothing must be a finite number > 0, got {smoothing!r}: with the start tied at rest an "
            "unpenalised fit on frame-rate actions is an unstable recursion, and an infinite penalty "
            "leaves no fit"
        )
    if telemetry_mismatch not in TELEMETRY_MISMATCH_CHOICES:
        raise DatasetConversionError(
            f"telemetry_mismatch must be one of {TELEMETRY_MISMATCH_CHOICES}, got {telemetry_mismatch!r}"
        )
    if fit_on not in FIT_ON_CHOICES:
        raise DatasetConversionError(f"fit_on must be one of {FIT_ON_CHOICES}, got {fit_on!r}")
    _check_paths(root, output_root, overwrite)
    source = load_source(root, MIN_FRAMES)
    try:  # how ur_ff recorded the source: kept beside the new action space
        recorded = read_provenance(root) or {}
    except ValueError as error:
        raise DatasetConversionError(f"cannot convert the dataset at {root}: {error}") from error
    h = 1.0 / source.fps
    logs = EpisodeLogs(source, [Path(folder) for folder in telemetry_from])

    fits, found, problems = {}, {}, []
    for episode in tqdm(source.episodes, desc="Fitting splines", unit="episode"):
        try:
            found[episode.index] = logs.find(episode) if fit_on == "telemetry" else LogMatch()
            if found[episode.index].refused and telemetry_mismatch == "error":
                problems.append(f"episode {episode.index}: {found[episode.index].refused}")
                continue
            fits[episode.index] = fit_episode(
                episode.actions, source.action_names, source.fps, smoothing, found[episode.index].log
            )
        except ValueError as error:  # DatasetConversionError included
            problems.append(f"episode {episode.index}: {error}")
    if problems and any(match.refused for match in found.values()):
        problems.append(
            "a log is used only for the episode it was recorded with: after lerobot-edit-dataset "
            "(delete_episodes, split, merge) to a new root pass --telemetry-from <the dataset(s) it "
            "started from> (after an in-place edit <root>_old is searched by itself), or write them "
            "back once with `lerobot-ff telemetry --root <root> --telemetry-from <...>`; or "
            "--telemetry-mismatch=actions to fit those episodes on their frame-rate actions"
        )
    if problems:
        raise DatasetConversionError(f"cannot convert the dataset at {root}:\n  " + "\n  ".join(problems))

    sources = {fit.fit_source for fit in fits.values()}
    provenance = {
        "action_space": ACTION_SPACE,
        "degree": 3,
        "knot_spacing_s": h,
        "lookahead": LOOKAHEAD,
        "control_point_keys": list(POSE_KEYS),
        "repo_id": output_repo_id,
        "source_repo_id": repo_id,
        "source_root": str(root.resolve()),
        "fit_source": sources.pop() if len(sources) == 1 else "mixed",
        "smoothing": smoothing,
        "episodes": {
            str(index): {
                "fit_source": fit.fit_source,
                "smoothing": fit.smoothing,
                "rms": fit.rms.tolist(),
                "max_abs": fit.max_abs.tolist(),
                "start_pose": fit.start_pose.tolist(),
                **found[index].provenance(),
            }
            for index, fit in fits.items()
        },
        **({"recording": recorded["recording"]} if "recording" in recorded else {}),
    }
    used_logs = {index: match.path for index, match in found.items() if match.log is not None}
    write_converted(
        source, output_root, {index: fit.labels for index, fit in fits.items()}, provenance, logs=used_logs
    )
    return provenance
