"""lerobot-ff convert uses a control-rate log only for the episode it was recorded with (issue 14)."""

import shutil

import pytest

from lerobot_ff.contracts import telemetry_path
from lerobot_ff.datasets import read_provenance
from lerobot_ff.datasets.convert import convert_dataset
from lerobot_ff.datasets.errors import DatasetConversionError
from tests.helpers.pose_datasets import episode_actions, write_reference_log

REPO_ID = "test/ur_ff_pose"
PHASES = (0.5, 1.5)  # two episodes whose paths lie centimetres apart
FRAMES = (90, 100)


def two_episodes(make_dataset, name="source", identity=True):
    """A dataset of two episodes, each with its own log (carrying its identity, or of the older format)."""
    actions = [episode_actions(frames, phase) for frames, phase in zip(FRAMES, PHASES, strict=True)]
    root = make_dataset(name, actions)
    for index, (frames, phase) in enumerate(zip(FRAMES, PHASES, strict=True)):
        write_reference_log(root, index, frames, phase, frame_action=actions[index] if identity else None)
    return root, actions


def swap_logs(root) -> None:
    """What a user does who copies an old dataset's logs into an edited one: each at the other's place."""
    first, second = telemetry_path(root, 0), telemetry_path(root, 1)
    spare = first.with_suffix(".spare")
    first.rename(spare)
    second.rename(first)
    spare.rename(second)


@pytest.mark.parametrize("identity", [True, False], ids=["identity", "older_format"])
def test_own_logs_are_used(make_dataset, tmp_path, identity):
    root, _ = two_episodes(make_dataset, identity=identity)
    convert_dataset(REPO_ID, root, tmp_path / "out")
    episodes = read_provenance(tmp_path / "out")["episodes"]
    for index in ("0", "1"):
        assert episodes[index]["fit_source"] == "telemetry"
        assert episodes[index]["telemetry_identity"] == ("frames" if identity else "reference")


@pytest.mark.parametrize(
    ("identity", "why"),
    [
        (True, r"recorded with 100 frames; the episode has 90"),
        (False, r"the log runs 3\.3\d\d s; the episode's 90 frames span 3\.000 s"),
    ],
    ids=["identity", "older_format"],
)
def test_another_episodes_log_is_refused_and_nothing_is_written(make_dataset, tmp_path, identity, why):
    root, _ = two_episodes(make_dataset, identity=identity)
    swap_logs(root)
    with pytest.raises(
        DatasetConversionError, match=rf"episode 0: .*episode_000000\.npz is not this episode's.*{why}"
    ):
        convert_dataset(REPO_ID, root, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_same_length_episodes_are_told_apart(make_dataset, tmp_path):
    """Frame count and duration agree: the actions (identity) or the reference's path (older logs) decide."""
    actions = [episode_actions(90, phase) for phase in PHASES]
    for identity in (True, False):
        root = make_dataset(f"source_{identity}", actions)
        for index, phase in enumerate(PHASES):
            write_reference_log(root, 1 - index, 90, phase, frame_action=actions[index] if identity else None)
        expected = r"frames' actions differ" if identity else r"mm away \(median over 90 frames"
        with pytest.raises(DatasetConversionError, match=rf"episode 1: .*{expected}"):
            convert_dataset(REPO_ID, root, tmp_path / f"out_{identity}")


def test_refused_episodes_can_be_fitted_on_their_actions_and_the_provenance_says_why(make_dataset, tmp_path):
    root, actions = two_episodes(make_dataset)
    swap_logs(root)
    convert_dataset(REPO_ID, root, tmp_path / "out", telemetry_mismatch="actions")
    episodes = read_provenance(tmp_path / "out")["episodes"]
    for index in ("0", "1"):
        assert episodes[index]["fit_source"] == "actions"
        assert "is not this episode's control-rate log" in episodes[index]["telemetry_refused"]


def test_fit_on_actions_reads_no_log_even_where_the_episodes_own_logs_match(make_dataset, tmp_path):
    """DART recordings log the executed reference, not the recorded action: the labels must come
    from the actions although every log is the episode's own."""
    root, _ = two_episodes(make_dataset)
    convert_dataset(REPO_ID, root, tmp_path / "out", fit_on="actions")
    provenance = read_provenance(tmp_path / "out")
    assert provenance["fit_source"] == "actions"
    for index in ("0", "1"):
        assert provenance["episodes"][index]["fit_source"] == "actions"
        assert "telemetry_log" not in provenance["episodes"][index]
    with pytest.raises(DatasetConversionError, match="fit_on must be one of"):
        convert_dataset(REPO_ID, root, tmp_path / "other", fit_on="reference")
    assert not (tmp_path / "other").exists()


def test_logs_are_found_by_content_in_the_dataset_an_edit_started_from(make_dataset, tmp_path):
    """An edited dataset (here: the old episode 1 alone, now episode 0) without logs finds its own."""
    source, actions = two_episodes(make_dataset)
    edited = make_dataset("edited", [actions[1]])
    convert_dataset(REPO_ID, edited, tmp_path / "out", telemetry_from=[source])
    episode = read_provenance(tmp_path / "out")["episodes"]["0"]
    assert episode["fit_source"] == "telemetry"
    assert episode["telemetry_log"] == str(telemetry_path(source, 1))
    # the log travels on with the converted dataset, under the episode's new index
    assert telemetry_path(tmp_path / "out", 0).read_bytes() == telemetry_path(source, 1).read_bytes()


def test_a_folder_without_the_episodes_log_is_refused(make_dataset, tmp_path):
    source, actions = two_episodes(make_dataset)
    shutil.rmtree(telemetry_path(source, 0).parent)
    write_reference_log(source, 0, FRAMES[0], PHASES[0], frame_action=actions[0])  # only episode 0's
    edited = make_dataset("edited", [actions[1]])
    with pytest.raises(DatasetConversionError, match=r"episode 0: .*none in .* matches it"):
        convert_dataset(REPO_ID, edited, tmp_path / "out", telemetry_from=[source])


def test_telemetry_writes_an_edited_datasets_own_logs_back_or_nothing(make_dataset, tmp_path):
    from lerobot_ff.datasets.attach import attach_telemetry

    source, actions = two_episodes(make_dataset)
    edited = make_dataset("edited", [actions[1], actions[0]])  # merged in the other order
    assert attach_telemetry(edited, [source]) == {0: telemetry_path(source, 1), 1: telemetry_path(source, 0)}
    for index, origin in ((0, 1), (1, 0)):
        assert telemetry_path(edited, index).read_bytes() == telemetry_path(source, origin).read_bytes()
    swap_logs(edited)  # its own files now each the other's: refused, and found again in the source
    attach_telemetry(edited, [source])
    assert telemetry_path(edited, 0).read_bytes() == telemetry_path(source, 1).read_bytes()
    alone = make_dataset("alone", [actions[1]])
    with pytest.raises(
        DatasetConversionError, match=r"episode 0: no control-rate log .* and one was asked for"
    ):
        attach_telemetry(alone)
    assert not (alone / "meta" / "ff_telemetry").exists()
