"""``lerobot-ff bench fuzz --quick`` runs end to end: every mode fuzzed, no breach, no misjudged action,
the robot recovers, and the JSON carries the baseline ratio, each run's box, rate and seed, and per
mode the worst of each peak with the run that produced it."""

import json

import pytest

from lerobot_ff.cli import main

pytest.importorskip("mujoco")


def test_quick_fuzz_benchmark_finds_no_breach_and_writes_the_report(tmp_path, capsys):
    output = tmp_path / "fuzz.json"
    assert main(["bench", "fuzz", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["benchmark"] == "fuzz" and report["quick"] is True
    rows = {row["mode"]: row for row in report["modes"]}
    assert set(rows) == {"position", "finite_difference", "spline", "stream"}
    for row in rows.values():
        assert row["actions"] == report["settings"]["actions_per_run"] == 200 and row["runs"] == 1
        assert row["accepted"] > 0 and row["rejected"] > 0
        assert row["total_breaches"] == 0 and not row["misjudged"] and not row["errors"]
        assert row["recovered"] and row["ticks"] > 500
        assert row["ratio_vs_plain"] == pytest.approx(row["fuzz_actions_per_s"] / row["plain_actions_per_s"])
        worst = row["worst"]["tcp_outside_box_m"]
        assert worst["value"] <= report["settings"]["box_tolerance_m"]
        assert worst["workspace_min_m"] == report["settings"]["boxes"][0][0] and worst["seed"] == 0
    assert [run["mode"] for run in report["runs"]] == report["settings"]["modes"]
    assert report["metrics"]["total_breaches"] == 0 and all(report["passed"].values())
    assert set(report["targets"]) == set(report["passed"])
    table = capsys.readouterr().out
    assert "breaches" in table and "worst TCP beyond the box" in table and "outward mm/s" in table
