"""lerobot-ff convert refuses bad input with a clear error, before writing anything."""

import json
import re

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from lerobot_ff.cli import main
from lerobot_ff.contracts import telemetry_path
from lerobot_ff.datasets import read_provenance
from lerobot_ff.datasets.convert import convert_dataset
from lerobot_ff.datasets.errors import DatasetConversionError
from tests.helpers.pose_datasets import episode_actions, tree_digest


def two_episodes() -> list[np.ndarray]:
    return [episode_actions(40, 0.0), episode_actions(45, 1.0)]


def with_bad_value(value: float, episode: int, frame: int) -> list[np.ndarray]:
    episodes = two_episodes()
    episodes[episode][frame, 4] = value
    return episodes


def drop_action_feature(root):
    info = json.loads((root / "meta/info.json").read_text())
    del info["features"]["action"]
    (root / "meta/info.json").write_text(json.dumps(info, indent=4))


def shift_timestamps(root):
    path = root / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    timestamps = table.column("timestamp").to_numpy().copy()
    episode = table.column("episode_index").to_numpy()
    frame = table.column("frame_index").to_numpy()
    timestamps[(episode == 1) & (frame >= 20)] += 0.01  # a 10 ms hiccup in episode 1 at frame 20
    column = table.schema.get_field_index("timestamp")
    pq.write_table(table.set_column(column, "timestamp", pa.array(timestamps, pa.float32())), path)


def write_telemetry(root, **arrays):
    path = telemetry_path(root, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)


def telemetry_without_x_d(root):
    write_telemetry(root, t=np.linspace(0, 1.5, 100))


def telemetry_too_short(root):
    t = np.arange(0, 0.5, 0.002)
    write_telemetry(root, t=t, x_d=np.zeros((len(t), 6)))


CASES = {
    "unnamed action": (dict(episodes=two_episodes(), action_names=None), None, r"names are None"),
    "action names without pose keys": (
        dict(episodes=two_episodes(), action_names=tuple(f"joint_{i}.pos" for i in range(7))),
        None,
        r"lack the pose keys \['x.pos', 'y.pos', 'z.pos', 'rx.pos', 'ry.pos', 'rz.pos'\]",
    ),
    "no action feature": (dict(episodes=two_episodes()), drop_action_feature, r"no 'action' feature"),
    "nan action": (
        dict(episodes=with_bad_value(np.nan, 1, 17)),
        None,
        r"episode 1: 1 frame\(s\) with NaN/inf actions, the first is frame 17",
    ),
    "inf action": (
        dict(episodes=with_bad_value(np.inf, 0, 3)),
        None,
        r"episode 0: 1 frame\(s\) with NaN/inf actions, the first is frame 3",
    ),
    "short episode": (
        dict(episodes=[episode_actions(40, 0.0), episode_actions(3, 1.0)]),
        None,
        r"episode 1: 3 frames, the spline fit needs at least 4",
    ),
    "non-uniform timestamps": (
        dict(episodes=two_episodes()),
        shift_timestamps,
        r"episode 1: non-uniform timestamps, frame 20",
    ),
    "telemetry without x_d": (
        dict(episodes=two_episodes()),
        telemetry_without_x_d,
        r"episode_000000.npz lacks the arrays \['x_d'\]",
    ),
    "telemetry not covering the episode": (
        dict(episodes=two_episodes()),
        telemetry_too_short,
        r"episode 0: .*episode_000000.npz is not this episode's control-rate log: the log runs 0.498 s; "
        r"the episode's 40 frames span 1.333 s",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_source_is_refused_and_nothing_is_written(case, make_dataset, tmp_path):
    build_kwargs, mutate, message = CASES[case]
    root = make_dataset("source", build_kwargs.pop("episodes"), **build_kwargs)
    if mutate is not None:
        mutate(root)
    digest = tree_digest(root)
    with pytest.raises(DatasetConversionError, match=message):
        convert_dataset("test/bad", root, tmp_path / "out")
    assert tree_digest(root) == digest
    assert sorted(p.name for p in tmp_path.iterdir()) == ["source"]  # no output, no staging folder


def test_problems_of_all_episodes_are_listed_at_once(make_dataset, tmp_path):
    episodes = two_episodes()
    episodes[0][5, 0] = np.nan
    episodes[1][9, 2] = np.inf
    root = make_dataset("source", episodes)
    with pytest.raises(DatasetConversionError) as error:
        convert_dataset("test/bad", root, tmp_path / "out")
    assert re.search(r"episode 0: .* frame 5", str(error.value))
    assert re.search(r"episode 1: .* frame 9", str(error.value))


def test_existing_output_needs_overwrite(make_dataset, tmp_path):
    root = make_dataset("source", two_episodes())
    output = tmp_path / "out"
    output.mkdir()
    (output / "keep.txt").write_text("precious")
    with pytest.raises(DatasetConversionError, match="already exists; pass --overwrite"):
        convert_dataset("test/src", root, output)
    assert (output / "keep.txt").read_text() == "precious"

    convert_dataset("test/src", root, output, overwrite=True)
    assert not (output / "keep.txt").exists()
    assert read_provenance(output)["action_space"] == "bspline"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "source"]


def test_output_overlapping_the_source_is_refused_even_with_overwrite(make_dataset):
    root = make_dataset("source", two_episodes())
    digest = tree_digest(root)
    for output in (root, root / "converted", root.parent):
        with pytest.raises(DatasetConversionError, match="overlaps the source"):
            convert_dataset("test/src", root, output, overwrite=True)
    assert tree_digest(root) == digest


def test_smoothing_must_be_positive(make_dataset, tmp_path):
    root = make_dataset("source", two_episodes())
    with pytest.raises(DatasetConversionError, match="smoothing must be a finite number > 0"):
        convert_dataset("test/src", root, tmp_path / "out", smoothing=0.0)


def test_missing_source_is_named(tmp_path):
    with pytest.raises(DatasetConversionError, match="no LeRobot dataset at .*meta/info.json is missing"):
        convert_dataset("test/none", tmp_path / "nowhere", tmp_path / "out")


def test_cli_reports_the_error_and_exits_2(make_dataset, tmp_path, capsys):
    root = make_dataset("source", with_bad_value(np.nan, 0, 7))
    code = main(
        ["convert", "--repo-id", "test/src", "--root", str(root), "--output-root", str(tmp_path / "out")]
    )
    assert code == 2
    assert "episode 0: 1 frame(s) with NaN/inf actions, the first is frame 7" in capsys.readouterr().out
    assert not (tmp_path / "out").exists()


# --- corrupt files: each is a DatasetConversionError naming the file and the problem -------------


def truncate(path, keep=0.5):
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])


def edit_info(root, edit):
    path = root / "meta/info.json"
    info = json.loads(path.read_text())
    edit(info)
    path.write_text(json.dumps(info, indent=4))


def valid_telemetry(root):
    t = np.arange(0, 1.4, 0.002)
    write_telemetry(root, t=t, x_d=np.tile([0.45, -0.1, 0.3, 0.0, 3.0, 0.0], (len(t), 1)))


def truncated_telemetry(root):
    valid_telemetry(root)
    truncate(telemetry_path(root, 0))


def garbage_telemetry(root):
    path = telemetry_path(root, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x80\x04 this is not a numpy file" * 20)  # starts like a pickle


def pickled_telemetry(root):
    path = telemetry_path(root, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, t=np.array([{"t": 0.0}], dtype=object), x_d=np.zeros((2, 6)))


def drop_episode_from_data(root):
    path = root / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    keep = pa.compute.equal(table.column("episode_index"), 0)
    pq.write_table(table.filter(keep), path)


def drop_timestamp_column(root):
    path = root / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    pq.write_table(table.drop_columns(["timestamp"]), path)


def declare_eight_action_columns(info):
    info["features"]["action"]["shape"] = [8]
    info["features"]["action"]["names"] = [*info["features"]["action"]["names"], "extra.pos"]


CORRUPT = {
    "truncated telemetry npz": (
        truncated_telemetry,
        r"meta/ff_telemetry/episode_000000.npz.* not a readable",
    ),
    "garbage telemetry": (garbage_telemetry, r"episode_000000.npz.* not a readable .npz"),
    "pickled telemetry": (pickled_telemetry, r"episode_000000.npz.* holds Python objects"),
    "truncated data parquet": (
        lambda root: truncate(root / "data/chunk-000/file-000.parquet"),
        r"data/chunk-000/file-000.parquet.* not a readable parquet file",
    ),
    "data parquet without timestamp": (
        drop_timestamp_column,
        r"file-000.parquet lacks the column\(s\) \['timestamp'\]",
    ),
    "info.json not JSON": (
        lambda root: (root / "meta/info.json").write_text('{"fps": 30, "features": '),
        r"meta/info.json is not valid JSON",
    ),
    "no fps": (lambda root: edit_info(root, lambda info: info.pop("fps")), r"meta/info.json has no 'fps'"),
    "fps 0": (
        lambda root: edit_info(root, lambda info: info.update(fps=0)),
        r"meta/info.json: fps is 0; expected a positive finite number",
    ),
    "fps a string": (
        lambda root: edit_info(root, lambda info: info.update(fps="30")),
        r"meta/info.json: fps is '30'; expected a positive finite number",
    ),
    "episode missing from the data": (
        drop_episode_from_data,
        r"meta/episodes lists episode\(s\) \[1\] that data/ does not hold",
    ),
    "action shape (8,) over 7 columns": (
        lambda root: edit_info(root, declare_eight_action_columns),
        r"data/chunk-000/file-000.parquet: the action column has 7 entries per frame; meta/info.json declares shape \(8,\)",
    ),
    "truncated meta/episodes": (
        lambda root: truncate(root / "meta/episodes/chunk-000/file-000.parquet"),
        r"meta/episodes/chunk-000/file-000.parquet.* not a readable parquet file",
    ),
    "stats.json not JSON": (
        lambda root: (root / "meta/stats.json").write_text("{"),
        r"meta/stats.json is not valid JSON",
    ),
}


@pytest.mark.parametrize("case", list(CORRUPT))
def test_corrupt_dataset_is_a_conversion_error_before_any_staging_copy(
    case, make_dataset, tmp_path, monkeypatch, capsys
):
    import lerobot_ff.datasets.writer as writer

    def no_staging(*args, **kwargs):
        raise AssertionError("the staging copy started before the source was validated")

    mutate, message = CORRUPT[case]
    root = make_dataset("source", two_episodes())
    mutate(root)
    digest = tree_digest(root)
    monkeypatch.setattr(writer.shutil, "copytree", no_staging)
    with pytest.raises(DatasetConversionError, match=message) as error:
        convert_dataset("test/bad", root, tmp_path / "out")
    assert "allow_pickle" not in str(error.value)
    code = main(
        ["convert", "--repo-id", "test/bad", "--root", str(root), "--output-root", str(tmp_path / "out")]
    )
    assert code == 2 and re.search(message, capsys.readouterr().out)
    assert tree_digest(root) == digest
    assert sorted(p.name for p in tmp_path.iterdir()) == ["source"]


@pytest.mark.parametrize("smoothing", [np.inf, np.nan, -1.0])
def test_smoothing_must_be_finite_and_positive(smoothing, make_dataset, tmp_path):
    root = make_dataset("source", two_episodes())
    with pytest.raises(DatasetConversionError, match=r"smoothing must be a finite number > 0, got"):
        convert_dataset("test/src", root, tmp_path / "out", smoothing=smoothing)
