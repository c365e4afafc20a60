"""`lerobot-ff view`: a recorded episode and a converted one written headless to .rrd and read back."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_ff.cli import main as cli_main
from lerobot_ff.view import read_episode_telemetry
from tests.viz.rrd import entities, read_column, read_scalars

slow = pytest.mark.slow  # records a dataset in simulation (once per session)


def frame_count(dataset_root, episode: int) -> int:
    import pyarrow.parquet as pq

    table = pq.read_table(sorted((dataset_root / "data").rglob("*.parquet"))[0], columns=["episode_index"])
    return int(np.sum(np.asarray(table["episode_index"]) == episode))


def blueprint_names(path) -> set[str]:
    """Display names of the views in the file's blueprint."""
    import rerun.experimental as rx

    reader = rx.RrdReader(str(path))
    (blueprint,) = reader.blueprints()
    names = set()
    for chunk in reader.store(store=blueprint).stream().to_chunks():
        batch = chunk.to_record_batch()
        if "ViewBlueprint:display_name" in batch.schema.names:
            names.update(str(v) for v in batch.column("ViewBlueprint:display_name").to_pylist() for v in v)
    return names


@slow
def test_a_recorded_episode_holds_its_frames_and_its_telemetry(sim_dataset, tmp_path, capsys):
    path = tmp_path / "episode1.rrd"
    assert cli_main(["view", str(sim_dataset.root), "--episode", "1", "--save", str(path)]) == 0
    assert f"wrote {path}" in capsys.readouterr().out
    frames = frame_count(sim_dataset.root, 1)
    log = read_episode_telemetry(sim_dataset.root, 1)
    found = entities(path)
    # Frames on the frame clock: one image and one action/state sample per frame, at k / fps.
    image_times, _ = read_column(path, "/frames/cameras/front", component="EncodedImage:media_type")
    np.testing.assert_allclose(image_times, np.arange(frames) / sim_dataset.fps, atol=1e-6)
    frame_ticks, _ = read_column(path, "/frames/action/x.pos", timeline="frame")
    np.testing.assert_array_equal(frame_ticks, np.arange(frames))
    assert "/frames/observation.state/gripper.pos" in found
    # Telemetry on the control clock: every tick, the same time axis, the same values as the file.
    t, reference = read_scalars(path, "/telemetry/position/x/reference")
    np.testing.assert_allclose(t, log["t"], atol=1e-6)
    np.testing.assert_allclose(reference, log["x_d"][:, 0])
    for entity in ("/telemetry/velocity/vx/measured", "/telemetry/wrench/fz", "/telemetry/command/wz"):
        assert len(read_scalars(path, entity)[1]) == len(log["t"])
    onsets = np.flatnonzero(log["limit_flags"] & ~np.concatenate([[0], log["limit_flags"][:-1]]))
    assert len(read_column(path, "/telemetry/limits", component="TextLog:text")[1]) == len(onsets)
    assert not any(entity.startswith("/spline") for entity in found)  # pose actions: no spline
    assert {"front", "x (m)", "rotation vector (rad)", "wrench (N, N m)", "safety limits"} <= blueprint_names(
        path
    )


@slow
def test_a_converted_episode_shows_the_spline_beside_the_source_actions(sim_dataset, tmp_path):
    from lerobot_ff.datasets import read_provenance

    path = tmp_path / "bspline.rrd"
    assert cli_main(["view", str(sim_dataset.bspline_root), "--save", str(path)]) == 0
    frames = frame_count(sim_dataset.bspline_root, 0)
    log = read_episode_telemetry(sim_dataset.bspline_root, 0)
    _, points = read_scalars(path, "/frames/action/x.pos")  # the control points
    _, source = read_scalars(path, "/frames/source_action/x.pos")  # the recording's pose actions
    assert len(points) == len(source) == frames
    assert np.abs(points - source).max() > 1e-4  # m: control points are not the poses
    t, spline = read_scalars(path, "/spline/x.pos")
    np.testing.assert_allclose(t, log["t"], atol=1e-6)
    # The decoded curve is the fit of the reference the robot tracked (fitted on this telemetry).
    worst = read_provenance(sim_dataset.bspline_root)["episodes"]["0"]["max_abs"][0]
    inside = t <= (frames - 1) / sim_dataset.fps
    assert np.abs(spline[inside] - log["x_d"][inside, 0]).max() <= worst + 1e-6


@slow
def test_view_refuses_what_is_not_an_episode(sim_dataset, tmp_path, capsys):
    assert cli_main(["view", str(tmp_path), "--save", str(tmp_path / "x.rrd")]) == 2
    assert "no LeRobot dataset" in capsys.readouterr().out
    assert cli_main(["view", str(sim_dataset.root), "--episode", "7", "--save", str(tmp_path / "x.rrd")]) == 2
    assert "has episodes 0..1, not 7" in capsys.readouterr().out
    assert not (tmp_path / "x.rrd").exists()


def test_view_without_a_display_asks_for_save(monkeypatch, tmp_path, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli_main(["view", str(tmp_path)]) == 2
    assert "--save FILE.rrd" in capsys.readouterr().out
