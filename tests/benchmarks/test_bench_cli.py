"""``lerobot-ff bench cli --quick`` times every help command beside its baseline and writes the JSON."""

import json

from lerobot_ff.cli import SUBCOMMANDS, main


def test_quick_cli_benchmark_times_every_help_beside_the_baseline(tmp_path, capsys):
    output = tmp_path / "cli.json"
    assert main(["bench", "cli", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["benchmark"] == "cli" and report["quick"] is True
    expected = {"baseline", "--help", *(f"{name} --help" for name in SUBCOMMANDS)}
    assert set(report["runs"]) == expected
    baseline = report["runs"]["baseline"]["median_s"]
    for name, run in report["runs"].items():
        assert len(run["samples_s"]) == report["settings"]["repeats"] == 2
        assert run["ratio_to_baseline"] == run["median_s"] / baseline
        assert (run["median_s"] <= 1.0) == report["passed"].get(name, run["median_s"] <= 1.0)
    assert set(report["passed"]) == expected - {"baseline"}
    assert report["metrics"]["slowest_command"] in report["passed"]
    table = capsys.readouterr().out
    assert "x baseline" in table and "convert --help" in table
