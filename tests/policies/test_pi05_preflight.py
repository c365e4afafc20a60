"""The tiny π0.5 of tests/helpers loads its own weights, and the preflight refuses a π0.5 whose
weights or tokenizer are missing, or whose weights did not load, instead of LeRobot 0.6.1's silent
random model."""

from __future__ import annotations

import shutil

import pytest
import torch
from safetensors.torch import load_file, save_file

from lerobot_ff import preflight
from tests.helpers.tiny_pi05 import TOKENIZER_REPO, parameter_count, shrunk_pi05, use_hub_cache


def load(checkpoint):
    from lerobot.policies.pi05 import PI05Policy

    return PI05Policy.from_pretrained(checkpoint)


def test_the_tiny_pi05_loads_its_saved_weights(tiny_pi05):
    checkpoint, hub = tiny_pi05
    saved = load_file(checkpoint / preflight.WEIGHTS_FILE)
    with use_hub_cache(hub), shrunk_pi05():
        policy = load(checkpoint)
    assert 1e5 < parameter_count(policy) < 1e6  # the real PI05Policy, shrunk (full: 4.1e9)
    state = policy.state_dict()
    assert set(saved) == set(state)
    for key, value in saved.items():
        torch.testing.assert_close(state[key], value, rtol=0, atol=0, msg=key)


def test_the_preflight_wraps_pi05_from_pretrained_once():
    from lerobot.policies.pi05 import PI05Policy

    assert preflight.install() and preflight.install()
    assert hasattr(PI05Policy.from_pretrained, "lerobot_ff_stock")
    assert not hasattr(PI05Policy.from_pretrained.lerobot_ff_stock, "lerobot_ff_stock")


def test_missing_weights_stop_with_what_is_missing(tiny_pi05, tmp_path):
    checkpoint, hub = tiny_pi05
    broken = tmp_path / "pretrained_model"
    shutil.copytree(checkpoint, broken)
    (broken / preflight.WEIGHTS_FILE).unlink()
    with (
        use_hub_cache(hub),
        shrunk_pi05(),
        pytest.raises(preflight.Pi05PreflightError, match="model.safetensors"),
    ):
        load(broken)
    with (
        use_hub_cache(tmp_path / "empty_hub"),
        pytest.raises(
            preflight.Pi05PreflightError,
            match=r"lerobot/pi05_base/model.safetensors not found in the Hugging Face cache.*hf download lerobot/pi05_base",
        ),
    ):
        load(preflight.BASE_MODEL)


def test_a_missing_tokenizer_stops_with_how_to_get_it(tiny_pi05, tmp_path):
    checkpoint, _ = tiny_pi05
    with (
        use_hub_cache(tmp_path / "empty_hub"),
        shrunk_pi05(),
        pytest.raises(
            preflight.Pi05PreflightError, match=rf"{TOKENIZER_REPO}.*gated.*hf auth login.*--include"
        ),
    ):
        load(checkpoint)


@pytest.mark.parametrize("damage", ["drop a tensor", "wrong shape"])
def test_weights_that_do_not_load_are_refused_not_replaced_by_random_ones(tiny_pi05, tmp_path, damage):
    checkpoint, hub = tiny_pi05
    broken = tmp_path / "pretrained_model"
    shutil.copytree(checkpoint, broken)
    tensors = load_file(broken / preflight.WEIGHTS_FILE)
    key = sorted(k for k in tensors if k.endswith("action_out_proj.weight"))[0]
    if damage == "drop a tensor":
        del tensors[key]
    else:
        tensors[key] = torch.zeros(3, 3)
    save_file(tensors, broken / preflight.WEIGHTS_FILE)
    with use_hub_cache(hub), shrunk_pi05(), pytest.raises(preflight.Pi05PreflightError, match="did not load"):
        load(broken)


def test_the_wrapped_pi05_internals_are_the_ones_of_lerobot_0_6_1():
    """The preflight wraps PI05Policy.from_pretrained (this signature, which calls load_state_dict on
    the model it builds) and checks the tokenizer repo processor_pi05 asks for."""
    import inspect

    from lerobot.policies.pi05 import PI05Policy, processor_pi05

    stock = PI05Policy.from_pretrained.lerobot_ff_stock
    assert list(inspect.signature(stock).parameters)[1:] == [
        "pretrained_name_or_path",
        "config",
        "force_download",
        "resume_download",
        "proxies",
        "token",
        "cache_dir",
        "local_files_only",
        "revision",
        "strict",
        "kwargs",
    ]
    assert "model.load_state_dict(" in inspect.getsource(stock)
    assert f'tokenizer_name="{preflight.TOKENIZER_REPO}"' in inspect.getsource(processor_pi05)
