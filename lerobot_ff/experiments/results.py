"""The results file of an experiment (JSON), its shards, and how shards merge.

Layout (any experiment: the sweeps here, the policy study)::

    {"experiment": name, "created": ISO time,
     "settings": {...},            # what defines the whole experiment: equal in every shard
     "shard": null | {"selection": {...}, "episodes_total": N},
     "run": {"output_dir": ..., "wall_time_s": ...} | {"shards": [...]},   # per job / per merge
     "machine": {...},
     "episodes": [{"index": i, ...}, ...],   # i: position in the whole experiment's episode list
     "summary": [...],                       # recomputed from "episodes" (by summarise)
     "traces": [{"index": i, ...}, ...]}     # optional per-episode time series

A job that runs part of an experiment (one Hydra multirun job) writes a *shard*: the same file
with ``"shard"`` saying which part and how many episodes the whole experiment has. ``merge_results``
puts shards back together: same experiment and settings, episodes and traces ordered by ``index``,
no index twice, none missing (unless allowed), the summary recomputed. The merge of a complete
set of shards equals the results of the whole experiment run in one job, except for ``created``,
``run``, ``machine`` and each episode's ``wall_time_s``.

A sweep's episodes are :meth:`EpisodeResult.to_dict` records plus ``index``; its traces are the
reference and measured TCP positions of episodes run with ``keep_telemetry``, decimated to
``TRACE_RATE_HZ``: ``{"index", "controller", "rate_hz", "stiffness_n_per_m", "mass_kg", "seed",
"t": [N] s, "x_d": [N][3] m, "x": [N][3] m, "transfer": [[start, end], ...] s}``.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Sequence
from datetime import datetime
from pathlib import Path

import numpy as np

from lerobot_ff.experiments.episode import TRANSFER_PHASE, EpisodeResult, phase_intervals
from lerobot_ff.experiments.stats import GROUP_KEYS, summarise

RESULTS_FILE = "results.json"
TRACE_RATE_HZ = 100.0
_FLAT_LIST = re.compile(r"\[[^\[\]{}\"]*\]")  # a JSON list holding no list, object or string
SWEEP_EPISODE_KEYS = (
    *GROUP_KEYS,
    "success",
    "completion_time_s",
    "transfer_rms_error_m",
    "insertion_force_peak_n",
)
"""What every episode record of a sweep holds (what the statistics and plots read)."""


def trace(result: EpisodeResult) -> dict:
    """The episode's reference and measured TCP positions at about ``TRACE_RATE_HZ``."""
    if result.telemetry is None:
        raise ValueError("the episode kept no telemetry: run it with EpisodeConfig(keep_telemetry=True)")
    log = result.telemetry
    period = float(np.median(np.diff(log["t"]))) if len(log["t"]) > 1 else 1.0
    step = max(1, round(1.0 / (TRACE_RATE_HZ * period)))
    config = result.config
    return {
        "controller": config.controller,
        "rate_hz": config.rate_hz,
        "stiffness_n_per_m": config.stiffness_n_per_m,
        "mass_kg": config.mass_kg,
        "seed": config.seed,
        "t": log["t"][::step].round(5).tolist(),
        "x_d": log["x_d"][::step, :3].round(6).tolist(),
        "x": log["x"][::step, :3].round(6).tolist(),
        "transfer": [
            list(span) for span in phase_intervals(result.phases, TRANSFER_PHASE, result.sim_time_s)
        ],
    }


def results_document(
    name: str,
    settings: dict,
    episodes: list[dict],
    summary: list[dict],
    traces: Sequence[dict] = (),
    machine: dict | None = None,
    shard: dict | None = None,
    run: dict | None = None,
) -> dict:
    """A results document (the module doc's layout); ``episodes`` and ``traces`` carry ``index``."""
    return {
        "experiment": name,
        "created": datetime.now().astimezone().isoformat(timespec="seconds"),
        "settings": settings,
        "shard": shard,
        "run": run or {},
        "machine": machine or {},
        "episodes": list(episodes),
        "summary": summary,
        "traces": list(traces),
    }


def build_results(
    name: str,
    settings: dict,
    results: Sequence[tuple[int, EpisodeResult]],
    machine: dict | None = None,
    shard: dict | None = None,
    run: dict | None = None,
) -> dict:
    """The results document of a sweep's ``(index, episode)`` pairs (in run order)."""
    episodes = [{"index": index, **result.to_dict()} for index, result in results]
    traces = [{"index": index, **trace(result)} for index, result in results if result.telemetry is not None]
    return results_document(name, settings, episodes, summarise(episodes), traces, machine, shard, run)


def write_results(document: dict, path: str | Path) -> Path:
    """``document`` as indented JSON, each list of numbers on one line (traces stay readable and small)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(document, indent=1, allow_nan=False)
    text = _FLAT_LIST.sub(lambda match: re.sub(r"\s+", "", match.group()).replace(",", ", "), text)
    path.write_text(text + "\n")
    return path


def read_results(path: str | Path, required: Sequence[str] = SWEEP_EPISODE_KEYS) -> dict:
    """Load a results file; ValueError naming what is missing or malformed. ``required``: the keys
    every episode record must hold (a sweep's by default)."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise ValueError(f"no results file at {path}") from exc
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not JSON: {exc}") from exc
    if not isinstance(document, dict) or not isinstance(document.get("episodes"), list):
        raise ValueError(
            f"{path} is not a lerobot-ff results file: expected an object with an 'episodes' list"
        )
    for index, episode in enumerate(document["episodes"]):
        missing = [key for key in required if key not in episode]
        if missing:
            raise ValueError(f"{path}: episode {index} lacks {missing}")
        if "success" in required and episode["success"] and not _finite(episode["completion_time_s"]):
            raise ValueError(f"{path}: episode {index} succeeded but has no completion_time_s")
    document.setdefault("traces", [])
    document.setdefault("settings", {})
    document.setdefault("shard", None)
    return document


def find_shards(directory: str | Path) -> list[Path]:
    """The results files in the sub-folders of ``directory`` (a Hydra multirun directory holds one
    per job: ``<dir>/<job number>/results.json``), in job order; not ``directory``'s own."""
    directory = Path(directory)
    found = [path for path in directory.rglob(RESULTS_FILE) if path.parent != directory]
    return sorted(found, key=lambda path: [_natural(part) for part in path.relative_to(directory).parts])


def merge_results(
    documents: Sequence[dict],
    summary_of: Callable[[list[dict]], list[dict]] = summarise,
    sources: Sequence[str | Path] | None = None,
    allow_incomplete: bool = False,
) -> dict:
    """One document from the shards ``documents`` of one experiment (module doc), its summary by
    ``summary_of`` (a sweep's :func:`~lerobot_ff.experiments.stats.summarise` by default); ``sources``
    names them in errors (default: their position). ValueError, naming the shards, when they
    belong to different experiments or settings, repeat an episode index, or (unless
    ``allow_incomplete``) leave episodes of the experiment out."""
    if not documents:
        raise ValueError("no results to merge")
    names = (
        [str(source) for source in sources]
        if sources is not None
        else [f"shard {i}" for i in range(len(documents))]
    )
    first = documents[0]
    for name, document in zip(names[1:], documents[1:], strict=True):
        if document.get("experiment") != first.get("experiment"):
            raise ValueError(
                f"{name} is experiment {document.get('experiment')!r}, {names[0]} is {first.get('experiment')!r}"
            )
        differing = sorted(
            key
            for key in set(document.get("settings", {})) | set(first.get("settings", {}))
            if document["settings"].get(key) != first["settings"].get(key)
        )
        if differing:
            raise ValueError(
                f"{name} and {names[0]} are not shards of one experiment: their settings differ in {differing}"
            )
    owner: dict[int, str] = {}
    episodes = []
    for name, document in zip(names, documents, strict=True):
        for episode in document["episodes"]:
            if "index" not in episode:
                raise ValueError(f"{name}: an episode has no 'index' (written before shards existed?)")
            if episode["index"] in owner:
                raise ValueError(
                    f"episode {episode['index']} is in both {owner[episode['index']]} and {name}"
                )
            owner[episode["index"]] = name
            episodes.append(episode)
    totals = {doc["shard"]["episodes_total"] for doc in documents if doc.get("shard")}
    if len(totals) > 1:
        raise ValueError(f"the shards disagree on the experiment's episode count: {sorted(totals)}")
    total = totals.pop() if totals else len(episodes)
    missing = sorted(set(range(total)) - set(owner))
    if missing and not allow_incomplete:
        raise ValueError(
            f"{len(missing)} of the experiment's {total} episodes are in no shard (indices "
            f"{_ranges(missing)}): a job failed or is still running (merge what is there: allow_incomplete, lerobot-ff report --allow-incomplete)"
        )
    episodes.sort(key=lambda episode: episode["index"])
    traces = sorted((tr for doc in documents for tr in doc.get("traces", [])), key=lambda tr: tr["index"])
    run = {
        "shards": [
            {"source": name, "selection": (doc.get("shard") or {}).get("selection"), **doc.get("run", {})}
            for name, doc in zip(names, documents, strict=True)
        ],
        "episodes_missing": len(missing),
    }
    return results_document(
        first.get("experiment", ""),
        first.get("settings", {}),
        episodes,
        summary_of(episodes),
        traces,
        first.get("machine"),
        None,
        run,
    )


def load_results(
    path: str | Path,
    required: Sequence[str] = SWEEP_EPISODE_KEYS,
    summary_of: Callable[[list[dict]], list[dict]] = summarise,
    allow_incomplete: bool = False,
) -> tuple[dict, list[Path]]:
    """A results file, or the merge of the shards below a directory (:func:`find_shards`; a
    directory without shards: its own ``results.json``), the summary recomputed by ``summary_of``.
    Returns the document and the files read."""
    path = Path(path)
    shards = find_shards(path) if path.is_dir() else []
    if shards:
        documents = [read_results(shard, required) for shard in shards]
        return merge_results(documents, summary_of, shards, allow_incomplete), shards
    path = path / RESULTS_FILE if path.is_dir() else path
    document = read_results(path, required)
    document["summary"] = summary_of(document["episodes"])  # whatever the file says
    return document, [path]


def _finite(value) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)


def _natural(part: str) -> tuple:
    return (0, int(part), "") if part.isdigit() else (1, 0, part)


def _ranges(indices: list[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"0-2, 5"``."""
    spans, start, previous = [], indices[0], indices[0]
    for current in indices[1:]:
        if current != previous + 1:
            spans.append((start, previous))
            start = current
        previous = current
    spans.append((start, previous))
    return ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in spans)
