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
    for run in report["runs"].values():
        assert len(run["samples_s"]) == report["settings"]["repeats"] == 1
        assert run["ratio_to_baseline"] == run["median_s"] / baseline
    assert set(report["passed"]) == expected - {"baseline"}
    for name, met in report["passed"].items():
        assert met == (report["runs"][name]["median_s"] <= report["targets"]["median_s_max"])
    assert report["metrics"]["slowest_command"] in report["passed"]
    table = capsys.readouterr().out
    assert "x baseline" in table and "convert --help" in table
