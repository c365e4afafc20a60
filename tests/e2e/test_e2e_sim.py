"""The stock LeRobot CLIs end to end on the simulation, run as a user runs them.

lerobot-record (ur_ff on MuJoCo in real time, the ff_scripted operator) -> lerobot-train (a tiny
ACT on the CPU) -> lerobot-eval (env ff_cube_in_hole); lerobot-ff convert -> lerobot-train on the
spline action space; lerobot-rollout and lerobot-teleoperate on ur_ff. Each CLI runs as a
subprocess of the installed console script with the configs in configs/lerobot/ and only the
overrides a small test needs (short episodes, 96x72 cameras, a few training steps). One recording
is shared by the whole module.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

from lerobot_ff.contracts import ACTION_KEYS, read_policy_provenance
from tests.helpers.cli import CONFIGS, run_cli, start_cli
from tests.helpers.tiny_act_cli import TINY_ACT

pytestmark = pytest.mark.slow

RECORD_CONFIG = yaml.safe_load((CONFIGS / "sim_record.yaml").read_text())
FPS = RECORD_CONFIG["dataset"]["fps"]  # Hz: frames, actions and operator targets
CONTROL_RATE_HZ = 500.0  # ur_ff's default control rate
REPO_ID = "local/ff_sim"
EPISODES = 2
EPISODE_S = 4
STREAMING_EPISODE_S = 2
CAMERAS = ("front", "wrist")
WIDTH, HEIGHT = 96, 72  # px
SIM_CAMERAS = "--robot.sim_cameras={" + ", ".join(f"{c}: [{WIDTH}, {HEIGHT}]" for c in CAMERAS) + "}"
TRAIN_STEPS = 5
EVAL_STEPS = 20


@dataclass(frozen=True)
class Recording:
    root: Path
    output: str


def load_dataset(root: Path, repo_id: str = REPO_ID):
    from lerobot.datasets import LeRobotDataset

    return LeRobotDataset(repo_id, root=root, video_backend="pyav")


def episode_columns(dataset, episode: int) -> dict[str, np.ndarray]:
    """timestamp (F,), observation.state (F, 7) and action (F, 7) of one episode."""
    meta = dataset.meta.episodes[episode]
    rows = dataset.hf_dataset.select(range(meta["dataset_from_index"], meta["dataset_to_index"]))
    return {
        key: np.stack([np.asarray(value, dtype=float) for value in rows[key]])
        for key in ("timestamp", "observation.state", "action")
    }


def start_train(dataset_root: Path, output_dir: Path, workdir: Path, repo_id: str = REPO_ID):
    """lerobot-train of the tiny ACT on a dataset, started (``.output()`` waits)."""
    return start_cli(
        "lerobot-train",
        f"--config_path={CONFIGS / 'sim_train_act.yaml'}",
        f"--dataset.repo_id={repo_id}",
        f"--dataset.root={dataset_root}",
        f"--output_dir={output_dir}",
        f"--steps={TRAIN_STEPS}",
        f"--save_freq={TRAIN_STEPS}",
        *TINY_ACT,
        cwd=workdir,
        threads=1,  # two trainings overlap (``trainings``): with two threads each they stall each other
    )


def pretrained_model(output_dir: Path) -> Path:
    return output_dir / "checkpoints" / "last" / "pretrained_model"


def run_log(directory: Path, keys: tuple[str, ...]) -> list[np.ndarray]:
    """Arrays ``keys`` of the one log ur_ff keeps of a connection that recorded no episode."""
    paths = sorted(directory.iterdir())
    assert [path.name.startswith("run_") for path in paths] == [True], f"expected one run_*.npz: {paths}"
    with np.load(paths[0]) as log:
        return [log[key] for key in keys]


def check_episode_logs(folder: Path, dataset_root: Path, episodes: int, episode_s: float) -> None:
    """The robot's telemetry (docs/ARCHITECTURE.md) maps onto the dataset's episodes: one file each,
    on the episode's clock, covering every frame and nothing after the episode, and measuring what
    the observations saw."""
    logs = sorted(folder.glob("*.npz"))
    dataset = load_dataset(dataset_root)
    assert dataset.num_episodes == episodes
    assert [log.name for log in logs] == [f"episode_{index:06d}.npz" for index in range(episodes)]
    for episode, path in enumerate(logs):
        columns = episode_columns(dataset, episode)
        frames_t = columns["timestamp"]
        with np.load(path) as log:
            assert {"t", "x_d", "xd_d", "xdd_d", "x", "xd", "wrench", "command", "limit_flags"} <= set(
                log.files
            )
            t, x, xd_d = log["t"], log["x"], log["xd_d"]
        assert np.median(np.diff(t)) == pytest.approx(1 / CONTROL_RATE_HZ, rel=1e-3)
        assert t[0] <= 1 / CONTROL_RATE_HZ
        # Simulated time kept up with the wall clock of the record loop (lerobot-ff convert needs it).
        assert t[-1] >= frames_t[-1] - 0.5 / FPS, f"episode {episode}: log ends at {t[-1]:.3f} s"
        # It ends one frame period after the episode's last frame (simulated time never runs ahead).
        assert t[-1] < episode_s + 1 / FPS, f"episode {episode}: log ends at {t[-1]:.3f} s"
        # Every later frame's observation is a state of the log (the latest tick's), and never seen
        # before its frame's timestamp: the log runs on the episode's clock. (Frames lag their
        # timestamps when the record loop falls behind, say for a stall under load; never lead them.)
        for frame, state in enumerate(columns["observation.state"][1:, :3], start=1):
            seen = np.flatnonzero(np.linalg.norm(x[:, :3] - state, axis=1) < 1e-5)
            assert len(seen), f"episode {episode}: the observation of frame {frame} is not in the log"
            assert t[seen[-1]] >= frames_t[frame] - 1 / FPS, f"episode {episode}: frame {frame} early"
        assert np.abs(xd_d[:, :3]).max() > 0.01  # m/s: the reference carried velocity feedforward


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("e2e")


@pytest.fixture(scope="module")
def recording(workdir) -> Recording:
    root = workdir / "datasets" / "ff_sim"
    output = run_cli(
        "lerobot-record",
        f"--config_path={CONFIGS / 'sim_record.yaml'}",
        f"--dataset.repo_id={REPO_ID}",
        f"--dataset.root={root}",
        f"--dataset.num_episodes={EPISODES}",
        f"--dataset.episode_time_s={EPISODE_S}",
        "--robot.sim_seed=0",
        SIM_CAMERAS,
        cwd=workdir,
    )
    return Recording(root, output)


@pytest.fixture(scope="module")
def trainings(recording, workdir) -> dict:
    """The pose training, the conversion and the spline training of the recording, overlapped (each
    CLI is mostly its start): the conversion runs while the pose policy trains, then the spline
    policy trains. ``{"pose": started, "spline": started, "converted": (root, output)}``."""
    pose = start_train(recording.root, workdir / "train" / "act", workdir)
    root = workdir / "datasets" / "ff_sim_bspline"
    output = run_cli(
        "lerobot-ff",
        "convert",
        f"--repo-id={REPO_ID}",
        f"--root={recording.root}",
        f"--output-root={root}",
        cwd=workdir,
    )
    spline = start_train(root, workdir / "train" / "act_bspline", workdir, repo_id=f"{REPO_ID}_bspline")
    return {"pose": pose, "spline": spline, "converted": (root, output)}


@pytest.fixture(scope="module")
def checkpoint(trainings, workdir) -> tuple[Path, str]:
    output = trainings["pose"].output()
    return pretrained_model(workdir / "train" / "act"), output


@pytest.fixture(scope="module")
def converted(trainings) -> tuple[Path, str]:
    return trainings["converted"]


# --- lerobot-record ------------------------------------------------------------------------------


def test_record_writes_a_lerobot_dataset_in_ur_ff_keys(recording):
    dataset = load_dataset(recording.root)
    assert dataset.meta.robot_type == "ur_ff"
    assert dataset.num_episodes == EPISODES
    assert dataset.fps == FPS
    for key in ("action", "observation.state"):
        assert dataset.features[key]["names"] == list(ACTION_KEYS)
        assert tuple(dataset.features[key]["shape"]) == (len(ACTION_KEYS),)
    for camera in CAMERAS:
        feature = dataset.features[f"observation.images.{camera}"]
        assert feature["dtype"] == "video" and tuple(feature["shape"]) == (HEIGHT, WIDTH, 3)
        image = dataset[dataset.num_frames - 1][f"observation.images.{camera}"]
        assert tuple(image.shape) == (3, HEIGHT, WIDTH)
        assert float(image.std()) > 0.01  # a decoded scene, not a blank frame
    actions = np.asarray(dataset.hf_dataset["action"], dtype=float)
    assert np.isfinite(actions).all()
    assert ((actions[:, -1] >= 0) & (actions[:, -1] <= 1)).all()
    assert np.ptp(actions[:, :3], axis=0).max() > 0.05  # m: the operator moved the tool


def test_record_keeps_real_time_and_the_robot_tracks_the_operator(recording):
    dataset = load_dataset(recording.root)
    nominal = FPS * EPISODE_S
    for episode in range(EPISODES):
        columns = episode_columns(dataset, episode)
        assert 0.8 * nominal <= len(columns["timestamp"]) <= nominal  # the loop kept (nearly) up
        # FD linear: the reference reaches frame k's target one frame later, when frame k + 1 is
        # observed; with velocity feedforward the robot is there too.
        state, action = columns["observation.state"], columns["action"]
        error = np.linalg.norm(state[1:, :3] - action[:-1, :3], axis=1)
        assert np.median(error) < 0.01, f"episode {episode}: median tracking error {np.median(error):.4f} m"
    assert "control loop stopped" not in recording.output


def test_record_writes_one_control_rate_log_per_episode(recording):
    """No flag needed: the dataset tells ur_ff where its episodes are and where it lives."""
    check_episode_logs(recording.root / "meta" / "ff_telemetry", recording.root, EPISODES, EPISODE_S)


def test_record_with_streaming_encoding_still_writes_one_log_per_episode(workdir):
    """LeRobot's recommended streaming encoding makes save_episode instant and the scene has no
    reset period: episodes follow each other without a pause. telemetry_dir moves the logs."""
    root, telemetry = workdir / "datasets" / "ff_sim_streaming", workdir / "streaming_telemetry"
    run_cli(
        "lerobot-record",
        f"--config_path={CONFIGS / 'sim_record.yaml'}",
        "--dataset.repo_id=local/ff_sim_streaming",
        f"--dataset.root={root}",
        "--dataset.streaming_encoding=true",
        "--dataset.num_episodes=2",
        f"--dataset.episode_time_s={STREAMING_EPISODE_S}",
        f"--robot.telemetry_dir={telemetry}",
        "--robot.sim_seed=1",
        f"--robot.sim_cameras={{front: [{WIDTH}, {HEIGHT}]}}",
        cwd=workdir,
    )
    assert not (root / "meta" / "ff_telemetry").exists()
    check_episode_logs(telemetry, root, 2, STREAMING_EPISODE_S)


# --- lerobot-train, lerobot-eval ---------------------------------------------------------------------


def test_train_act_writes_a_checkpoint_for_ur_ff_features(checkpoint, recording):
    model, output = checkpoint
    assert (model / "model.safetensors").is_file()
    config = json.loads((model / "config.json").read_text())
    assert config["type"] == "act"
    assert config["input_features"]["observation.state"]["shape"] == [len(ACTION_KEYS)]
    for camera in CAMERAS:
        assert config["input_features"][f"observation.images.{camera}"]["shape"] == [3, HEIGHT, WIDTH]
    assert config["output_features"]["action"]["shape"] == [len(ACTION_KEYS)]
    train_config = json.loads((model / "train_config.json").read_text())
    assert Path(train_config["dataset"]["root"]) == recording.root
    # The checkpoint carries how ur_ff recorded its dataset (lerobot_ff.json), for the guard.
    provenance = read_policy_provenance(model)
    assert provenance["action_space"] == "pose"
    assert provenance["recording"]["reference_mode"] == RECORD_CONFIG["robot"]["reference_mode"]
    assert provenance["recording"]["action_fps"] == FPS and provenance["recording"]["velocity_feedforward"]
    assert provenance["dataset"] == {"repo_id": REPO_ID, "root": str(recording.root.resolve())}
    losses = {int(step): float(loss) for step, loss in re.findall(r"step:(\d+) .*? loss:([-\d.e+]+)", output)}
    assert sorted(losses) == list(range(1, TRAIN_STEPS + 1))
    assert all(np.isfinite(list(losses.values())))


def evaluate(model: Path, output_dir: Path, workdir: Path, *args: str) -> dict:
    """lerobot-eval of ``model`` for one short episode; returns eval_info.json."""
    run_cli(
        "lerobot-eval",
        f"--config_path={CONFIGS / 'sim_eval.yaml'}",
        f"--policy.path={model}",
        "--policy.device=cpu",
        f"--output_dir={output_dir}",
        "--eval.n_episodes=1",
        f"--env.episode_length={EVAL_STEPS}",
        f"--env.camera_width={WIDTH}",
        f"--env.camera_height={HEIGHT}",
        *args,
        cwd=workdir,
    )
    return json.loads((output_dir / "eval_info.json").read_text())


def test_eval_runs_the_checkpoint_in_ff_cube_in_hole(checkpoint, workdir):
    model, _ = checkpoint
    info = evaluate(model, workdir / "eval" / "act", workdir)
    assert info["overall"]["n_episodes"] == 1
    (task,) = info["per_task"]
    assert task["task_group"] == "ff_cube_in_hole"
    assert [type(success) for success in task["metrics"]["successes"]] == [bool]
    (video,) = info["overall"]["video_paths"]
    import av

    with av.open(video) as container:
        frames = sum(1 for _ in container.decode(video=0))
    assert frames == EVAL_STEPS  # one frame per step: the episode ran all its steps


# --- lerobot-ff convert -> lerobot-train (spline action space) -----------------------------------


def test_convert_fits_every_episode_on_its_telemetry(converted, recording):
    from lerobot_ff.datasets import read_provenance

    root, output = converted
    assert "fit on telemetry" in output
    provenance = read_provenance(root)
    assert provenance["action_space"] == "bspline"
    assert provenance["knot_spacing_s"] == pytest.approx(1 / FPS)
    assert sorted(provenance["episodes"]) == [str(index) for index in range(EPISODES)]
    assert {episode["fit_source"] for episode in provenance["episodes"].values()} == {"telemetry"}
    source, spline = load_dataset(recording.root), load_dataset(root, f"{REPO_ID}_bspline")
    assert spline.features["action"]["names"] == list(ACTION_KEYS)
    assert spline.num_frames == source.num_frames
    points = np.asarray(spline.hf_dataset["action"], dtype=float)
    poses = np.asarray(source.hf_dataset["action"], dtype=float)
    assert np.isfinite(points).all()
    assert np.abs(points[:, :3] - poses[:, :3]).max() > 1e-3  # m: control points lead the poses


def test_act_trains_on_the_spline_action_space_and_runs_in_spline_mode(trainings, workdir):
    output = trainings["spline"].output()
    model = pretrained_model(workdir / "train" / "act_bspline")
    config = json.loads((model / "config.json").read_text())
    assert config["output_features"]["action"]["shape"] == [len(ACTION_KEYS)]
    assert f"step:{TRAIN_STEPS} " in output
    provenance = read_policy_provenance(model)
    assert provenance["action_space"] == "bspline" and provenance["knot_spacing_s"] == pytest.approx(1 / FPS)
    assert provenance["recording"]["reference_mode"] == RECORD_CONFIG["robot"]["reference_mode"]
    # Its actions are control points: the env's ur_ff evaluates them as a streaming B-spline.
    info = evaluate(model, workdir / "eval" / "act_bspline", workdir, "--env.reference_mode=spline")
    assert info["overall"]["n_episodes"] == 1


# --- lerobot-rollout, lerobot-teleoperate ------------------------------------------------------------


def start_rollout(model: Path, workdir: Path, mode: str, telemetry: Path, *args: str, fails: bool = False):
    """lerobot-rollout of ``model`` on ur_ff in ``mode`` for 3 s, started (``.output()`` waits)."""
    return start_cli(
        "lerobot-rollout",
        f"--config_path={CONFIGS / 'sim_rollout.yaml'}",
        f"--policy.path={model}",
        "--duration=3",
        SIM_CAMERAS,
        "--robot.sim_seed=0",
        f"--robot.reference_mode={mode}",
        f"--robot.telemetry_dir={telemetry}",  # no dataset: the whole run is one log
        # An untrained policy may point anywhere: keep the TCP 10 cm above the fixture (m).
        "--robot.workspace_min_m=[-0.9, -0.9, 0.25]",
        *args,
        cwd=workdir,
        fails=fails,
    )


@pytest.fixture(scope="module")
def rollouts(checkpoint, workdir) -> dict:
    """The two rollouts of the checkpoint, started together (each CLI start is mostly LeRobot's
    imports; a core each on two cores): mode -> (started run, its telemetry folder)."""
    model, _ = checkpoint
    started = {}
    for mode in ("finite_difference", "spline"):
        telemetry = workdir / f"rollout_telemetry_{mode}"
        # spline: the pose policy's actions act as control points, a mismatch run on purpose (the ablation flag).
        ablation = ("--robot.allow_mismatched_policy=true",) if mode == "spline" else ()
        started[mode] = (start_rollout(model, workdir / mode, mode, telemetry, *ablation), telemetry)
    return started


def test_rollout_refuses_a_pose_policy_on_a_spline_reference(checkpoint, workdir):
    model, _ = checkpoint
    telemetry = workdir / "rollout_telemetry_refused"
    output = start_rollout(model, workdir, "spline", telemetry, fails=True).output()
    assert "PolicyMismatchError: ur_ff refuses to execute this policy (trained on local/ff_sim)" in output
    assert (
        "the policy outputs pose actions (pose targets), but reference_mode 'spline' takes bspline" in output
    )
    assert "--robot.allow_mismatched_policy=true" in output
    (x_d,) = run_log(telemetry, ("x_d",))
    assert np.abs(x_d - x_d[0]).max() == 0.0  # no action of the policy reached the reference


@pytest.mark.parametrize("mode", ["finite_difference", "spline"])
def test_rollout_drives_ur_ff_with_the_checkpoint_and_returns_home(rollouts, mode):
    run, telemetry = rollouts[mode]
    output = run.output()
    assert "Base strategy control loop started" in output and "Rollout finished" in output
    assert ("running a mismatched policy (allow_mismatched_policy)" in output) == (mode == "spline")
    assert "Could not return to initial position" not in output
    # Returning home sends 50 Hz poses: a spline robot keeps the latest for each knot, and says so.
    assert ("arrive faster than action_fps" in output) == (mode == "spline")
    x_d, x = run_log(telemetry, ("x_d", "x"))
    assert np.linalg.norm(x_d[:, :3] - x_d[0, :3], axis=1).max() > 0.002  # m: the policy moved the reference
    assert x[:, 2].min() > 0.24  # m: the workspace box held
    # lerobot-rollout returns home by sending the observation's *.pos keys.
    assert np.linalg.norm(x_d[-1, :3] - x_d[0, :3]) < 0.005
    if mode == "spline":  # the tool too: ur_ff lets the curve come to rest before it disconnects
        assert np.linalg.norm(x[-1, :3] - x_d[0, :3]) < 0.002


TELEOP_MODES = {
    "finite_difference": (),  # one target per loop through get_action / send_action
    # The operator feeds every control period through feed_stream (ur_ff links it at connect).
    "stream": ("--robot.reference_mode=stream", "--teleop.rate_hz=null"),
}


@pytest.fixture(scope="module")
def teleoperations(workdir) -> dict:
    """lerobot-teleoperate in both modes, started together: mode -> (started run, its telemetry)."""
    started = {}
    for mode, args in TELEOP_MODES.items():
        telemetry = workdir / f"teleop_telemetry_{mode}"
        run = start_cli(
            "lerobot-teleoperate",
            f"--config_path={CONFIGS / 'sim_teleoperate.yaml'}",
            "--teleop_time_s=4",
            "--robot.sim_seed=0",
            f"--robot.telemetry_dir={telemetry}",  # no dataset: the whole run is one log
            *args,
            cwd=workdir / f"teleop_{mode}",
        )
        started[mode] = (run, telemetry)
    return started


@pytest.mark.parametrize("mode", TELEOP_MODES)
def test_teleoperate_lets_the_scripted_operator_drive_ur_ff(teleoperations, mode):
    from lerobot_ff.sim.driver import MujocoDriver

    run, telemetry = teleoperations[mode]
    run.output()
    cube = MujocoDriver(seed=0, camera_size=None).cube_pose()  # where the seeded scene put the cube
    x_d, x, gripper_d = run_log(telemetry, ("x_d", "x", "gripper_d"))
    distance = np.linalg.norm(x_d[:, :2] - cube[:2], axis=1)  # m, horizontal
    assert distance.min() < 0.01 < distance[0], f"the tool came {distance.min():.3f} m close to the cube"
    assert gripper_d[0] == 0.0 and gripper_d.max() == 1.0  # it closed the gripper (on the cube)
    assert np.median(np.linalg.norm(x[:, :3] - x_d[:, :3], axis=1)) < 0.01  # m: ur_ff tracked it
