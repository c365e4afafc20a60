"""The control-rate logs of a ur_ff recording through LeRobot's own dataset tools (issue 14).

A small simulated recording (tests/helpers/sim_dataset.py: ur_ff on MuJoCo through LeRobot's ``record()``,
two episodes) is edited by the installed ``lerobot-edit-dataset`` (delete_episodes to a new root
and in place, split, merge), which writes none of ``meta/ff_telemetry``; ``lerobot-ff convert``
(finding the logs by content in ``--telemetry-from`` folders and ``<root>_old``) and
``lerobot-ff telemetry`` (writing them back under the new indices) must then fit every episode on
its own log: the converted log is byte for byte the one recorded with that episode, and the fitted
curve follows the episode's own actions to the recording's tracking tolerance.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from lerobot_ff.contracts import TELEMETRY_DIR, telemetry_path
from lerobot_ff.datasets import read_provenance
from lerobot_ff.datasets.convert import convert_dataset
from lerobot_ff.datasets.errors import DatasetConversionError
from lerobot_ff.datasets.source import load_source
from lerobot_ff.datasets.telemetry import REFERENCE_TOLERANCE_M
from tests.helpers.cli import run_cli, start_cli
from tests.helpers.pose_datasets import decode_labels, episode_labels

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("dataset_tools")


def edit(workdir: Path, *args: str) -> str:
    return run_cli("lerobot-edit-dataset", *args, cwd=workdir)


@pytest.fixture(scope="module")
def edits(sim_dataset, workdir) -> dict:
    """The module's three independent lerobot-edit-dataset runs, started together (each is mostly
    LeRobot's start): the recording less its episode 0 to a new root (``deleted``) and in place in a
    copy (``in_place``), and its split into one dataset per episode (``splits``). Name -> started run."""
    in_place = workdir / "in_place"
    shutil.copytree(sim_dataset.root, in_place)
    source = (f"--repo_id={sim_dataset.repo_id}", f"--root={sim_dataset.root}")
    delete_first = ("--operation.type=delete_episodes", "--operation.episode_indices=[0]")
    runs = {
        "deleted": (
            *source,
            "--new_repo_id=local/deleted",
            f"--new_root={workdir / 'deleted'}",
            *delete_first,
        ),
        "in_place": (
            f"--repo_id={sim_dataset.repo_id}",
            f"--root={in_place}",
            f"--new_root={in_place}",
            *delete_first,
        ),
        "splits": (
            *source,
            f"--new_root={workdir / 'splits'}",
            "--operation.type=split",
            '--operation.splits={"first": [0], "second": [1]}',
        ),
    }
    return {name: start_cli("lerobot-edit-dataset", *args, cwd=workdir) for name, args in runs.items()}


def recorded_log(sim_dataset, episode: int) -> bytes:
    return telemetry_path(sim_dataset.root, episode).read_bytes()


def check_fitted_on_own_logs(root: Path, repo_id: str, origins: list[bytes], output: Path, **options) -> None:
    """Convert ``root``; episode ``i`` must be fitted on the log recorded with it (``origins[i]``)."""
    convert_dataset(repo_id, root, output, **options)
    provenance = read_provenance(output)
    source = load_source(root, 1)
    labels = episode_labels(output)
    assert [episode.index for episode in source.episodes] == list(range(len(origins)))
    for episode, origin in zip(source.episodes, origins, strict=True):
        fit = provenance["episodes"][str(episode.index)]
        assert fit["fit_source"] == "telemetry" and fit["telemetry_identity"] == "frames"
        assert telemetry_path(output, episode.index).read_bytes() == origin
        # The reference of a linear finite difference reaches frame k's target when frame k + 1 is
        # observed: the fitted curve one frame on is the episode's own action.
        pose, _ = decode_labels(labels[episode.index], np.array(fit["start_pose"]), source.fps)
        error = np.linalg.norm(pose[1:, :3] - episode.actions[:-1, :3], axis=1)
        assert error.max() < REFERENCE_TOLERANCE_M, f"episode {episode.index}: {error.max() * 1000:.2f} mm"


@pytest.fixture(scope="module")
def deleted(edits, workdir) -> Path:
    """The recording less its episode 0, by lerobot-edit-dataset to a new root (old 1 is now 0)."""
    edits["deleted"].output()
    return workdir / "deleted"


def attach(edited: Path, origin: Path, workdir: Path) -> None:
    """``lerobot-ff telemetry``: the edited dataset gets its logs back, under its own indices."""
    run_cli("lerobot-ff", "telemetry", f"--root={edited}", f"--telemetry-from={origin}", cwd=workdir)


def test_delete_episodes_to_a_new_root(sim_dataset, workdir, deleted):
    edited = workdir / "deleted_copy"
    shutil.copytree(deleted, edited)
    assert not (edited / TELEMETRY_DIR).exists()  # what LeRobot's tool writes
    with pytest.raises(
        DatasetConversionError, match=r"(?s)episode 0: no control-rate log .*--telemetry-from"
    ):
        convert_dataset("local/deleted", edited, workdir / "refused")
    origins = [recorded_log(sim_dataset, 1)]
    check_fitted_on_own_logs(
        edited, "local/deleted", origins, workdir / "deleted_bspline", telemetry_from=[sim_dataset.root]
    )
    attach(edited, sim_dataset.root, workdir)  # then it carries them on
    assert telemetry_path(edited, 0).read_bytes() == origins[0]
    check_fitted_on_own_logs(edited, "local/deleted", origins, workdir / "deleted_attached")


def test_delete_episodes_in_place_and_the_old_logs_copied_back(sim_dataset, workdir, edits):
    root = workdir / "in_place"
    edits["in_place"].output()
    backup = root.with_name(root.name + "_old")
    assert (backup / TELEMETRY_DIR).is_dir() and not (root / TELEMETRY_DIR).exists()
    origins = [recorded_log(sim_dataset, 1)]
    check_fitted_on_own_logs(root, sim_dataset.repo_id, origins, workdir / "in_place_bspline")
    # The issue's repro: the user copies the old logs back; episode_000000.npz is the old episode 0's.
    shutil.copytree(backup / TELEMETRY_DIR, root / TELEMETRY_DIR)
    check_fitted_on_own_logs(root, sim_dataset.repo_id, origins, workdir / "copied_back_bspline")
    backup.rename(workdir / "moved_away")  # without the backup to find the right one: refused
    with pytest.raises(
        DatasetConversionError, match=r"episode 0: .*episode_000000\.npz is not this episode's"
    ):
        convert_dataset(sim_dataset.repo_id, root, workdir / "copied_back_refused")
    assert not (workdir / "copied_back_refused").exists()


def test_split_then_merge_in_the_other_order(sim_dataset, workdir, edits):
    splits = workdir / "splits"
    edits["splits"].output()
    for name, episode in (("first", 0), ("second", 1)):
        check_fitted_on_own_logs(
            splits / name,
            f"{sim_dataset.repo_id}_{name}",
            [recorded_log(sim_dataset, episode)],
            workdir / f"{name}_bspline",
            telemetry_from=[sim_dataset.root],
        )
    merged = workdir / "merged"
    edit(
        workdir,
        "--new_repo_id=local/merged",
        f"--new_root={merged}",
        "--operation.type=merge",
        f"--operation.repo_ids=['{sim_dataset.repo_id}_second', '{sim_dataset.repo_id}_first']",
        f"--operation.roots=['{splits / 'second'}', '{splits / 'first'}']",
    )
    origins = [recorded_log(sim_dataset, 1), recorded_log(sim_dataset, 0)]
    check_fitted_on_own_logs(
        merged, "local/merged", origins, workdir / "merged_bspline", telemetry_from=[sim_dataset.root]
    )


# --- the hub: push_to_hub and a download to a new root ----------------------------------------------


class FakeHub:
    """The Hugging Face Hub as huggingface_hub's client sees it, on a local folder: the client's
    own ``filter_repo_objects`` decides which files an upload or a download with LeRobot's
    ``allow_patterns`` / ``ignore_patterns`` takes (the outermost SDK object is all that is fake)."""

    def __init__(self, folder: Path):
        self.folder = folder

    def install(self, monkeypatch) -> None:
        from huggingface_hub import DatasetCard, HfApi, repocard
        from lerobot.datasets import dataset_metadata, lerobot_dataset
        from lerobot.datasets.dataset_metadata import CODEBASE_VERSION

        hub = self
        refs = SimpleNamespace(branches=[], tags=[SimpleNamespace(name=CODEBASE_VERSION)])
        monkeypatch.setattr(
            HfApi,
            "create_repo",
            lambda api, repo_id, **_: hub.repo(repo_id).mkdir(parents=True, exist_ok=True),
        )
        monkeypatch.setattr(HfApi, "upload_folder", lambda api, **kwargs: hub.upload(**kwargs))
        monkeypatch.setattr(HfApi, "upload_file", lambda api, **_: None)
        monkeypatch.setattr(HfApi, "create_tag", lambda api, *args, **_: None)
        monkeypatch.setattr(HfApi, "delete_tag", lambda api, *args, **_: None)
        monkeypatch.setattr(HfApi, "list_repo_refs", lambda api, *args, **_: refs)
        monkeypatch.setattr(DatasetCard, "validate", lambda card, **_: None)
        monkeypatch.setattr(repocard, "upload_file", lambda **_: None)  # bound to the default client
        for module in (dataset_metadata, lerobot_dataset):
            monkeypatch.setattr(module, "snapshot_download", hub.download)

    def repo(self, repo_id: str) -> Path:
        return self.folder / repo_id

    @staticmethod
    def _copy(source: Path, target: Path, allow_patterns, ignore_patterns) -> None:
        from huggingface_hub.utils import filter_repo_objects

        files = [path.relative_to(source).as_posix() for path in source.rglob("*") if path.is_file()]
        for relative in filter_repo_objects(
            files, allow_patterns=allow_patterns, ignore_patterns=ignore_patterns
        ):
            (target / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source / relative, target / relative)

    def upload(self, repo_id, folder_path, allow_patterns=None, ignore_patterns=None, **_) -> None:
        from huggingface_hub.utils._paths import DEFAULT_IGNORE_PATTERNS

        ignore = [*(ignore_patterns or []), *DEFAULT_IGNORE_PATTERNS]
        self._copy(Path(folder_path), self.repo(repo_id), allow_patterns, ignore)

    def download(self, repo_id, local_dir=None, allow_patterns=None, ignore_patterns=None, **_) -> str:
        assert local_dir is not None, "the test downloads to a root it names"
        self._copy(self.repo(repo_id), Path(local_dir), allow_patterns, ignore_patterns)
        return str(local_dir)


def test_a_dataset_pushed_to_the_hub_and_downloaded_keeps_its_logs_paired(
    sim_dataset, workdir, deleted, monkeypatch
):
    from lerobot.datasets import LeRobotDataset

    FakeHub(workdir / "hub").install(monkeypatch)
    # the recording itself, and the delete_episodes edit once its logs were written back
    attach(deleted, sim_dataset.root, workdir)
    pushed = {
        sim_dataset.repo_id: (sim_dataset.root, [recorded_log(sim_dataset, 0), recorded_log(sim_dataset, 1)]),
        "local/deleted": (deleted, [recorded_log(sim_dataset, 1)]),
    }
    for index, (repo_id, (root, origins)) in enumerate(pushed.items()):
        LeRobotDataset(repo_id, root=root).push_to_hub()
        downloaded = workdir / f"downloaded_{index}"
        dataset = LeRobotDataset(repo_id, root=downloaded)
        assert dataset.num_episodes == len(origins)
        check_fitted_on_own_logs(downloaded, repo_id, origins, workdir / f"downloaded_{index}_bspline")
