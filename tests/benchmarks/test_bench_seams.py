"""``lerobot-ff bench seams --quick`` runs both engines' real queue logic in both modes and writes
the seam table; in spline mode the reference acceleration never jumps (C2: a tick-to-tick change
is jerk x 2 ms), in finite_difference mode there is none to jump."""

import json

from lerobot_ff.benchmarks.seams import CONTROL_HZ, ENGINES, MODES
from lerobot_ff.cli import main


def test_quick_seams_benchmark_writes_every_engine_and_mode(tmp_path):
    output = tmp_path / "seams.json"
    assert main(["bench", "seams", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["quick"] is True
    rows = {(r["mode"], r["engine"]): r for r in report["rows"]}
    assert set(rows) == {(m, e) for m in MODES for e in ENGINES}
    for row in rows.values():
        assert row["seams"] >= 2
    for engine in ENGINES:
        fd, spline = rows["finite_difference", engine], rows["spline", engine]
        assert fd["acceleration_jump_seam_max_mps2"] == 0.0  # linear interpolation: no acceleration
        # one tick of the largest jerk a 3 mm / 0.25 Hz motion at 15 Hz knots can have (< 100 m/s^3)
        assert spline["acceleration_jump_seam_max_mps2"] < 100.0 / CONTROL_HZ
    assert {f"{m}/velocity_jump_seam_ratio_rtc_over_ff_rtc" for m in MODES} <= set(report["metrics"])
