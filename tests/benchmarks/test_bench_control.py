"""``lerobot-ff bench control --quick`` runs end to end and writes the documented JSON report."""

import json

import pytest

from lerobot_ff.cli import main

METRICS = ("tick_median_us", "tick_p99_us", "period_error_p99_ms", "overruns", "scheduling")


def test_quick_control_benchmark_writes_metrics_targets_and_table(tmp_path, capsys):
    output = tmp_path / "control.json"
    assert main(["bench", "control", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["quick"] is True and report["benchmark"] == "control"
    metrics = report["metrics"]
    assert set(METRICS) <= set(metrics)
    assert 0 < metrics["tick_median_us"] <= metrics["tick_p99_us"] < 1e5
    assert 0 <= metrics["period_error_p99_ms"] < 1e3
    realtime = report["realtime"][metrics["scheduling"]]
    # never more ticks than 500 Hz periods while the thread ran (more than 1 s when the machine is busy)
    assert 0 < metrics["realtime_ticks"] <= realtime["thread_s"] * 500 + 1
    assert (
        set(report["targets"])
        == set(report["passed"])
        == {
            "tick_median_us_max",
            "tick_p99_us_max",
            "period_error_p99_ms_max",
        }
    )
    assert all(isinstance(ok, bool) for ok in report["passed"].values())
    modes = {row["mode"] for row in report["tick"]}
    assert modes == {"position", "finite_difference", "spline", "stream"}
    assert "normal" in report["realtime"] and {"cpu_count", "numpy"} <= set(report["machine"])
    table = capsys.readouterr().out
    assert "median us" in table and "period error" in table


@pytest.mark.slow
def test_quick_control_benchmark_under_load_reports_every_condition_beside_idle(tmp_path, capsys):
    """--load: idle, the policy, the cameras, both, both in another process, and the loop in its own
    process idle and beside both, in one run; every condition reports period error, late ticks and
    the longest command gap; each load really ran."""
    output = tmp_path / "control.json"
    assert main(["bench", "control", "--quick", "--load", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    runs = report["load"]
    assert list(runs) == [
        "idle",
        "policy",
        "cameras",
        "both",
        "both_other_process",
        "idle_control_process",
        "both_control_process",
    ]
    for stats in runs.values():
        assert 0 < stats["ticks"] <= stats["thread_s"] * 500 + 1  # paced: no more than 500 Hz periods
        assert stats["longest_command_gap_ms"] >= 1.9  # at least one period between two commands
        assert 0 <= stats["late_ticks"] < stats["ticks"]
    assert runs["idle"]["load"] == {}
    assert runs["policy"]["load"]["policy"]["inferences"] >= 1
    assert runs["cameras"]["load"]["cameras"]["frames"] >= 2
    assert (
        set(runs["both"]["load"])
        == set(runs["both_other_process"]["load"])
        == set(runs["both_control_process"]["load"])
        == {"policy", "cameras"}
    )
    assert runs["idle_control_process"]["load"] == {}
    assert [name for name, stats in runs.items() if stats["control_process"]] == [
        "idle_control_process",
        "both_control_process",
    ]
    metrics = report["metrics"]
    assert metrics["load_longest_command_gap_ms"] == max(
        runs[name]["longest_command_gap_ms"] for name in ("policy", "cameras", "both")
    )
    assert (
        metrics["control_process_load_longest_command_gap_ms"]
        == (runs["both_control_process"]["longest_command_gap_ms"])
    )
    # ur_ff's default on a real UR is the loop in its own process: its verdict is that condition's
    assert (
        metrics["ur_ff_default_load_longest_command_gap_ms"]
        == metrics["control_process_load_longest_command_gap_ms"]
    )
    assert report["settings"]["load"]["ur_ff_default"] == "both_control_process"
    assert {
        "load_period_error_p99_ms_max",
        "load_command_gap_periods_max",
        "control_process_load_period_error_p99_ms_max",
        "control_process_load_command_gap_periods_max",
        "ur_ff_default_load_command_gap_periods_max",
    } <= set(report["passed"])
    assert "longest command gap" in capsys.readouterr().out


def test_load_is_an_option_of_the_control_benchmark_only(tmp_path, capsys):
    assert main(["bench", "sim", "--quick", "--load", "--output", str(tmp_path / "sim.json")]) == 2
    assert "--load is an option of `bench control` only" in capsys.readouterr().out
    assert not (tmp_path / "sim.json").exists()
