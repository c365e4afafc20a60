"""Small real LeRobot datasets of UR-style pose actions, built with ``LeRobotDataset.create``."""

import hashlib
from pathlib import Path

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from scipy.spatial.transform import Rotation

from lerobot_ff.contracts import ACTION_KEYS, telemetry_path

FPS = 30
CONTROL_PERIOD_S = 0.002  # s, the controller's 500 Hz log
IMAGE_SHAPE = (32, 32, 3)
AXIS = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])


START_S = 0.3
"""Time constant (s) of the start from rest."""


def warped_time(t: np.ndarray) -> np.ndarray:
    """s(t) with ds/dt = (1 - exp(-t / START_S))^2: the motion starts at rest (zero velocity and acceleration)."""
    decay = np.exp(-t / START_S)
    return t - 2 * START_S * (1 - decay) + START_S / 2 * (1 - decay**2)


def reference_pose(t: np.ndarray, phase: float) -> np.ndarray:
    """(N, 6) smooth TCP poses at times t (s) >= 0: positions in m, rotation vectors wrapped to |r| <= pi.

    Starts at rest at t = 0; the rotation turns about a tilted axis through angle pi, where UR's
    rotation vector flips sign.
    """
    t = warped_time(t)
    position = np.stack(
        [
            0.45 + 0.12 * np.sin(1.3 * t + phase),
            -0.1 + 0.08 * np.sin(2.1 * t + 2 * phase),
            0.30 + 0.05 * np.cos(0.9 * t),
        ],
        axis=1,
    )
    angle = np.pi - 0.3 + 0.25 * t + 0.05 * np.sin(3 * t + phase)
    return np.hstack([position, Rotation.from_rotvec(AXIS * angle[:, None]).as_rotvec()])


def gripper_command(t: np.ndarray) -> np.ndarray:
    """Gripper closes (0 -> 1) halfway through."""
    return (t >= t[-1] / 2).astype(np.float64)


def episode_actions(num_frames: int, phase: float) -> np.ndarray:
    """(N, 7) frame-rate pose actions plus gripper."""
    t = np.arange(num_frames) / FPS
    return np.hstack([reference_pose(t, phase), gripper_command(t)[:, None]])


def tree_digest(root: Path) -> dict[str, str]:
    """sha256 of every file under root, keyed by relative path."""
    return {
        str(path.relative_to(root)): hashlib.sha256(path.read_bytes()).hexdigest()
        for path in sorted(Path(root).rglob("*"))
        if path.is_file()
    }


def build_dataset(
    root: Path,
    episodes: list[np.ndarray],
    *,
    action_names: tuple[str, ...] | None = ACTION_KEYS,
    camera: str | None = "video",
    tasks: list[str] | None = None,
    environment_state: bool = False,
) -> Path:
    """Write a v3.0 dataset of the given (N, 7) action episodes, a state and a small camera.

    ``camera`` is ``"video"`` (an mp4 per chunk), ``"image"`` (PNG bytes inside the data parquet) or
    None (no camera); ``tasks``: each episode's task (default: one task for all);
    ``environment_state``: an ``observation.environment_state`` (6,) too, what ACT can see without a camera.
    """
    features = {
        "action": {
            "dtype": "float32",
            "shape": (7,),
            "names": None if action_names is None else list(action_names),
        },
        "observation.state": {"dtype": "float32", "shape": (7,), "names": list(ACTION_KEYS)},
    }
    if environment_state:
        features["observation.environment_state"] = {"dtype": "float32", "shape": (6,), "names": None}
    if camera is not None:
        features["observation.images.wrist"] = {
            "dtype": camera,
            "shape": IMAGE_SHAPE,
            "names": ["height", "width", "channels"],
        }
    dataset = LeRobotDataset.create(
        "test/ur_ff_pose", fps=FPS, features=features, root=root, use_videos=camera == "video"
    )
    rng = np.random.default_rng(0)
    for episode, actions in enumerate(episodes):
        for k, action in enumerate(actions):
            frame = {
                "action": action.astype(np.float32),
                "observation.state": (action + rng.normal(0, 1e-3, 7)).astype(np.float32),
                "task": "insert the cube" if tasks is None else tasks[episode],
            }
            if environment_state:
                frame["observation.environment_state"] = rng.normal(0, 0.05, 6).astype(np.float32)
            if camera is not None:
                frame["observation.images.wrist"] = np.full(IMAGE_SHAPE, (7 * k) % 256, dtype=np.uint8)
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return Path(root)


def reference_twist(t: np.ndarray, phase: float, delta: float = 1e-6) -> np.ndarray:
    """(N, 6) twist of :func:`reference_pose` (m/s, base-frame rad/s) by central differences."""
    after, before = reference_pose(t + delta, phase), reference_pose(np.maximum(t - delta, 0.0), phase)
    step = (t + delta) - np.maximum(t - delta, 0.0)
    turn = Rotation.from_rotvec(after[:, 3:]) * Rotation.from_rotvec(before[:, 3:]).inv()
    return np.hstack([(after[:, :3] - before[:, :3]), turn.as_rotvec()]) / step[:, None]


def decode_labels(labels: np.ndarray, start_pose: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Decode one episode's labels as the robot would: rest at ``start_pose``, one label per frame.

    Runs the registered ``ff_bspline`` step on RobotAction dicts; returns pose and twist ``(F, 6)``.
    """
    from lerobot.lerobot_types import TransitionKey
    from lerobot.processor import ProcessorStepRegistry
    from lerobot.processor.converters import create_transition

    from lerobot_ff.contracts import POSE_KEYS, VELOCITY_KEYS

    step = ProcessorStepRegistry.get("ff_bspline")(fps=fps)
    observation = dict(zip(POSE_KEYS, start_pose.tolist(), strict=True))
    poses, twists = [], []
    for k, label in enumerate(labels):
        action = dict(zip(ACTION_KEYS, label.tolist(), strict=True))
        out = step(create_transition(action=action, observation=observation if k == 0 else None))
        poses.append([out[TransitionKey.ACTION][key] for key in POSE_KEYS])
        twists.append([out[TransitionKey.ACTION][key] for key in VELOCITY_KEYS])
    return np.array(poses), np.array(twists)


def episode_labels(root: Path) -> dict[int, np.ndarray]:
    """The stored action column of every episode of the dataset at root, float64 ``(F, 7)``."""
    import pyarrow.parquet as pq

    labels: dict[int, list] = {}
    for path in sorted((Path(root) / "data").glob("*/*.parquet")):
        table = pq.read_table(path, columns=["episode_index", "action"]).to_pydict()
        for index, action in zip(table["episode_index"], table["action"], strict=True):
            labels.setdefault(index, []).append(action)
    return {index: np.array(rows, dtype=np.float64) for index, rows in labels.items()}


def write_reference_log(
    root, episode_index: int, num_frames: int, phase: float, frame_action: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """A 500 Hz log in the format control/ writes, starting just before frame 0 and ending after the
    last; with ``frame_action`` (F, 7) it carries the identity of the episode ur_ff recorded it with
    (``frame_t``, ``frame_action``), else it is a log of the format before lerobot-ff kept them."""
    t = np.arange(-0.004, (num_frames - 1) / FPS + 0.02, CONTROL_PERIOD_S)
    identity = {}
    if frame_action is not None:
        identity = {"frame_t": np.arange(num_frames) / FPS, "frame_action": frame_action.astype(np.float32)}
    x_d = reference_pose(np.maximum(t, 0.0), phase)
    zeros = np.zeros_like(x_d)
    path = telemetry_path(root, episode_index)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        path,
        t=t,
        x_d=x_d,
        xd_d=zeros,
        xdd_d=zeros,
        x=x_d,
        xd=zeros,
        wrench=zeros,
        command=zeros,
        limit_flags=np.zeros(len(t), dtype=np.int64),
        gripper_d=np.zeros(len(t)),
        **identity,
    )
    return t, x_d
