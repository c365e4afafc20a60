"""A tiny ACT checkpoint for ``ur_ff`` built in-process (random weights, seeded): what the async
inference tests serve through the stock ``policy_server``.

Training one through ``lerobot-train`` on the session's recording took 3 min 14 s for 5 steps on
the shared 2-core machine (load average 12); the tests exercise the transport, the chunk
aggregation and the robot's handling of what arrives, not what the policy learnt, so the weights
are random and the action statistics a small box around the simulation's home pose: the chunks
differ from one observation to the next as a learnt policy's do, by millimetres.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from tests.helpers.tiny_act_cli import TINY_ACT
from tests.helpers.tiny_pi05 import placeholder_stats, save_checkpoint, ur_ff_features

CHUNK = 10  # actions per chunk (tests/helpers/tiny_act_cli.py's --policy.chunk_size)
HALF_BOX_M = 0.02  # m: the actions' box around the home pose, per axis
HALF_BOX_RAD = 0.02  # rad


def tiny_act_sizes() -> dict:
    """The ACT sizes of ``TINY_ACT`` (the ``lerobot-train`` flags of the e2e tests) as config fields."""
    sizes = {}
    for flag in TINY_ACT:
        name, _, value = flag.removeprefix("--policy.").partition("=")
        if flag.startswith("--policy.") and name not in ("device", "pretrained_backbone_weights"):
            sizes[name] = int(value)
    return sizes


def home_pose() -> np.ndarray:
    """The simulated TCP's pose at home (6,): m, rotation vector rad."""
    from lerobot_ff.sim.driver import MujocoDriver

    driver = MujocoDriver(camera_size=None, seed=0)
    driver.connect()
    try:
        return driver.read_state().tcp_pose
    finally:
        driver.disconnect()


def tiny_act_config(inputs: dict, outputs: dict):
    """An ``ACTConfig`` of ``TINY_ACT``'s sizes on the CPU for these policy features."""
    from lerobot.policies.act.configuration_act import ACTConfig

    return ACTConfig(
        device="cpu",
        pretrained_backbone_weights=None,  # torchvision weights would be downloaded
        input_features=inputs,
        output_features=outputs,
        push_to_hub=False,
        **tiny_act_sizes(),
    )


def make_tiny_act_checkpoint(
    folder: Path,
    cameras: Mapping[str, tuple[int, int]],
    center: np.ndarray,
    seed: int = 0,
    action_dim: int | None = None,
) -> Path:
    """Save a tiny ACT for ur_ff with ``cameras`` {name: (width, height) px} whose actions lie in a
    box around ``center`` (6,) (m, rad; gripper in [0, 1]) into ``folder/tiny_act``; returns its
    ``pretrained_model`` dir. ``action_dim`` below 7: a policy for another robot."""
    import torch
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.policies.act.modeling_act import ACTPolicy
    from lerobot.policies.act.processor_act import make_act_pre_post_processors
    from lerobot.utils.constants import ACTION, OBS_STATE

    inputs, outputs = ur_ff_features(cameras)
    if action_dim is not None:
        outputs = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(action_dim,))}
    half = np.r_[np.full(3, HALF_BOX_M), np.full(3, HALF_BOX_RAD), 0.5]
    middle = np.r_[center, 0.5]
    box = placeholder_stats(middle - half, middle + half)
    stats = {OBS_STATE: box, ACTION: {key: value[: outputs[ACTION].shape[0]] for key, value in box.items()}}
    for key in inputs:
        if key != OBS_STATE:
            stats[key] = {"mean": np.full((3, 1, 1), 0.45), "std": np.full((3, 1, 1), 0.25)}
    config = tiny_act_config(inputs, outputs)
    out = Path(folder) / "tiny_act" / "pretrained_model"
    torch.manual_seed(seed)
    save_checkpoint(out, ACTPolicy(config), *make_act_pre_post_processors(config, dataset_stats=stats))
    return out


def train_tiny_act(dataset_root: Path, repo_id: str, folder: Path, steps: int = 20, seed: int = 0) -> Path:
    """Train the tiny ACT (``TINY_ACT``'s sizes) for ``steps`` steps on a recorded ``ur_ff`` dataset
    (:mod:`tests.helpers.sim_dataset`'s: a 64 x 48 front camera, 15 fps), in this process, as
    lerobot-train's loop does (LeRobot's dataset with the action chunk's delta timestamps, its
    processors with the dataset's statistics, ACT's loss, AdamW); save it into ``folder/tiny_act``
    and return its ``pretrained_model`` dir. Seconds, not lerobot-train's start of a process."""
    import itertools

    import torch
    from lerobot.configs import FeatureType
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.policies.act.modeling_act import ACTPolicy
    from lerobot.policies.act.processor_act import make_act_pre_post_processors
    from lerobot.utils.constants import ACTION
    from lerobot.utils.feature_utils import dataset_to_policy_features

    meta = LeRobotDatasetMetadata(repo_id, root=dataset_root)
    features = dataset_to_policy_features(meta.features)
    outputs = {key: feature for key, feature in features.items() if feature.type is FeatureType.ACTION}
    inputs = {key: feature for key, feature in features.items() if key not in outputs}
    config = tiny_act_config(inputs, outputs)
    torch.manual_seed(seed)
    delta = {ACTION: [index / meta.fps for index in range(config.chunk_size)]}
    dataset = LeRobotDataset(repo_id, root=dataset_root, delta_timestamps=delta, video_backend="pyav")
    policy = ACTPolicy(config)
    preprocessor, postprocessor = make_act_pre_post_processors(config, dataset_stats=meta.stats)
    optimizer = torch.optim.AdamW(policy.parameters(), lr=1e-3)
    loader = torch.utils.data.DataLoader(
        dataset, batch_size=4, shuffle=True, generator=torch.Generator().manual_seed(seed)
    )
    policy.train()
    for batch in itertools.islice(itertools.cycle(loader), steps):
        loss, _ = policy.forward(preprocessor(batch))
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
    policy.eval()
    out = Path(folder) / "tiny_act" / "pretrained_model"
    save_checkpoint(out, policy, preprocessor, postprocessor)
    return out
