"""Rerun recordings written headless: what goes in comes back out of the .rrd file."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_ff.viz import log_tracking
from tests.viz.rrd import read_scalars

rx = pytest.importorskip("rerun.experimental")


def telemetry(n: int = 500, lag_m: float = 0.01) -> dict[str, np.ndarray]:
    """A 1 s move along x at 500 Hz; the measured pose trails the reference by ``lag_m`` m in x."""
    t = np.arange(n) * 0.002
    x_d = np.zeros((n, 6))
    x_d[:, 0] = 0.3 * t
    x_d[:, 3] = np.pi
    x = x_d.copy()
    x[:, 0] -= lag_m
    wrench = np.zeros((n, 6))
    wrench[:, 2] = 3.0
    return {"t": t, "x_d": x_d, "x": x, "wrench": wrench}


def test_reference_measured_error_and_force_round_trip(tmp_path):
    runs = {"finite_difference": telemetry(lag_m=0.01), "position": telemetry(lag_m=0.05)}
    path = log_tracking(tmp_path / "sub" / "tracking.rrd", runs, phases={"position": [(0.0, "approach")]})
    assert path.exists() and path.stat().st_size > 0
    for name, run in runs.items():
        t, reference = read_scalars(path, f"/{name}/position/x/reference")
        np.testing.assert_allclose(t, run["t"], atol=1e-9)
        np.testing.assert_allclose(reference, run["x_d"][:, 0])
        _, measured = read_scalars(path, f"/{name}/position/x/measured")
        np.testing.assert_allclose(measured, run["x"][:, 0])
        _, force = read_scalars(path, f"/{name}/force_n")
        np.testing.assert_allclose(force, 3.0)
    _, error = read_scalars(path, "/position/tracking_error_mm")
    np.testing.assert_allclose(error, 50.0)
    summary = rx.RrdReader(str(path)).store().summary()
    assert "/world/position/reference_path" in summary and "/world/position/measured_path" in summary
    assert "/world/finite_difference/tcp" in summary and "/position/phase" in summary
    assert "/finite_difference/phase" not in summary


def test_bad_runs_are_refused_before_anything_is_written(tmp_path):
    path = tmp_path / "bad.rrd"
    good = telemetry()
    with pytest.raises(ValueError, match="lacks \\['x'\\]"):
        log_tracking(path, {"good": good, "bad": {"t": good["t"], "x_d": good["x_d"]}})
    with pytest.raises(ValueError, match="must be \\(N,\\)"):
        log_tracking(path, {"short": {**good, "x": good["x"][:10]}})
    with pytest.raises(ValueError, match="no runs"):
        log_tracking(path, {})
    assert not path.exists()


def test_full_telemetry_logs_every_array_and_one_event_per_limit_onset(tmp_path):
    from lerobot_ff.viz.rerun_log import log_telemetry, open_recording
    from tests.viz.rrd import entities, read_column

    run = telemetry(n=100)
    n = len(run["t"])
    run |= {
        "xd_d": np.tile([0.3, 0, 0, 0, 0, 0], (n, 1)),
        "xd": np.tile([0.29, 0, 0, 0, 0, 0], (n, 1)),
        "command": np.tile([0.31, 0, 0, 0, 0, 0], (n, 1)),
        "gripper_d": np.linspace(0, 1, n),
        "limit_flags": np.zeros(n, dtype=np.int64),
    }
    run["limit_flags"][10:20] = 4  # SPEED acts for 10 ticks: one event at tick 10
    run["limit_flags"][15:30] |= 2  # WORKSPACE starts at 15 while SPEED still acts: one more event
    path = tmp_path / "full.rrd"
    rec = open_recording(path)
    log_telemetry(
        rec, "telemetry", run, full=True, tick_timeline=True, limit_names={2: "WORKSPACE", 4: "SPEED"}
    )
    rec.flush()
    rec.disconnect()
    found = entities(path)
    for entity in (
        "/telemetry/rotation/rx/reference",
        "/telemetry/velocity/wz/measured",
        "/telemetry/wrench/fz",
        "/telemetry/command/vx",
        "/telemetry/gripper/reference",
    ):
        assert entity in found
    _, vx = read_scalars(path, "/telemetry/velocity/vx/measured")
    np.testing.assert_allclose(vx, 0.29)
    ticks, _ = read_column(path, "/telemetry/command/vx", timeline="tick")
    np.testing.assert_array_equal(ticks, np.arange(n))
    times, texts = read_column(path, "/telemetry/limits", component="TextLog:text")
    assert list(texts) == ["limit acting: SPEED", "limit acting: WORKSPACE"]
    np.testing.assert_allclose(times, run["t"][[10, 15]])
