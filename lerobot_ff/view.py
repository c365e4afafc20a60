"""``lerobot-ff view ROOT``: one recorded episode in Rerun, its frames and its control-rate telemetry.

One recording on one ``time`` timeline (s since the episode's first frame; the frames' ``timestamp``
and the telemetry's ``t`` share that clock):

- the dataset's frames, also on the ``frame`` timeline: ``frames/cameras/<camera>`` (images),
  ``frames/<feature>/<name>`` for each named vector feature (``frames/action/x.pos``,
  ``frames/observation.state/x.pos``, ...);
- the 500 Hz telemetry (:func:`read_episode_telemetry`), also on the ``tick`` timeline, under
  ``telemetry/`` (:func:`lerobot_ff.viz.rerun_log.log_telemetry`: reference vs measured pose and
  twist, wrench, commanded twist, gripper, and the safety limits as text events);
- for a converted dataset (``meta/lerobot_ff.json``): ``frames/action`` holds control points;
  ``spline/<name>`` is the curve the robot tracks from them (decoded as ``ur_ff`` does, at the
  control rate) and ``frames/source_action/<name>`` the source dataset's actions the spline was
  fitted to (its provenance names where the source is);

and a blueprint: the cameras and the limit events on the left, one plot per pose coordinate (every
source of it together), rotation, velocity, wrench, commanded twist, gripper and tracking error.
``--save FILE.rrd`` writes a file (headless machines; open it with ``rerun FILE.rrd``), otherwise a
viewer is spawned.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_ff.contracts import POSE_KEYS, TELEMETRY_FRAME_FIELDS, telemetry_path
from lerobot_ff.control.safety import Limit
from lerobot_ff.datasets import read_provenance
from lerobot_ff.trajectory.reference import SplineReference
from lerobot_ff.viz.rerun_log import log_telemetry, send_scalars, time_columns

APPLICATION_ID = "lerobot_ff_view"
FRAME_TIMELINE = "frame"
BOOKKEEPING = ("timestamp", "frame_index", "episode_index", "index", "task_index")
CONTROL_RATE_HZ = 500.0  # spline decoding rate when there is no telemetry to sample at


def run(args: argparse.Namespace) -> int:
    if (
        args.save is None
        and sys.platform.startswith("linux")
        and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    ):
        print("lerobot-ff view: no display to open a viewer on; write a file with --save FILE.rrd")
        return 2
    try:
        path = view_episode(args.root, args.episode, save=args.save, repo_id=args.repo_id)
    except (FileNotFoundError, ValueError) as error:
        print(f"lerobot-ff view: {error}")
        return 2
    if path is not None:
        print(f"wrote {path} (open with: rerun {path})")
    return 0


def read_episode_telemetry(root: str | Path, episode: int) -> dict[str, np.ndarray] | None:
    """The control-rate telemetry of one episode (docs/ARCHITECTURE.md's per-tick arrays; not the
    per-frame identity), None if the dataset has none. The only place ``view`` learns where a
    dataset keeps its telemetry."""
    path = telemetry_path(root, episode)
    if not path.is_file():
        return None
    with np.load(path) as log:
        return {key: log[key] for key in log.files if key not in TELEMETRY_FRAME_FIELDS}


@dataclass
class EpisodeFrames:
    """One episode's frames: ``timestamps`` (F,) s, named vector features (F, D) and camera images
    (F, H, W, 3) uint8."""

    timestamps: np.ndarray
    vectors: dict[str, np.ndarray] = field(default_factory=dict)
    names: dict[str, list[str]] = field(default_factory=dict)
    cameras: dict[str, np.ndarray] = field(default_factory=dict)


def read_episode_frames(root: Path, episode: int, repo_id: str, cameras: bool = True) -> EpisodeFrames:
    """The frames of ``episode`` of the LeRobot dataset at ``root`` (videos decoded with pyav)."""
    # LeRobot's dataset and video modules (3.5 s and 1.8 s) and rerun (2.4 s of import, measured
    # with -X importtime after `import lerobot_ff`) load in the functions that use them: `lerobot-ff`
    # imports this module for every command.
    from lerobot.datasets import LeRobotDataset
    from lerobot.datasets.video_utils import decode_video_frames

    dataset = LeRobotDataset(repo_id, root=root, video_backend="pyav")
    if not 0 <= episode < dataset.num_episodes:
        raise ValueError(f"{root} has episodes 0..{dataset.num_episodes - 1}, not {episode}")
    meta = dataset.meta.episodes[episode]
    rows = dataset.hf_dataset.select(range(meta["dataset_from_index"], meta["dataset_to_index"]))
    frames = EpisodeFrames(timestamps=np.asarray(rows["timestamp"], dtype=float))
    for key, feature in dataset.features.items():
        if key in BOOKKEEPING or feature["dtype"] not in ("float32", "float64") or len(feature["shape"]) != 1:
            continue
        frames.vectors[key] = np.stack([np.asarray(value, dtype=float) for value in rows[key]])
        names = feature.get("names")
        frames.names[key] = list(names) if names else [str(i) for i in range(feature["shape"][0])]
    if not cameras:
        return frames
    for key in dataset.meta.video_keys:
        path = dataset.root / dataset.meta.get_video_file_path(episode, key)
        start = meta[f"videos/{key}/from_timestamp"]
        decoded = decode_video_frames(
            path,
            [float(start + t) for t in frames.timestamps],
            dataset.tolerance_s,
            "pyav",
            return_uint8=True,
        )
        frames.cameras[key.removeprefix("observation.images.")] = decoded.permute(0, 2, 3, 1).numpy()
    for key in dataset.meta.image_keys:
        images = [np.asarray(image) for image in rows[key]]
        frames.cameras[key.removeprefix("observation.images.")] = np.stack(
            [(np.moveaxis(i, 0, -1) * 255).astype(np.uint8) if i.shape[0] == 3 else i for i in images]
        )
    return frames


def decode_spline(labels: np.ndarray, start_pose: np.ndarray, fps: float, lookahead: int, t: np.ndarray):
    """``(len(t), 6)`` poses of the curve ``ur_ff`` tracks from an episode's control-point labels
    ``(F, 6)``: rest at ``start_pose``, frame ``k``'s point at ``k / fps``, sampled at ``t`` (s)."""
    reference = SplineReference(1.0 / fps, lookahead=lookahead)
    reference.reset(np.asarray(start_pose, dtype=float), 0.0)
    poses, frame = np.empty((len(t), 6)), -1
    for row, time in enumerate(t):
        while frame + 1 < len(labels) and (frame + 1) / fps <= time + 1e-9:
            frame += 1
            reference.update(frame / fps, labels[frame])
        poses[row] = reference.sample(float(time))[0]
    return poses


def blueprint(cameras: list[str]):
    """Cameras and limit events on the left, the plots of every quantity on the right."""
    import rerun.blueprint as rrb

    def plot(name: str, *contents: str):
        return rrb.TimeSeriesView(name=name, origin="/", contents=list(contents))

    per_axis = [
        plot(
            f"{axis} (m)",
            f"/telemetry/position/{axis}/**",
            f"/frames/action/{axis}.pos",
            f"/frames/observation.state/{axis}.pos",
            f"/frames/source_action/{axis}.pos",
            f"/spline/{axis}.pos",
        )
        for axis in "xyz"
    ]
    rotation = plot(
        "rotation vector (rad)",
        "/telemetry/rotation/**",
        *(f"/frames/{feature}/r{axis}.pos" for feature in ("action", "source_action") for axis in "xyz"),
        *(f"/spline/r{axis}.pos" for axis in "xyz"),
    )
    plots = rrb.Grid(
        *per_axis,
        rotation,
        plot("velocity (m/s, rad/s)", "/telemetry/velocity/**"),
        plot("wrench (N, N m)", "/telemetry/wrench/**", "/telemetry/force_n"),
        plot("commanded twist (m/s, rad/s)", "/telemetry/command/**"),
        plot("gripper (0 open, 1 closed)", "/telemetry/gripper/**", "/frames/**/gripper.pos"),
        plot("tracking error (mm)", "/telemetry/tracking_error_mm"),
    )
    left = [rrb.Spatial2DView(name=camera, origin=f"/frames/cameras/{camera}") for camera in cameras]
    left.append(rrb.TextLogView(name="safety limits", origin="/telemetry/limits"))
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Vertical(*left), plots, column_shares=[1, 3]),
        rrb.TimePanel(timeline="time"),
        collapse_panels=False,
    )


def log_frames(
    rec, frames: EpisodeFrames, prefix: str = "frames", labels: dict[str, str] | None = None
) -> None:
    """Every vector feature and camera of ``frames`` under ``prefix``; ``labels``: legend prefix per
    feature (default the feature's name)."""
    import rerun as rr

    index = time_columns(frames.timestamps, FRAME_TIMELINE)
    for key, values in frames.vectors.items():
        label = (labels or {}).get(key, key)
        for column, name in enumerate(frames.names[key]):
            send_scalars(rec, f"{prefix}/{key}/{name}", index, values[:, column], f"{label} {name}")
    for camera, images in frames.cameras.items():
        for frame, image in enumerate(images):
            rec.set_time("time", duration=float(frames.timestamps[frame]))
            rec.set_time(FRAME_TIMELINE, sequence=frame)
            rec.log(f"{prefix}/cameras/{camera}", rr.Image(image).compress(jpeg_quality=85))


@dataclass
class EpisodeData:
    """What ``view`` shows of one episode. ``spline`` (N, 6) at ``spline_t`` (N,) s: the curve of a
    converted dataset's control points; ``source_actions`` (F, D): the actions it was fitted to
    (None when the source dataset is not where the provenance says: ``source_root``)."""

    root: Path
    episode: int
    repo_id: str
    frames: EpisodeFrames
    telemetry: dict[str, np.ndarray] | None
    converted: bool = False
    spline_t: np.ndarray | None = None
    spline: np.ndarray | None = None
    source_actions: np.ndarray | None = None
    source_root: Path | None = None


def load_episode(
    root: str | Path, episode: int = 0, repo_id: str | None = None, cameras: bool = True
) -> EpisodeData:
    """Frames, telemetry and (converted dataset) spline and source actions of one episode.

    Raises:
        FileNotFoundError: ``root`` is not a LeRobot dataset. ValueError: no such episode.
    """
    root = Path(root)
    provenance = read_provenance(root)  # FileNotFoundError: not a dataset
    repo_id = repo_id or (provenance or {}).get("repo_id") or f"local/{root.name}"
    data = EpisodeData(root, episode, repo_id, read_episode_frames(root, episode, repo_id, cameras), None)
    data.telemetry = read_episode_telemetry(root, episode)
    if provenance is None or provenance.get("action_space") != "bspline":
        return data
    data.converted = True
    names = data.frames.names["action"]
    fps = 1.0 / provenance["knot_spacing_s"]
    frames = len(data.frames.timestamps)
    data.spline_t = (
        data.telemetry["t"] if data.telemetry is not None else np.arange(0, frames / fps, 1 / CONTROL_RATE_HZ)
    )
    labels = data.frames.vectors["action"][:, [names.index(key) for key in POSE_KEYS]]
    start_pose = provenance["episodes"][str(episode)]["start_pose"]
    data.spline = decode_spline(labels, start_pose, fps, provenance["lookahead"], data.spline_t)
    data.source_root = Path(provenance.get("source_root", ""))
    if (data.source_root / "meta" / "info.json").is_file():
        source = read_episode_frames(data.source_root, episode, provenance["source_repo_id"], cameras=False)
        data.source_actions = source.vectors["action"]
    return data


def view_episode(
    root: Path, episode: int = 0, save: Path | None = None, repo_id: str | None = None
) -> Path | None:
    """Log ``episode`` of the dataset at ``root`` (the module doc); returns ``save`` (None: spawned)."""
    import rerun as rr

    data = load_episode(root, episode, repo_id)
    frames = data.frames
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"{data.repo_id}/episode_{episode}")
    layout = blueprint(list(frames.cameras))
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        rec.save(save, default_blueprint=layout)
    else:
        rec.spawn(default_blueprint=layout)
    try:
        log_frames(rec, frames, labels={"action": "control point" if data.converted else "action"})
        if data.telemetry is not None:
            limit_names = {int(limit): limit.name for limit in Limit}
            log_telemetry(
                rec, "telemetry", data.telemetry, full=True, tick_timeline=True, limit_names=limit_names
            )
        if data.spline is not None:
            for column, key in enumerate(POSE_KEYS):
                send_scalars(
                    rec, f"spline/{key}", time_columns(data.spline_t), data.spline[:, column], f"spline {key}"
                )
        if data.source_actions is not None:
            source = EpisodeFrames(
                frames.timestamps,
                {"source_action": data.source_actions},
                {"source_action": frames.names["action"]},
            )
            log_frames(rec, source, labels={"source_action": "source action"})
        elif data.converted:
            message = f"source dataset not found at {data.source_root}"
            rec.log("frames/source_action", rr.TextLog(message), static=True)
        rec.flush()
    finally:
        rec.disconnect()
    return save
