"""The tiny π0.5 replaces three builders of LeRobot 0.6.1's modeling_pi05: their signatures are
pinned here, another LeRobot is refused, and the stock sizes are back after the context."""

import inspect

import pytest
from lerobot.policies.pi05 import modeling_pi05

from lerobot_ff import compat, tiny_pi05

REPLACED = {  # name in modeling_pi05 -> the parameters the tiny builders are called with
    "get_gemma_config": ("variant",),
    "PaliGemmaForConditionalGenerationWithPiGemma": ("self", "config"),
    "PiGemmaForCausalLM": ("self", "config", "kwargs"),
}


@pytest.mark.parametrize("name", sorted(REPLACED))
def test_the_replaced_builders_have_the_pinned_parameters(name):
    stock = getattr(modeling_pi05, name)
    function = stock.__init__ if inspect.isclass(stock) else stock
    assert tuple(inspect.signature(function).parameters) == REPLACED[name]


def test_the_shrink_is_undone_after_the_context():
    stock = {name: getattr(modeling_pi05, name) for name in REPLACED}
    with tiny_pi05.shrunk_pi05():
        assert modeling_pi05.get_gemma_config("gemma_2b").width == tiny_pi05.WIDTH
        assert all(getattr(modeling_pi05, name) is not stock[name] for name in REPLACED)
    assert all(getattr(modeling_pi05, name) is stock[name] for name in REPLACED)
    assert modeling_pi05.get_gemma_config("gemma_2b").width > tiny_pi05.WIDTH


def test_another_lerobot_is_refused(monkeypatch):
    monkeypatch.setattr(compat, "installed_lerobot_version", lambda: "0.7.0")
    with pytest.raises(compat.UnsupportedLeRobotVersion, match="tiny_pi05"):
        with tiny_pi05.shrunk_pi05():
            pass


def test_the_command_line_says_how_to_use_it(capsys):
    assert tiny_pi05.main(["rollout"]) == 2
    assert "python -m lerobot_ff.tiny_pi05 make DIR" in capsys.readouterr().err
