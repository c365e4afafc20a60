"""Policy checkpoints written by the training path (``lerobot.common.train_utils.save_checkpoint``,
what ``lerobot-train`` calls, with lerobot-ff's wrapper in place), in a second instead of a run of
``lerobot-train``: the smallest ACT on ``ur_ff``'s state and the cube's pose, its stock processors with
statistics, and a train config naming a dataset folder that holds only the provenance sidecar."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from lerobot_ff.contracts import (
    ACTION_KEYS,
    ENVIRONMENT_STATE_FEATURE,
    ENVIRONMENT_STATE_KEYS,
    write_provenance_file,
)

STATE = "observation.state"
FPS = 15.0  # Hz: the action rate of the recordings the checkpoints are trained on


def tiny_act_config():
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.policies.act.configuration_act import ACTConfig

    return ACTConfig(
        device="cpu",
        input_features={
            STATE: PolicyFeature(FeatureType.STATE, (len(ACTION_KEYS),)),
            ENVIRONMENT_STATE_FEATURE: PolicyFeature(FeatureType.ENV, (len(ENVIRONMENT_STATE_KEYS),)),
        },
        output_features={"action": PolicyFeature(FeatureType.ACTION, (len(ACTION_KEYS),))},
        pretrained_backbone_weights=None,  # no images: no backbone to download
        dim_model=32,
        n_heads=2,
        dim_feedforward=64,
        n_encoder_layers=1,
        n_decoder_layers=1,
        n_vae_encoder_layers=1,
        latent_dim=8,
        chunk_size=10,
        n_action_steps=10,
    )


def feature_stats(size: int) -> dict[str, np.ndarray]:
    return {
        "mean": np.zeros(size, np.float32),
        "std": np.ones(size, np.float32),
        "min": -np.ones(size, np.float32),
        "max": np.ones(size, np.float32),
    }


def save_checkpoint_as_training_does(
    output_dir: Path,
    dataset_root: Path,
    provenance: dict | None,
    repo_id: str = "local/demos",
    legacy_step: bool = False,
) -> Path:
    """Write the checkpoint of a policy trained on the dataset at ``dataset_root`` (its sidecar is
    ``provenance``; None: a dataset without one) through ``save_checkpoint``; returns its
    ``pretrained_model`` folder. ``legacy_step``: the preprocessor holds the provenance step of an
    old checkpoint, as when training resumes from one."""
    import torch
    from lerobot.common import train_utils
    from lerobot.configs.default import DatasetConfig
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.act.modeling_act import ACTPolicy

    if provenance is not None:
        write_provenance_file(dataset_root, provenance)
    config = tiny_act_config()
    stats = {
        STATE: feature_stats(len(ACTION_KEYS)),
        ENVIRONMENT_STATE_FEATURE: feature_stats(len(ENVIRONMENT_STATE_KEYS)),
        "action": feature_stats(len(ACTION_KEYS)),
    }
    preprocessor, postprocessor = make_pre_post_processors(config, dataset_stats=stats)
    if legacy_step:
        from lerobot_ff.policy_provenance import PolicyProvenanceStep

        preprocessor.steps = [*preprocessor.steps, PolicyProvenanceStep(provenance)]
    policy = ACTPolicy(config)
    cfg = TrainPipelineConfig(
        dataset=DatasetConfig(repo_id=repo_id, root=str(dataset_root)), policy=config, output_dir=output_dir
    )
    checkpoint_dir = output_dir / "checkpoints" / "000001"
    train_utils.save_checkpoint(
        checkpoint_dir=checkpoint_dir,
        step=1,
        cfg=cfg,
        policy=policy,
        optimizer=torch.optim.AdamW(policy.parameters()),
        preprocessor=preprocessor,
        postprocessor=postprocessor,
    )
    return checkpoint_dir / "pretrained_model"


def recorded_sidecar(mode: str = "finite_difference", fps: float = FPS) -> dict:
    """A dataset sidecar as ``ur_ff`` writes it when it records one episode in ``mode`` at ``fps``."""
    from lerobot_ff.robots.ur_ff import UrFfConfig
    from lerobot_ff.robots.ur_ff.recording import recording_settings

    config = UrFfConfig(backend="mujoco", reference_mode=mode, action_fps=fps)
    return {"action_space": "pose", "recording": {**recording_settings(config), "episodes": [0]}}


def trained_checkpoint(folder: Path, name: str, sidecar: dict | None, **kwargs) -> Path:
    """The ``pretrained_model`` folder of a policy ``name`` trained (under ``folder``) on a dataset
    whose sidecar is ``sidecar``."""
    return save_checkpoint_as_training_does(folder / name, folder / f"{name}_dataset", sidecar, **kwargs)


def hub_cache_with(folder: Path, repo_id: str, model: Path, files: tuple[str, ...]) -> Path:
    """A hub cache under ``folder`` (as huggingface_hub lays one out) holding ``files`` of the
    checkpoint ``model`` as repo ``repo_id``; returns the cache folder."""
    commit = "0" * 40
    repo = folder / "hub" / ("models--" + repo_id.replace("/", "--"))
    snapshot = repo / "snapshots" / commit
    snapshot.mkdir(parents=True)
    for name in files:
        shutil.copy(model / name, snapshot / name)
    (repo / "refs").mkdir()
    (repo / "refs" / "main").write_text(commit)
    return folder / "hub"
