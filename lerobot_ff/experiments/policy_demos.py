"""The policy study's demonstrations: the scripted operator recorded through LeRobot's ``record()``.

One trial per episode: each episode is its own ``record()`` call (the first creates the dataset,
the next ones ``resume`` it), so every episode starts from ``reset_scene(seed)`` with the robot at
home, as the rollouts do. The robot is ``ur_ff`` on the lock-step MuJoCo backend with
``sim_environment_state`` (the cube's pose, stored in ``observation.state`` by ``record()`` and
split into ``observation.environment_state`` afterwards by
:func:`lerobot_ff.datasets.environment_state.split_environment_state`).

Which seeds: a demonstration is worth recording only if the operator succeeds with both
controllers. :func:`screen_seeds` runs each candidate seed once per controller with
:func:`~lerobot_ff.experiments.episode.run_episode` (seconds of CPU) and keeps the seeds where
both succeeded; the episode then lasts until ``tail_s`` after the slower of the two completions
(``record()`` runs an episode for a fixed time, paced by the wall clock), so the demonstration
ends shortly after the cube went through the hole instead of showing the operator going after it
again.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from lerobot_ff.contracts import TELEMETRY_DIR, read_provenance_file, write_provenance_file
from lerobot_ff.experiments.episode import CONTROLLERS, EpisodeConfig, controller_robot_config, run_episode
from lerobot_ff.experiments.recording import MAX_STRETCH, record_config, record_exactly, stderr_to
from lerobot_ff.robots.ur_ff.recording import settings_of


@dataclass(frozen=True)
class Demonstration:
    """One trial to record: the scene and operator ``seed`` and how long to record it (s)."""

    seed: int
    duration_s: float


def screen_seeds(
    candidates: Sequence[int],
    controllers: Sequence[str],
    wanted: int,
    rate_hz: float,
    stiffness_n_per_m: float,
    mass_kg: float,
    timeout_s: float,
    tail_s: float,
    max_duration_s: float | None = None,
    progress: bool = True,
    operator: dict | None = None,
) -> list[Demonstration]:
    """The first ``wanted`` seeds of ``candidates`` where the scripted operator succeeds with every
    controller of ``controllers``, each with its recording time (s): the slowest completion plus
    ``tail_s``, at most ``max_duration_s`` (a smoke run's cut), rounded up to a whole frame;
    ``operator``: other ``FfScriptedConfig`` fields. ValueError when fewer seeds qualify."""
    import sys

    from tqdm import tqdm

    chosen: list[Demonstration] = []
    bar = tqdm(total=wanted, desc="Screening demo seeds", unit="seed", disable=not progress, file=sys.stdout)
    with bar:
        for seed in candidates:
            results = [
                run_episode(
                    EpisodeConfig(
                        controller=controller,
                        rate_hz=rate_hz,
                        stiffness_n_per_m=stiffness_n_per_m,
                        mass_kg=mass_kg,
                        seed=seed,
                        timeout_s=timeout_s,
                        operator=dict(operator or {}),
                    )
                )
                for controller in controllers
            ]
            if all(result.success for result in results):
                duration = max(result.completion_time_s for result in results) + tail_s
                frames = math.ceil(min(duration, max_duration_s or duration) * rate_hz)
                chosen.append(Demonstration(seed=int(seed), duration_s=frames / rate_hz))
                bar.update()
                if len(chosen) == wanted:
                    return chosen
    raise ValueError(
        f"only {len(chosen)} of {len(candidates)} candidate seeds succeed with {list(controllers)}; "
        f"{wanted} demonstrations were asked for"
    )


def demonstration_config(
    root: Path,
    repo_id: str,
    controller: str,
    demonstration: Demonstration,
    rate_hz: float,
    stiffness_n_per_m: float,
    mass_kg: float,
    resume: bool,
    operator: dict | None = None,
    observation: dict | None = None,
):
    """lerobot-record's configuration (:func:`~lerobot_ff.experiments.recording.record_config`) of
    one demonstration: ``ur_ff`` (MuJoCo, lock-step, the environment state on, no cameras) with
    ``controller``'s reference mode, ``ff_scripted``, no video; ``observation``: more ``UrFfConfig``
    observation options (``observe_wrench``, ``observe_reference``, ``sim_environment_frame``)."""
    from lerobot_ff.teleoperators.ff_scripted import FfScriptedConfig

    mode = CONTROLLERS[controller]
    robot = controller_robot_config(
        controller,
        rate_hz,
        stiffness_n_per_m,
        mass_kg,
        demonstration.seed,
        sim_environment_state=True,
        telemetry_dir=str(root / TELEMETRY_DIR),
        id="policy_study",
        **(observation or {}),
    )
    teleop = FfScriptedConfig(
        rate_hz=rate_hz,
        action_space=mode.action_space,
        seed=demonstration.seed,
        id="policy_study",
        **(operator or {}),
    )
    return record_config(
        root,
        repo_id,
        robot,
        teleop,
        episodes=1,
        episode_time_s=demonstration.duration_s,
        video=False,
        resume=resume,
    )


def record_demonstrations(
    root: Path,
    repo_id: str,
    controller: str,
    demonstrations: Sequence[Demonstration],
    rate_hz: float,
    stiffness_n_per_m: float,
    mass_kg: float,
    log: Path,
    progress: bool = True,
    bar_position: int = 0,
    attempts: int = 3,
    operator: dict | None = None,
    observation: dict | None = None,
) -> list[dict]:
    """Record ``demonstrations`` into a new dataset at ``root`` with ``controller`` (a key of
    :data:`CONTROLLERS` whose action space is pose targets); what LeRobot prints goes to ``log``.

    Each episode ends after its frames (:func:`~lerobot_ff.experiments.recording.record_exactly`:
    the same demonstrations make the same dataset), and each demonstration is recorded into a
    dataset of its own, re-recorded (up to ``attempts`` times) while it comes out short (a CPU too
    busy to keep up with real time), each time with more wall time (by the shortfall, at most
    ``MAX_STRETCH`` s per s; kept for the next ones). The parts are joined by LeRobot's
    ``aggregate_datasets``, each part's telemetry renamed to its episode index.
    Returns one ``{"seed", "frames", "frames_wanted", "attempts"}`` per demonstration."""
    import sys

    from lerobot.datasets.aggregate import aggregate_datasets
    from tqdm import tqdm

    from lerobot_ff.contracts import telemetry_path
    from lerobot_ff.teleoperators.ff_scripted import FfScriptedConfig

    if CONTROLLERS[controller].action_space != "pose":
        raise ValueError(f"demonstrations are recorded as pose targets; {controller!r} sends control points")
    if round(rate_hz) != rate_hz:  # before anything at root is removed
        raise ValueError(f"a dataset's fps is an integer, got rate_hz = {rate_hz}")
    parts = root.parent / f".{root.name}.parts"
    for folder in (root, parts):
        if folder.exists():
            shutil.rmtree(folder)
    report, roots = [], []
    processors = {}
    if FfScriptedConfig(**(operator or {})).dart_noise_m > 0:  # the robot executes the DART offsets
        from lerobot_ff.teleoperators.ff_scripted.processor import executed_action_processor

        processors["robot_action_processor"] = executed_action_processor()
    bar = tqdm(
        total=sum(round(demo.duration_s * rate_hz) for demo in demonstrations),
        desc=f"Recording {controller}",
        unit="frame",
        disable=not progress,
        file=sys.stdout,  # standard error goes to the log
        position=bar_position,
    )
    stretch = 1.0  # wall time record() gets per second of demonstration, learnt from short attempts
    with bar, stderr_to(log):
        for number, demonstration in enumerate(demonstrations):
            wanted = round(demonstration.duration_s * rate_hz)
            part = parts / f"{number:05d}"
            for attempt in range(1, attempts + 1):  # noqa: B007 (reported after the loop)
                if part.exists():
                    shutil.rmtree(part)
                config = demonstration_config(
                    part,
                    repo_id,
                    controller,
                    demonstration,
                    rate_hz,
                    stiffness_n_per_m,
                    mass_kg,
                    False,
                    operator,
                    observation,
                )
                frames = record_exactly(config, stretch, **processors).meta.total_frames
                if frames >= wanted:
                    break
                # the wall time per simulated second this attempt needed, 10 % spare, for the next one
                stretch = min(MAX_STRETCH, stretch * 1.1 * wanted / max(frames, 1))
            report.append(
                {
                    "seed": demonstration.seed,
                    "frames": frames,
                    "frames_wanted": wanted,
                    "attempts": attempt,
                    "wall_per_sim_s": stretch,
                }
            )
            roots.append(part)
            bar.update(wanted)
        aggregate_datasets([repo_id] * len(roots), repo_id, roots=roots, aggr_root=root)
    for number, part in enumerate(roots):
        telemetry_path(root, number).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(telemetry_path(part, 0), telemetry_path(root, number))
    join_provenance(roots, root)
    shutil.rmtree(parts)
    return report


def join_provenance(parts: Sequence[Path], root: Path) -> None:
    """Write the joined dataset's provenance sidecar from its one-episode parts' (``aggregate_datasets``
    does not carry it): the parts' common recording, its episodes renumbered as they were joined.
    ValueError if the parts were recorded differently."""
    provenances = [read_provenance_file(part) for part in parts]
    if not provenances or any(p is None or "recording" not in p for p in provenances):
        raise ValueError(f"every part of {root} must carry ur_ff's recording provenance")
    first = provenances[0]
    settings = settings_of(first["recording"])
    differing = [
        str(part)
        for part, p in zip(parts, provenances, strict=True)
        if settings_of(p["recording"]) != settings or p.get("action_space") != first.get("action_space")
    ]
    if differing:
        raise ValueError(f"the parts of {root} were recorded with different settings: {differing}")
    joined = {**first, "recording": {**settings, "episodes": list(range(len(parts)))}}
    write_provenance_file(root, joined)
