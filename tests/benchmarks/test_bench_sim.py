"""``lerobot-ff bench sim --quick`` runs end to end and writes the documented JSON report."""

import json

import pytest

pytest.importorskip("mujoco")

from lerobot_ff.cli import main  # noqa: E402

METRICS = (
    "realtime_factor_nocam",
    "realtime_factor_cam",
    "realtime_factor_nocam_cpu",
    "realtime_factor_cam_cpu",
    "realtime_factor_cam320",
    "driver_realtime_factor_cpu",
    "lockstep_over_driver",
    "render_over_physics_cam320",
    "render_over_lockstep_cam320",
    "render_together_over_apart_cam320",
    "render_own_buffer_over_scene_buffer_cam320",
)


def test_quick_sim_benchmark_writes_realtime_factors_and_table(tmp_path, capsys):
    output = tmp_path / "sim.json"
    assert main(["bench", "sim", "--quick", "--output", str(output)]) == 0
    report = json.loads(output.read_text())
    assert report["benchmark"] == "sim" and report["quick"] is True
    metrics = report["metrics"]
    assert set(METRICS) <= set(metrics)
    assert all(metrics[key] > 0 for key in METRICS)
    assert report["runs"]["nocam"]["sim_s"] == pytest.approx(2.0, abs=0.05)
    for name, size in (("cam", [640, 480]), ("cam320", [320, 240])):
        assert report["runs"][name]["frames"] == 60  # 1 s at 30 fps, two cameras
        assert report["runs"][name]["camera_size"] == size
    assert report["driver_alone"]["periods"] == 1000
    ab = report["render_together_vs_apart"]
    assert ab["cam320"]["scene_buffer_px"] == [640, 480]  # the baseline's buffers
    assert "own_buffer_over_scene_buffer" not in ab["cam"]  # at 640 x 480 the buffers are the same
    interleaved = report["stack_vs_driver"]
    assert interleaved["blocks"] == 2 and interleaved["periods_per_block"] == 250  # 15 actions at 30 fps
    assert (
        set(report["passed"])
        == set(report["targets"])
        == {
            "realtime_factor_nocam_min",
            "driver_realtime_factor_cpu_min",
        }
    )
    table = capsys.readouterr().out
    assert "RTF" in table and "nocam" in table and "driver alone" in table and "renders over physics" in table
    assert "together in 640x480 buffers" in table and "alternating blocks" in table
