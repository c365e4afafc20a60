"""The tiny π0.5 replaces three builders of LeRobot 0.6.1's modeling_pi05: their signatures are
pinned here, another LeRobot is refused, and the stock sizes are back after the context."""

import inspect
import sys

import pytest
from lerobot.policies.pi05 import modeling_pi05

from lerobot_ff import compat
from tests.helpers import tiny_pi05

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


def test_the_launcher_says_how_to_use_it(capsys):
    assert tiny_pi05.main(["rollout"]) == 2
    assert "python -m tests.helpers.tiny_pi05 run" in capsys.readouterr().err


def test_the_launcher_runs_a_script_under_the_shrink(tmp_path, capsys, monkeypatch):
    """A script run by path sees the tiny sizes, knowing nothing of this helper; then they are gone."""
    script = tmp_path / "probe.py"
    script.write_text(
        "import sys\n"
        "from lerobot.policies.pi05 import modeling_pi05\n"
        "print(sys.argv[1:], modeling_pi05.get_gemma_config('gemma_2b').width)\n"
    )
    monkeypatch.setattr(sys, "argv", ["pytest"])
    monkeypatch.setattr(sys, "path", list(sys.path))
    assert tiny_pi05.main(["run", str(script), "--flag"]) == 0
    assert capsys.readouterr().out.strip() == f"['--flag'] {tiny_pi05.WIDTH}"
    assert modeling_pi05.get_gemma_config("gemma_2b").width > tiny_pi05.WIDTH
