"""A policy's checkpoint carries its dataset's provenance in a file of its own, and ``ur_ff`` learns
which policy the process runs.

Where: ``pretrained_model/lerobot_ff.json`` (:data:`lerobot_ff.contracts.CHECKPOINT_PROVENANCE_FILE`),
beside the checkpoint's ``config.json``. Stock LeRobot never reads it, so the checkpoint's policy and
processors load in a process without lerobot-ff (a policy server, a GPU box with LeRobot alone, a
download from the hub); ``lerobot-train``'s ``--save_checkpoint_to_hub`` uploads the folder with it.
Older checkpoints carry it as the ``ff_policy_provenance`` step at the end of their preprocessor
(:class:`PolicyProvenanceStep`, still registered so that they load where lerobot-ff is installed,
never written any more). :func:`lerobot_ff.contracts.read_policy_provenance` reads either.

Three wrappers of LeRobot 0.6.1 internals (its parameters pinned in tests/test_policy_provenance.py),
each installed once its module is imported:

- ``lerobot.common.train_utils.save_checkpoint``: 0.6.1 passes the preprocessor no dataset root,
  and this function gets the train config (naming the dataset): after the stock save, the wrapper
  writes the dataset's provenance (:func:`policy_provenance`) into the checkpoint's folder, and it
  drops an old checkpoint's step from the preprocessor first (training resumed from one).
  ``lerobot_train`` imports the function by name, so the wrapper replaces it in every module holding
  the stock one (``lerobot.scripts.lerobot_train``, or ``__main__`` under ``python -m``);
- ``DataProcessorPipeline.from_pretrained`` (what ``make_pre_post_processors(...,
  pretrained_path=...)`` calls in ``lerobot-record --policy.path``, ``lerobot-rollout`` and
  ``lerobot-eval``, for every policy type): loading a checkpoint's preprocessor joins the
  rendezvous (:func:`lerobot_ff.rendezvous.join_policy`) with the checkpoint's provenance, where
  ``ur_ff``'s policy guard finds it before the policy's first action
  (:mod:`lerobot_ff.robots.ur_ff.policy_guard`);
- ``RobotClientConfig.__post_init__`` (LeRobot's async-inference client, which builds the robot
  from that config): the client's ``pretrained_name_or_path`` joins the rendezvous as a remote
  policy, its provenance read on this machine (the folder, or the hub cache) where it can be.

A dataset without a sidecar (foreign data) gives no file: the guard warns.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import logging
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lerobot.configs import PipelineFeatureType, PolicyFeature
from lerobot.lerobot_types import EnvTransition
from lerobot.processor import ProcessorStep, ProcessorStepRegistry
from lerobot.processor.pipeline import DataProcessorPipeline
from lerobot.utils.constants import HF_LEROBOT_HOME, PRETRAINED_MODEL_DIR

from lerobot_ff import rendezvous
from lerobot_ff.compat import UnsupportedLeRobotVersion, require_supported_lerobot, when_imported
from lerobot_ff.contracts import (
    CHECKPOINT_PROVENANCE_FILE,
    LEGACY_PROVENANCE_STEP,
    POLICY_PREPROCESSOR_FILE,
    PolicyProvenanceUnavailable,
    read_policy_provenance,
    read_provenance_file,
    write_provenance_file,
)

logger = logging.getLogger(__name__)

STEP_NAME = LEGACY_PROVENANCE_STEP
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
FROM_PRETRAINED_PARAMETERS = (  # LeRobot 0.6.1's DataProcessorPipeline.from_pretrained, in order
    "pretrained_model_name_or_path",
    "config_filename",
    "force_download",
    "resume_download",
    "proxies",
    "token",
    "cache_dir",
    "local_files_only",
    "revision",
    "overrides",
    "to_transition",
    "to_output",
    "kwargs",
)
LOAD_MARK = "lerobot_ff_stock_from_pretrained"
ASYNC_CONFIGS = "lerobot.async_inference.configs"
CLIENT_CONFIG_FIELDS = (  # LeRobot 0.6.1's RobotClientConfig; the hook reads pretrained_name_or_path
    "policy_type",
    "pretrained_name_or_path",
    "robot",
    "actions_per_chunk",
    "task",
    "server_address",
    "policy_device",
    "client_device",
    "chunk_size_threshold",
    "fps",
    "aggregate_fn_name",
    "debug_visualize_queue_size",
)
CLIENT_MARK = "lerobot_ff_stock_post_init"
LOADED_ATTRIBUTE = "lerobot_ff_policy"  # the LoadedPolicy a pipeline or client config keeps alive


@ProcessorStepRegistry.register(STEP_NAME)
@dataclass
class PolicyProvenanceStep(ProcessorStep):
    """Where checkpoints written before lerobot_ff.json carried their provenance; changes nothing.

    Registered so that such checkpoints load where lerobot-ff is installed; never written now.

    Attributes:
        provenance: :func:`policy_provenance` of the training dataset, or None (foreign data).
    """

    provenance: dict | None = None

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
        if preprocessor is not None:  # resumed from an old checkpoint: its step is not written again
            preprocessor.steps = [s for s in preprocessor.steps if not isinstance(s, PolicyProvenanceStep)]
        save_checkpoint(*args, **kwargs)
        if getattr(cfg, "dataset", None) is None:
            return
        root, repo_id = training_dataset_root(cfg)
        try:
            provenance = policy_provenance(root, repo_id)
        except ValueError as exc:  # a corrupt sidecar: the checkpoint is saved, its provenance unknown
            logger.error("lerobot_ff: the dataset's provenance is unreadable, not carried: %s", exc)
            return
        if provenance is not None:
            pretrained_dir = Path(bound.arguments["checkpoint_dir"]) / PRETRAINED_MODEL_DIR
            write_provenance_file(pretrained_dir, provenance, CHECKPOINT_PROVENANCE_FILE)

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


def loaded_policy(source: str | Path, *, remote: bool = False, **hub) -> rendezvous.LoadedPolicy:
    """The :class:`~lerobot_ff.rendezvous.LoadedPolicy` of the checkpoint at ``source`` (a folder or
    a hub repo id; ``hub``: ``revision``, ``cache_dir``), its provenance read here where it can be."""
    loaded = rendezvous.LoadedPolicy(str(source), remote=remote)
    try:
        loaded.provenance = read_policy_provenance(source, **hub)
    except (PolicyProvenanceUnavailable, ValueError) as exc:
        loaded.unavailable = str(exc)
    return loaded


def _is_policy_preprocessor(source, config_filename: str) -> bool:
    name = Path(source).name if Path(source).suffix == ".json" else config_filename
    return Path(name).name == POLICY_PREPROCESSOR_FILE


def _wrap_from_pretrained(stock):
    signature = inspect.signature(stock)

    @functools.wraps(stock)
    def from_pretrained(cls, *args, **kwargs):
        pipeline = stock(cls, *args, **kwargs)
        bound = signature.bind(cls, *args, **kwargs).arguments
        source, config_filename = bound["pretrained_model_name_or_path"], bound["config_filename"]
        if _is_policy_preprocessor(source, config_filename):
            folder = Path(source).parent if Path(source).is_file() else source
            loaded = loaded_policy(folder, revision=bound.get("revision"), cache_dir=bound.get("cache_dir"))
            setattr(pipeline, LOADED_ATTRIBUTE, loaded)
            rendezvous.join_policy(loaded)
        return pipeline

    setattr(from_pretrained, LOAD_MARK, stock)
    return classmethod(from_pretrained)


def install_loading_hook() -> bool:
    """Wrap ``DataProcessorPipeline.from_pretrained`` (idempotent); whether it is in place.

    On another LeRobot version, or another signature, nothing is touched and a warning says that
    ``ur_ff``'s policy guard does not see the policies this process loads.
    """
    try:
        require_supported_lerobot("ur_ff's policy guard (which policy a process loaded)")
    except UnsupportedLeRobotVersion as exc:
        logger.warning("%s", exc)
        return False
    current = DataProcessorPipeline.__dict__["from_pretrained"].__func__
    if hasattr(current, LOAD_MARK):
        return True
    parameters = tuple(inspect.signature(current).parameters)[1:]  # without cls
    if parameters != FROM_PRETRAINED_PARAMETERS:
        logger.warning(
            "lerobot_ff: DataProcessorPipeline.from_pretrained%s is not the one it wraps: ur_ff's "
            "policy guard does not see the policies this process loads",
            inspect.signature(current),
        )
        return False
    DataProcessorPipeline.from_pretrained = _wrap_from_pretrained(current)
    return True


def _wrap_client_post_init(stock):
    @functools.wraps(stock)
    def __post_init__(self):
        stock(self)
        loaded = loaded_policy(self.pretrained_name_or_path, remote=True)
        setattr(self, LOADED_ATTRIBUTE, loaded)
        rendezvous.join_policy(loaded)

    setattr(__post_init__, CLIENT_MARK, stock)
    return __post_init__


def install_client_hook() -> bool:
    """Wrap ``RobotClientConfig.__post_init__`` (idempotent); whether it is in place. On another
    LeRobot, or other fields, nothing is touched: ``ur_ff`` under the async client then sees no
    policy and its guard checks nothing (a warning says so)."""
    try:
        require_supported_lerobot("ur_ff's policy guard under LeRobot's async-inference client")
    except UnsupportedLeRobotVersion as exc:
        logger.warning("%s", exc)
        return False
    config_class = sys.modules[ASYNC_CONFIGS].RobotClientConfig
    current = config_class.__post_init__
    if hasattr(current, CLIENT_MARK):
        return True
    fields = tuple(field.name for field in dataclasses.fields(config_class))
    if fields != CLIENT_CONFIG_FIELDS or tuple(inspect.signature(current).parameters) != ("self",):
        logger.warning(
            "lerobot_ff: %s.RobotClientConfig has other fields than it wraps (%s): ur_ff's policy "
            "guard does not see the remote policy",
            ASYNC_CONFIGS,
            fields,
        )
        return False
    config_class.__post_init__ = _wrap_client_post_init(current)
    return True


def install_when_loaded() -> None:
    """Each hook as soon as its LeRobot module is imported (the processors' already is)."""
    when_imported(TRAIN_UTILS, install_training_hook)
    install_loading_hook()
    when_imported(ASYNC_CONFIGS, install_client_hook)
