"""``lerobot-ff bench control --quick`` runs end to end and writes the documented JSON report."""

import json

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
