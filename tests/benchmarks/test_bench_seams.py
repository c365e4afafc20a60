"""``lerobot-ff bench seams --quick`` runs both engines' real queue logic in both modes on the
lock-step MuJoCo ``ur_ff`` and writes the seam table from the robot's control telemetry: every
action period has its 33 or 34 ticks of 500 Hz control, the stand-in policy's motion is tracked
without the reference going stale, in spline mode the reference acceleration never jumps (C2: a
tick-to-tick change is jerk x 2 ms) and ``ff_rtc``'s seams stay below the stock queue's, in
finite_difference mode there is no acceleration to jump."""

import json

from lerobot_ff.benchmarks.seams import CONTROL_HZ, ENGINES, FPS, MODES
from lerobot_ff.cli import main


def test_quick_seams_benchmark_measures_the_simulated_robot(tmp_path):
    output = tmp_path / "seams.json"
    assert main(["bench", "seams", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["quick"] is True
    assert report["settings"]["robot"].startswith("ur_ff, MuJoCo backend, lock-step")
    rows = {(r["mode"], r["engine"]): r for r in report["rows"]}
    assert set(rows) == {(m, e) for m in MODES for e in ENGINES}
    ticks = CONTROL_HZ / FPS
    for row in rows.values():
        assert row["seams"] >= 2
        # the telemetry holds every period's ticks, idle periods (before the first chunk) included
        assert row["ticks_per_period_min"] == int(ticks) and row["ticks_per_period_max"] == int(ticks) + 1
        assert row["empty_queue_periods"] > 0  # the cold start: nothing sent, the control loop ran on
        assert row["stale_ticks_after_start"] == 0  # once actions flow, the reference never goes stale
        assert 0.0 < row["tcp_velocity_jump_inside_max_mps"]  # the measured TCP moved
    for engine in ENGINES:
        fd, spline = rows["finite_difference", engine], rows["spline", engine]
        assert fd["acceleration_jump_seam_max_mps2"] == 0.0  # linear interpolation: no acceleration
        # one tick of the largest jerk a 3 mm / 0.25 Hz motion at 15 Hz knots can have (< 100 m/s^3)
        assert spline["acceleration_jump_seam_max_mps2"] < 100.0 / CONTROL_HZ
    for mode in MODES:
        # ff_rtc starts the first chunk where the robot waits: the robot then tracks the motion
        # within every limit, mm-level (the stock queue's start-up step is not asserted on)
        ours = rows[mode, "ff_rtc"]
        assert ours["limited_ticks_after_start"] == 0 and ours["tracking_error_max_m"] < 5e-3
    stock, ours = rows["spline", "rtc"], rows["spline", "ff_rtc"]
    assert ours["acceleration_jump_seam_max_mps2"] < stock["acceleration_jump_seam_max_mps2"]
    assert {f"{m}/velocity_jump_seam_ratio_rtc_over_ff_rtc" for m in MODES} <= set(report["metrics"])
