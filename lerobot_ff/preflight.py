"""π0.5 preflight: never train or roll out a randomly initialised π0.5 by accident.

LeRobot 0.6.1's ``PI05Policy.from_pretrained`` prints a line and returns the randomly initialised
model when it cannot find or load ``model.safetensors`` (a missing cache entry offline, a gated
repo, a shape mismatch). Both ``lerobot-train`` (``policy.pretrained_path``) and ``lerobot-rollout``
(``--policy.path``) load the policy through it, before the processors, whose tokenizer step then
fails on a missing PaliGemma tokenizer with a long hub error.

:func:`install` wraps ``PI05Policy.from_pretrained`` (on LeRobot 0.6.1 only, through
:func:`lerobot_ff.compat.when_imported`) so that, before anything is built, the weights and the
tokenizer must resolve (a local directory, the Hugging Face cache, or a download when online), and
after loading, ``load_state_dict`` must have run and found every key. Otherwise
:class:`Pi05PreflightError` says what is missing and how to get it.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import os
from pathlib import Path

from lerobot_ff.compat import UnsupportedLeRobotVersion, require_supported_lerobot, when_imported

logger = logging.getLogger(__name__)

PI05_MODULE = "lerobot.policies.pi05.modeling_pi05"
BASE_MODEL = "lerobot/pi05_base"  # what configs/lerobot/train_pi05_*.yaml fine-tune
TOKENIZER_REPO = "google/paligemma-3b-pt-224"  # processor_pi05's TokenizerProcessorStep (gated)
TOKENIZER_FILE = "tokenizer_config.json"
TOKENIZER_FILES = ' --include "*.json" --include "tokenizer*"'  # the tokenizer, not the 3B weights
WEIGHTS_FILE = "model.safetensors"


class Pi05PreflightError(RuntimeError):
    """A π0.5's weights or tokenizer are missing, or the weights did not load."""


def _offline() -> bool:
    return os.environ.get("HF_HUB_OFFLINE", "0").strip().lower() in ("1", "true", "yes", "on")


def resolve_hub_file(repo_or_dir: str | Path, filename: str, revision: str | None = None) -> Path | None:
    """``filename`` of a local directory or of a hub repo (the cache; a download unless offline), or None."""
    local = Path(repo_or_dir)
    if local.is_dir():
        return local / filename if (local / filename).is_file() else None
    from huggingface_hub import hf_hub_download

    try:
        return Path(hf_hub_download(str(repo_or_dir), filename, revision=revision))
    except Exception as exc:  # offline cache miss, gated repo, no network, no such file
        logger.debug("%s/%s did not resolve: %s", repo_or_dir, filename, exc)
        return None


def _where() -> str:
    return "in the Hugging Face cache" if _offline() else "locally or on the Hub"


def _how_to_get(repo: str, gated: bool, files: str = "") -> str:
    login = (
        f"accept its licence on https://huggingface.co/{repo} and log in (`hf auth login`), then "
        if gated
        else ""
    )
    return f"{login}`hf download {repo}{files}` with network access (HF_HUB_OFFLINE unset)"


def check_pi05_files(pretrained: str | Path, revision: str | None = None) -> Path:
    """Raise :class:`Pi05PreflightError` unless the weights of ``pretrained`` and the PaliGemma
    tokenizer resolve; returns the weights file."""
    weights = resolve_hub_file(pretrained, WEIGHTS_FILE, revision)
    if weights is None:
        fix = (
            f"the directory {pretrained} is not a saved π0.5 (pretrained_model/ of a checkpoint)"
            if Path(pretrained).is_dir()
            else _how_to_get(str(pretrained), gated=False)
        )
        raise Pi05PreflightError(
            f"π0.5 weights {pretrained}/{WEIGHTS_FILE} not found {_where()}: LeRobot would silently "
            f"run a randomly initialised model. Get them: {fix}."
        )
    check_pi05_tokenizer()
    return weights


def check_pi05_tokenizer() -> None:
    """Raise :class:`Pi05PreflightError` unless the PaliGemma tokenizer π0.5's processors load resolves."""
    if resolve_hub_file(TOKENIZER_REPO, TOKENIZER_FILE) is None:
        raise Pi05PreflightError(
            f"the π0.5 tokenizer {TOKENIZER_REPO} ({TOKENIZER_FILE}) is not {_where()}. It is gated: "
            f"{_how_to_get(TOKENIZER_REPO, gated=True, files=TOKENIZER_FILES)}."
        )


@contextlib.contextmanager
def _recording_load_state_dict(policy_class, outcome: list):
    """Within the context, ``policy_class.load_state_dict`` appends its result (or exception) to ``outcome``."""
    own = policy_class.__dict__.get("load_state_dict")
    stock = policy_class.load_state_dict

    @functools.wraps(stock)
    def load_state_dict(self, *args, **kwargs):
        try:
            result = stock(self, *args, **kwargs)
        except Exception as exc:
            outcome.append(exc)
            raise
        outcome.append(result)
        return result

    policy_class.load_state_dict = load_state_dict
    try:
        yield
    finally:
        if own is None:
            del policy_class.load_state_dict
        else:
            policy_class.load_state_dict = own


def _wrap_from_pretrained(policy_class):
    stock = policy_class.from_pretrained.__func__

    @functools.wraps(stock)
    def from_pretrained(cls, pretrained_name_or_path, *args, **kwargs):
        weights = check_pi05_files(pretrained_name_or_path, kwargs.get("revision"))
        outcome: list = []
        with _recording_load_state_dict(cls, outcome):
            policy = stock(cls, pretrained_name_or_path, *args, **kwargs)
        if not outcome or isinstance(outcome[-1], Exception):
            reason = "no weights were loaded" if not outcome else f"{outcome[-1]}".splitlines()[0]
            raise Pi05PreflightError(
                f"π0.5 weights {weights} did not load into the model ({reason}): LeRobot would run "
                "a randomly initialised model. The checkpoint does not match this config (variant, "
                "image resolution, action/state dims) or the file is damaged."
            )
        missing = list(getattr(outcome[-1], "missing_keys", []))
        if missing:
            raise Pi05PreflightError(
                f"π0.5 weights {weights} lack {len(missing)} of the model's tensors (first: {missing[0]}): "
                "those would stay randomly initialised."
            )
        return policy

    from_pretrained.lerobot_ff_stock = stock
    return classmethod(from_pretrained)


def install() -> bool:
    """Wrap ``PI05Policy.from_pretrained`` (idempotent); False, touching nothing, on another LeRobot."""
    try:
        require_supported_lerobot("lerobot_ff's π0.5 preflight")
    except UnsupportedLeRobotVersion as exc:
        logger.warning("%s", exc)
        return False
    from lerobot.policies.pi05.modeling_pi05 import PI05Policy

    if not hasattr(PI05Policy.from_pretrained, "lerobot_ff_stock"):
        PI05Policy.from_pretrained = _wrap_from_pretrained(PI05Policy)
    return True


def install_when_pi05_loads() -> None:
    """:func:`install` as soon as LeRobot's π0.5 is imported (now, if it is)."""
    when_imported(PI05_MODULE, install)
