"""Rerun recordings of control-rate telemetry, written headless to ``.rrd`` files; rerun loads on use.

Input is the telemetry of one or more runs (the arrays of the telemetry log,
docs/ARCHITECTURE.md: ``t`` (N,) s, ``x_d`` and ``x`` (N, 6) poses, optionally ``wrench`` and the
rest). :func:`log_telemetry` logs one run under ``prefix``, on the ``time`` timeline (s since the
run's start) and, with ``tick_timeline``, on a control-tick sequence:

- ``prefix/position/{x,y,z}/reference`` and ``.../measured``: TCP coordinates (m);
- ``prefix/tracking_error_mm``: ``|x_d - x|`` of the TCP position (mm);
- ``prefix/force_n``: ``|F|`` of the external wrench (N), when the run has one;

and with ``full=True`` also ``prefix/rotation/{rx,ry,rz}/{reference,measured}`` (rad, rotation
vector), ``prefix/velocity/{vx,vy,vz,wx,wy,wz}/{reference,measured}`` (m/s, rad/s),
``prefix/wrench/{fx,fy,fz,tx,ty,tz}`` (N, N m), ``prefix/command/{vx,..,wz}`` (the twist sent
to the driver), ``prefix/gripper/reference`` and ``prefix/limits``: a text event (warning) on each
tick where a safety limit starts acting, naming it (given the names of ``limit_flags``' bits).

:func:`log_tracking` writes a file of several runs (the sweeps' ``tracking.rrd``): each run's
:func:`log_telemetry`, ``name/phase`` text entries at the operator's phase changes, and
``world/name/reference_path`` and ``world/name/measured_path`` (static 3-D line strips) and
``world/name/tcp`` (the measured TCP as a moving point, ``POINT_RATE_HZ``).

Open a file with ``rerun FILE.rrd``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

APPLICATION_ID = "lerobot_ff"
POINT_RATE_HZ = 50.0
PATH_RATE_HZ = 100.0
REQUIRED = ("t", "x_d", "x")
TIMELINE = "time"
TICK_TIMELINE = "tick"
POSITION_AXES = ("x", "y", "z")
ROTATION_AXES = ("rx", "ry", "rz")
TWIST_AXES = ("vx", "vy", "vz", "wx", "wy", "wz")
WRENCH_AXES = ("fx", "fy", "fz", "tx", "ty", "tz")


def _check_run(name: str, run: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    missing = [key for key in REQUIRED if key not in run]
    if missing:
        raise ValueError(
            f"run {name!r} lacks {missing}; expected telemetry arrays {REQUIRED} (+ optional 'wrench')"
        )
    t = np.asarray(run["t"], dtype=float)
    x_d, x = np.asarray(run["x_d"], dtype=float), np.asarray(run["x"], dtype=float)
    if t.ndim != 1 or len(t) == 0 or x_d.shape[:1] != t.shape or x.shape[:1] != t.shape:
        raise ValueError(
            f"run {name!r}: t must be (N,) with N > 0 and x_d, x (N, 6) or (N, 3); got {t.shape}, {x_d.shape}, {x.shape}"
        )
    if x_d.shape[1] < 3 or x.shape[1] < 3:
        raise ValueError(f"run {name!r}: x_d and x need at least 3 columns (position, m)")
    for key, value in run.items():
        if key not in REQUIRED and np.ndim(value) >= 1 and len(value) != len(t):
            raise ValueError(f"run {name!r}: {key} has {len(value)} samples, t has {len(t)}")
    return t, x_d, x


def _every(t: np.ndarray, rate_hz: float) -> slice:
    period = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    return slice(None, None, max(1, round(1.0 / (rate_hz * period))))


def send_scalars(rec, entity: str, indexes: list, values: np.ndarray, name: str | None = None) -> None:
    """One scalar time series ``values`` (N,) at ``indexes`` (Rerun time columns of N rows), called
    ``name`` in plot legends."""
    # rerun loads in the functions that log (2.4 s of import, measured with -X importtime after
    # `import lerobot_ff`): the sweeps and `lerobot-ff` import this module without logging.
    import rerun as rr

    if name is not None:
        rec.log(entity, rr.SeriesLines(names=[name]), static=True)
    rec.send_columns(entity, indexes=indexes, columns=rr.Scalars.columns(scalars=np.asarray(values, float)))


def time_columns(t: np.ndarray, sequence: str | None = None) -> list:
    """Rerun index columns: ``TIMELINE`` at ``t`` (s) and, if named, a 0.. sequence timeline."""
    import rerun as rr

    columns = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))]
    if sequence is not None:
        columns.append(rr.TimeColumn(sequence, sequence=np.arange(len(t))))
    return columns


def limit_events(flags: np.ndarray, limit_names: Mapping[int, str]) -> list[tuple[int, str]]:
    """``(tick, "WORKSPACE, SPEED")`` for each tick where a limit starts acting (its bit turns on);
    ``limit_names``: bit -> name (``lerobot_ff.control.safety.Limit``'s)."""
    flags = np.asarray(flags, dtype=np.int64)
    rising = flags & ~np.concatenate([[0], flags[:-1]])
    return [
        (int(tick), ", ".join(name for bit, name in sorted(limit_names.items()) if rising[tick] & bit))
        for tick in np.flatnonzero(rising)
    ]


def log_telemetry(
    rec,
    prefix: str,
    run: Mapping[str, np.ndarray],
    full: bool = False,
    tick_timeline: bool = False,
    limit_names: Mapping[int, str] | None = None,
) -> None:
    """Log one run's telemetry under ``prefix`` (the module doc's entities) to the stream ``rec``;
    ``limit_names`` (bit -> name) names the limits of ``limit_flags`` (``full`` only)."""
    import rerun as rr

    t, x_d, x = _check_run(prefix, run)
    index = time_columns(t, TICK_TIMELINE if tick_timeline else None)
    pairs = [("position", POSITION_AXES, 0, x_d, x)]
    if full and x_d.shape[1] == 6 and x.shape[1] == 6:
        pairs.append(("rotation", ROTATION_AXES, 3, x_d, x))
    if full and "xd_d" in run and "xd" in run:
        pairs.append(("velocity", TWIST_AXES, 0, np.asarray(run["xd_d"]), np.asarray(run["xd"])))
    for quantity, axes, first, reference, measured in pairs:
        for column, axis in enumerate(axes, start=first):
            send_scalars(
                rec, f"{prefix}/{quantity}/{axis}/reference", index, reference[:, column], f"{axis} reference"
            )
            send_scalars(
                rec, f"{prefix}/{quantity}/{axis}/measured", index, measured[:, column], f"{axis} measured"
            )
    error_mm = np.linalg.norm(x_d[:, :3] - x[:, :3], axis=1) * 1e3
    send_scalars(rec, f"{prefix}/tracking_error_mm", index, error_mm, "|x_d - x| (mm)")
    if "wrench" in run:
        wrench = np.asarray(run["wrench"], dtype=float)
        send_scalars(rec, f"{prefix}/force_n", index, np.linalg.norm(wrench[:, :3], axis=1), "|F| (N)")
        if full:
            for axis, column in zip(WRENCH_AXES, wrench.T, strict=True):
                send_scalars(rec, f"{prefix}/wrench/{axis}", index, column, axis)
    if not full:
        return
    if "command" in run:
        for axis, column in zip(TWIST_AXES, np.asarray(run["command"], dtype=float).T, strict=True):
            send_scalars(rec, f"{prefix}/command/{axis}", index, column, f"{axis} command")
    if "gripper_d" in run:
        send_scalars(rec, f"{prefix}/gripper/reference", index, run["gripper_d"], "gripper reference")
    if "limit_flags" in run and limit_names:
        for tick, names in limit_events(run["limit_flags"], limit_names):
            rec.set_time(TIMELINE, duration=float(t[tick]))
            if tick_timeline:
                rec.set_time(TICK_TIMELINE, sequence=tick)
            rec.log(f"{prefix}/limits", rr.TextLog(f"limit acting: {names}", level=rr.TextLogLevel.WARN))


def open_recording(path: str | Path, application_id: str = APPLICATION_ID, recording_id: str | None = None):
    """A recording stream saving to the file ``path`` (folders made)."""
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    rec.save(path)
    return rec


def log_tracking(
    path: str | Path,
    runs: Mapping[str, Mapping[str, np.ndarray]],
    phases: Mapping[str, Sequence[tuple[float, str]]] | None = None,
    application_id: str = APPLICATION_ID,
    recording_id: str | None = None,
) -> Path:
    """Write the runs' reference vs measured trajectories to the Rerun file ``path`` (see the module
    doc); ``phases``: per run, (time s, phase name) entries; runs logged with the same
    ``recording_id`` into several files open as one recording. Returns ``path``."""
    import rerun as rr

    checked = {name: _check_run(name, run) for name, run in runs.items()}  # all validated before writing
    if not checked:
        raise ValueError("no runs to log")
    rec = open_recording(path, application_id, recording_id)
    try:
        for name, (t, x_d, x) in checked.items():
            log_telemetry(rec, name, runs[name])
            for t_phase, phase in (phases or {}).get(name, ()):
                rec.set_time(TIMELINE, duration=float(t_phase))
                rec.log(f"{name}/phase", rr.TextLog(phase))
            strip = _every(t, PATH_RATE_HZ)
            rec.log(
                f"world/{name}/reference_path",
                rr.LineStrips3D([x_d[strip, :3]], colors=[(40, 40, 40)]),
                static=True,
            )
            rec.log(
                f"world/{name}/measured_path",
                rr.LineStrips3D([x[strip, :3]], colors=[(30, 120, 220)]),
                static=True,
            )
            points = _every(t, POINT_RATE_HZ)
            rec.send_columns(
                f"world/{name}/tcp",
                indexes=[rr.TimeColumn(TIMELINE, duration=t[points])],
                columns=rr.Points3D.columns(positions=x[points, :3]),
            )
        rec.flush()
    finally:
        rec.disconnect()
    return Path(path)
