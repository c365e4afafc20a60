"""A policy's checkpoint carries its dataset's provenance: the ``ff_policy_provenance`` processor step.

Where: a step of the policy's *preprocessor*, so its config (the provenance) is saved in the
checkpoint's ``policy_preprocessor.json`` and comes back with ``make_pre_post_processors(...,
pretrained_path=...)``, which stock ``lerobot-record --policy.path``, ``lerobot-rollout`` and
``lerobot-eval`` all call. A checkpoint copied to another PC keeps it; ``train_config.json`` only
names the dataset. The step passes every transition through unchanged. Built (from a checkpoint or
at training), it joins the rendezvous (:func:`lerobot_ff.rendezvous.join_policy`), where ``ur_ff``'s
policy guard finds it before the policy's first action (:mod:`lerobot_ff.robots.ur_ff.policy_guard`).

How it gets there with stock ``lerobot-train``: 0.6.1 passes the preprocessor no dataset root, so
:func:`install_training_hook` wraps ``lerobot.common.train_utils.save_checkpoint`` (which gets both
the train config, naming the dataset, and the preprocessor): before the stock function saves, the
wrapper puts the step, with the dataset's provenance sidecar (:func:`policy_provenance`), into the
preprocessor. ``lerobot_train`` imports that function by name, so the wrapper replaces it in every
module holding the stock one (``lerobot.scripts.lerobot_train``, or ``__main__`` under ``python -m``);
installed on LeRobot 0.6.1 only (its parameters are pinned in tests/test_policy_provenance.py).
A dataset without a sidecar (foreign data) gives the step ``provenance=None``: the guard warns.
"""

from __future__ import annotations

import functools
import inspect
import json
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import EnvTransition
from lerobot.processor import ProcessorStep, ProcessorStepRegistry
from lerobot.utils.constants import HF_LEROBOT_HOME

from lerobot_ff import rendezvous
from lerobot_ff.compat import UnsupportedLeRobotVersion, require_supported_lerobot
from lerobot_ff.contracts import read_provenance_file

logger = logging.getLogger(__name__)

STEP_NAME = "ff_policy_provenance"
PREPROCESSOR_FILE = "policy_preprocessor.json"  # LeRobot's POLICY_PREPROCESSOR_DEFAULT_NAME + .json
TRAIN_UTILS = "lerobot.common.train_utils"
SAVE_CHECKPOINT_PARAMETERS = (  # LeRobot 0.6.1's, in order; the wrapper binds cfg and preprocessor by name
    "checkpoint_dir",
    "step",
    "cfg",
    "policy",
    "optimizer",
    "scheduler",
    "preprocessor",
    "postprocessor",
    "num_processes",
    "batch_size",
    "model_state_dict",
    "optim_state_dict",
)
HOOK_MARK = "lerobot_ff_stock_save_checkpoint"


@ProcessorStepRegistry.register(STEP_NAME)
@dataclass
class PolicyProvenanceStep(ProcessorStep):
    """Carries the provenance of the policy's training data in its checkpoint; changes nothing.

    Attributes:
        provenance: :func:`policy_provenance` of the training dataset, or None (foreign data).
    """

    provenance: dict | None = None

    def __post_init__(self):
        rendezvous.join_policy(self)

    def __call__(self, transition: EnvTransition) -> EnvTransition:
        return transition

    def get_config(self) -> dict[str, Any]:
        return {"provenance": self.provenance}

    def transform_features(
        self, features: dict[PipelineFeatureType, dict[str, PolicyFeature]]
    ) -> dict[PipelineFeatureType, dict[str, PolicyFeature]]:
        return features


def policy_provenance(dataset_root: str | Path, repo_id: str | None = None) -> dict | None:
    """What a policy trained on the dataset at ``dataset_root`` carries: its sidecar without the
    per-episode bookkeeping (fit residuals, episode lists), plus ``dataset`` (repo id, root); None for
    a dataset without a sidecar."""
    sidecar = read_provenance_file(dataset_root)
    if sidecar is None:
        return None
    provenance = {key: value for key, value in sidecar.items() if key != "episodes"}
    if "recording" in provenance:
        provenance["recording"] = {k: v for k, v in provenance["recording"].items() if k != "episodes"}
    provenance["dataset"] = {"repo_id": repo_id, "root": str(Path(dataset_root).resolve())}
    return provenance


def read_policy_provenance(pretrained_path: str | Path) -> dict | None:
    """The provenance a local checkpoint (``pretrained_model`` folder) carries; None when unknown
    (no provenance step, or one trained on foreign data). For scripts that load a policy with
    ``make_policy`` alone (the lock-step study): pass it to ``check_policy_matches``.

    Raises:
        FileNotFoundError: the folder has no ``policy_preprocessor.json``.
    """
    path = Path(pretrained_path) / PREPROCESSOR_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: not a LeRobot policy checkpoint folder")
    for step in json.loads(path.read_text()).get("steps", []):
        if step.get("registry_name") == STEP_NAME:
            return step.get("config", {}).get("provenance")
    return None


def attach_provenance(preprocessor, provenance: dict | None) -> PolicyProvenanceStep:
    """Put ``provenance`` into ``preprocessor``: into its provenance step, else in a new last step."""
    for step in preprocessor.steps:
        if isinstance(step, PolicyProvenanceStep):
            step.provenance = provenance
            return step
    step = PolicyProvenanceStep(provenance)
    preprocessor.steps = [*preprocessor.steps, step]
    return step


def training_dataset_root(cfg) -> tuple[Path, str | None]:
    """Where ``lerobot-train``'s dataset (``cfg.dataset``) lives, and its repo id."""
    repo_id = cfg.dataset.repo_id
    return (Path(cfg.dataset.root) if cfg.dataset.root else HF_LEROBOT_HOME / repo_id), repo_id


def _wrap(save_checkpoint):
    signature = inspect.signature(save_checkpoint)

    @functools.wraps(save_checkpoint)
    def wrapper(*args, **kwargs):
        bound = signature.bind(*args, **kwargs)
        preprocessor, cfg = bound.arguments.get("preprocessor"), bound.arguments["cfg"]
        if preprocessor is not None and getattr(cfg, "dataset", None) is not None:
            root, repo_id = training_dataset_root(cfg)
            try:
                provenance = policy_provenance(root, repo_id)
            except ValueError as exc:  # a corrupt sidecar: the checkpoint is saved, its provenance unknown
                logger.error("lerobot_ff: the dataset's provenance is unreadable, not carried: %s", exc)
                provenance = None
            attach_provenance(preprocessor, provenance)
        return save_checkpoint(*args, **kwargs)

    setattr(wrapper, HOOK_MARK, save_checkpoint)
    return wrapper


def install_training_hook() -> bool:
    """Wrap ``save_checkpoint`` wherever the stock one is bound (idempotent); whether it is in place.

    On another LeRobot version, or another signature, nothing is touched and a warning says that
    checkpoints will carry no provenance.
    """
    try:
        require_supported_lerobot("the policy provenance of lerobot-train checkpoints")
    except UnsupportedLeRobotVersion as exc:
        logger.warning("%s", exc)
        return False
    train_utils = sys.modules[TRAIN_UTILS]
    stock = train_utils.save_checkpoint
    stock = getattr(stock, HOOK_MARK, stock)
    if tuple(inspect.signature(stock).parameters) != SAVE_CHECKPOINT_PARAMETERS:
        logger.warning(
            "lerobot_ff: %s.save_checkpoint%s is not the one it wraps: checkpoints carry no provenance",
            TRAIN_UTILS,
            inspect.signature(stock),
        )
        return False
    wrapper = None
    for module in list(sys.modules.values()):
        names = getattr(module, "__dict__", {})
        if names.get("save_checkpoint") is stock:  # the module's own binding (no __getattr__)
            wrapper = wrapper or _wrap(stock)
            module.save_checkpoint = wrapper
    return True
