"""The stock async-inference client (``python -m lerobot.async_inference.robot_client``) with
``--robot.type=ur_ff``: the plugin, loaded by the client's ``register_third_party_plugins()``, learns
the policy the client names, and ``ur_ff`` refuses one trained for another controller when the client
connects it, before the robot starts and before any server is asked (none runs here)."""

from __future__ import annotations

import pytest

from lerobot_ff.robots.ur_ff.policy_guard import OPT_IN
from tests.e2e.cli import run_cli
from tests.helpers.checkpoints import FPS, recorded_sidecar, trained_checkpoint

pytestmark = pytest.mark.slow


def test_the_stock_client_refuses_a_policy_trained_for_another_controller(tmp_path):
    model = trained_checkpoint(tmp_path, "fd_policy", recorded_sidecar("finite_difference"))
    output = run_cli(
        "lerobot.async_inference.robot_client",
        "--robot.type=ur_ff",
        "--robot.backend=mujoco",
        "--robot.reference_mode=position",
        f"--robot.action_fps={FPS}",
        "--robot.sim_cameras={}",
        f"--robot.calibration_dir={tmp_path / 'calibration'}",
        "--policy_type=act",
        f"--pretrained_name_or_path={model}",
        "--actions_per_chunk=10",
        f"--fps={int(FPS)}",
        "--server_address=127.0.0.1:1",  # never reached
        cwd=tmp_path,
        python_module=True,
        fails=True,
    )
    assert "PolicyMismatchError: ur_ff refuses to execute this policy (trained on local/demos)" in output
    assert "position-only" in output and OPT_IN in output
    assert "Robot connected and ready" not in output  # refused at connect
