"""A tiny π0.5 for the CPU: LeRobot's real ``PI05Policy`` with its Gemma/PaliGemma configs shrunk
(0.35 M parameters), and a stand-in PaliGemma tokenizer built locally (the real one is gated and
unreachable here). Test code only: nothing of this ships in the package; users load the real
``lerobot/pi05_base`` through LeRobot (guarded by ``lerobot_ff.preflight``).

- :func:`shrunk_pi05` (a context manager) makes LeRobot 0.6.1's ``modeling_pi05`` build every Gemma
  variant 64 wide and 2 deep, a one-layer SigLIP of width 32 and a 512-token vocabulary. Everything
  else (``PI05Policy``, ``PI05Pytorch``, flow matching, RTC guidance, the processors, ``from_pretrained``)
  is LeRobot's own code. Outside the context the stock sizes are back. It replaces three names of
  LeRobot 0.6.1's ``modeling_pi05`` (pinned in tests/policies/test_tiny_pi05.py) and refuses any
  other LeRobot.
- :func:`install_stand_in_tokenizer` writes a byte-level BPE tokenizer under the repo id LeRobot
  asks for (``google/paligemma-3b-pt-224``) into a Hugging Face hub cache directory laid out as the
  hub lays it out (``models--google--paligemma-3b-pt-224/refs/main``, ``snapshots/<commit>/``).
  Point ``HF_HUB_CACHE`` (a subprocess) or :func:`use_hub_cache` (this process) at that directory;
  never at the user's cache.
- :func:`make_tiny_pi05_checkpoint` saves a ``pretrained_model`` directory (config, random weights
  and the pre/post-processors) for ``ur_ff``'s features, loadable with ``--policy.path`` or as
  ``--policy.pretrained_path`` of ``lerobot-train``.
- ``python -m tests.helpers.tiny_pi05 run TARGET ARGS...`` (the repository on ``PYTHONPATH``) runs
  ``TARGET`` in a process where the shrink is in place: a stock console script (``lerobot-train``,
  ``lerobot-rollout``: its entry point) or a Python script (a path ending in ``.py``, run as
  ``__main__``: ``benchmarks/gpu_pi05.py``, which knows nothing of this module).
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import json
import runpy
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from lerobot_ff.compat import require_supported_lerobot

TOKENIZER_REPO = "google/paligemma-3b-pt-224"
STAND_IN_COMMIT = "0" * 40  # snapshot name of the stand-in (a real one is a git sha)
VOCAB = 512  # tokens: text vocabulary of the shrunk PaliGemma (the stand-in tokenizer uses fewer)
WIDTH = 64  # hidden size of both Gemmas
DEPTH = 2  # layers of both Gemmas
HEADS = 8  # attention heads of both Gemmas, as the full ones (compute_layer_complete assumes 8)
VISION_WIDTH = 32  # SigLIP hidden size
IMAGE_SIZE = 56  # px: square image the policy resizes to (16 SigLIP patches of 14 px)
TOKENIZER_MAX_LENGTH = 64  # tokens of the prompt
ACTION_DIM = 7  # ur_ff: x.pos .. rz.pos, gripper.pos
STATE_DIM = 7
CHUNK = 50  # actions per chunk, as the full pi05
INFERENCE_STEPS = 3  # flow-matching steps (pi05: 10)


# --- the shrink --------------------------------------------------------------------------------


def _tiny_gemma(modeling):
    def get_gemma_config(variant: str):
        modeling_config = modeling.GemmaConfig(
            width=WIDTH,
            depth=DEPTH,
            mlp_dim=2 * WIDTH,
            num_heads=HEADS,
            num_kv_heads=1,
            head_dim=WIDTH // HEADS,
        )
        if variant not in ("gemma_300m", "gemma_2b"):
            raise ValueError(f"Unknown variant: {variant}")
        return modeling_config

    return get_gemma_config


def _tiny_paligemma(stock_class):
    def build(config):
        text, vision = config.text_config, config.vision_config
        text.vocab_size = VOCAB
        config._vocab_size = VOCAB  # noqa: SLF001  (as modeling_pi05 sets it)
        config.image_token_index = VOCAB - 1
        vision.hidden_size = VISION_WIDTH
        vision.intermediate_size = 2 * VISION_WIDTH
        vision.num_hidden_layers = 1
        vision.num_attention_heads = 2
        vision.projection_dim = text.hidden_size  # SigLIP tokens enter the Gemma's embedding space
        return stock_class(config=config)

    return build


def _tiny_expert(stock_class):
    def build(config):
        config.vocab_size = VOCAB
        return stock_class(config=config)

    return build


@contextlib.contextmanager
def shrunk_pi05() -> Iterator[None]:
    """Within the context, LeRobot's pi05 builds the tiny sizes of this module (then restores them)."""
    require_supported_lerobot("tests.helpers.tiny_pi05 (it replaces builders of LeRobot's modeling_pi05)")
    from lerobot.policies.pi05 import modeling_pi05 as modeling

    saved = {
        name: getattr(modeling, name)
        for name in ("get_gemma_config", "PaliGemmaForConditionalGenerationWithPiGemma", "PiGemmaForCausalLM")
    }
    modeling.get_gemma_config = _tiny_gemma(modeling)
    modeling.PaliGemmaForConditionalGenerationWithPiGemma = _tiny_paligemma(
        saved["PaliGemmaForConditionalGenerationWithPiGemma"]
    )
    modeling.PiGemmaForCausalLM = _tiny_expert(saved["PiGemmaForCausalLM"])
    try:
        yield
    finally:
        for name, value in saved.items():
            setattr(modeling, name, value)


# --- the stand-in tokenizer --------------------------------------------------------------------

_SAMPLE_PROMPTS = [
    "Task: Pick up the cube and insert it into the square hole of the fixture., "
    f"State: {' '.join(str(v) for v in range(k, 256, 37))};\nAction: "
    for k in range(37)
]


def install_stand_in_tokenizer(hub_cache: Path) -> Path:
    """Write the stand-in tokenizer for :data:`TOKENIZER_REPO` into ``hub_cache``; returns its snapshot dir."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers

    repo = Path(hub_cache) / ("models--" + TOKENIZER_REPO.replace("/", "--"))
    snapshot = repo / "snapshots" / STAND_IN_COMMIT
    if (snapshot / "tokenizer.json").exists():
        return snapshot
    snapshot.mkdir(parents=True, exist_ok=True)
    tokenizer = Tokenizer(models.BPE(unk_token=None))
    tokenizer.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False)
    tokenizer.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(
        vocab_size=VOCAB // 2,
        special_tokens=["<pad>", "<eos>", "<bos>"],
        initial_alphabet=pre_tokenizers.ByteLevel.alphabet(),
        show_progress=False,
    )
    tokenizer.train_from_iterator(_SAMPLE_PROMPTS, trainer=trainer)
    assert tokenizer.get_vocab_size() < VOCAB
    tokenizer.save(str(snapshot / "tokenizer.json"))
    (snapshot / "tokenizer_config.json").write_text(
        json.dumps(
            {
                "tokenizer_class": "PreTrainedTokenizerFast",
                "pad_token": "<pad>",
                "eos_token": "<eos>",
                "bos_token": "<bos>",
                "model_max_length": 1024,
            }
        )
    )
    # AutoTokenizer reads the repo's config.json first (the real one is a PaliGemma config).
    (snapshot / "config.json").write_text(json.dumps({"model_type": "paligemma"}))
    (repo / "refs").mkdir(exist_ok=True)
    (repo / "refs" / "main").write_text(STAND_IN_COMMIT)
    return snapshot


@contextlib.contextmanager
def use_hub_cache(hub_cache: Path) -> Iterator[None]:
    """This process looks up the hub in ``hub_cache`` within the context (huggingface_hub and
    transformers read ``huggingface_hub.constants.HF_HUB_CACHE`` at every call)."""
    from huggingface_hub import constants

    saved = constants.HF_HUB_CACHE
    constants.HF_HUB_CACHE = str(hub_cache)
    try:
        yield
    finally:
        constants.HF_HUB_CACHE = saved


# --- the checkpoint ------------------------------------------------------------------------------


def ur_ff_features(cameras: Mapping[str, tuple[int, int]]) -> tuple[dict, dict]:
    """Policy input and output features of ur_ff with ``cameras`` {name: (width, height) px}."""
    from lerobot.configs import FeatureType, PolicyFeature
    from lerobot.utils.constants import ACTION, OBS_IMAGES, OBS_STATE

    inputs = {OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(STATE_DIM,))}
    for name, (width, height) in cameras.items():
        inputs[f"{OBS_IMAGES}.{name}"] = PolicyFeature(type=FeatureType.VISUAL, shape=(3, height, width))
    outputs = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(ACTION_DIM,))}
    return inputs, outputs


def placeholder_stats(low: np.ndarray, high: np.ndarray) -> dict[str, np.ndarray]:
    """Statistics of a feature uniform in [low, high] (every key the normalisers read)."""
    low, high = np.asarray(low, dtype=np.float32), np.asarray(high, dtype=np.float32)
    span = high - low
    stats = {"min": low, "max": high, "mean": low + span / 2, "std": span / np.sqrt(12.0)}
    for q in (1, 10, 50, 90, 99):
        stats[f"q{q:02d}"] = low + span * q / 100
    return stats


def make_tiny_pi05_checkpoint(
    tmp_path: Path,
    *,
    cameras: Mapping[str, tuple[int, int]] | None = None,
    stats: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    seed: int = 0,
) -> Path:
    """Save a tiny π0.5 (random weights, seeded) for ur_ff and return its ``pretrained_model`` dir.

    ``tmp_path/hub`` receives the stand-in tokenizer (the processors load it while being built; set
    ``HF_HUB_CACHE`` to it wherever the checkpoint is loaded). ``cameras`` defaults to the
    simulation's ``front`` and ``wrist`` at 96x72 px; ``stats`` to a workspace box around the
    simulation's cube (m, rad) and a gripper in [0, 1].
    """
    import torch
    from lerobot.policies.pi05 import PI05Config, PI05Policy
    from lerobot.policies.pi05.processor_pi05 import make_pi05_pre_post_processors
    from lerobot.utils.constants import ACTION, OBS_STATE

    tmp_path = Path(tmp_path)
    hub = tmp_path / "hub"
    install_stand_in_tokenizer(hub)
    cameras = {"front": (96, 72), "wrist": (96, 72)} if cameras is None else dict(cameras)
    inputs, outputs = ur_ff_features(cameras)
    if stats is None:
        low = np.array([0.2, -0.4, 0.0, -np.pi, -np.pi, -np.pi, 0.0])
        high = np.array([0.7, 0.4, 0.5, np.pi, np.pi, np.pi, 1.0])
        stats = {OBS_STATE: placeholder_stats(low, high), ACTION: placeholder_stats(low, high)}
    config = PI05Config(
        input_features=inputs,
        output_features=outputs,
        device="cpu",
        dtype="float32",
        chunk_size=CHUNK,
        n_action_steps=CHUNK,
        num_inference_steps=INFERENCE_STEPS,
        image_resolution=(IMAGE_SIZE, IMAGE_SIZE),
        tokenizer_max_length=TOKENIZER_MAX_LENGTH,
        push_to_hub=False,
    )
    out = tmp_path / "tiny_pi05" / "pretrained_model"
    torch.manual_seed(seed)
    with use_hub_cache(hub), shrunk_pi05():
        save_checkpoint(out, PI05Policy(config), *make_pi05_pre_post_processors(config, dataset_stats=stats))
    return out


def save_checkpoint(out: Path, policy, preprocessor, postprocessor) -> None:
    """Write a policy and its processors to ``out`` as a ``pretrained_model`` directory."""
    policy.save_pretrained(out)
    preprocessor.save_pretrained(out)
    postprocessor.save_pretrained(out)


def parameter_count(policy) -> int:
    return sum(p.numel() for p in policy.parameters())


# --- stock console scripts and scripts with the shrink in place ----------------------------------


def run_under_shrink(target: str, args: list[str]) -> int:
    """Run ``target`` with ``args`` under :func:`shrunk_pi05`: the installed console script of that
    name (its entry point), or the Python script at that path (``.py``) as ``__main__``."""
    sys.argv = [target, *args]
    with shrunk_pi05():
        if target.endswith(".py"):
            sys.path.insert(0, str(Path(target).resolve().parent))  # as ``python SCRIPT`` does
            runpy.run_path(target, run_name="__main__")
            return 0
        (entry,) = [
            ep for ep in importlib.metadata.entry_points(group="console_scripts") if ep.name == target
        ]
        return int(entry.load()() or 0)


USAGE = "usage: python -m tests.helpers.tiny_pi05 run <console script | script.py> ARGS..."


def main(argv: list[str]) -> int:
    """``run TARGET ARGS``: :func:`run_under_shrink`."""
    if len(argv) >= 2 and argv[0] == "run":
        return run_under_shrink(argv[1], argv[2:])
    print(USAGE, file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
