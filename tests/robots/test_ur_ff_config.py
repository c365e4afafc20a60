"""UrFfConfig's safety flags are SafetyLimits' fields (derived, not copied) and parse flat on the CLI."""

from __future__ import annotations

import dataclasses

import draccus
import numpy as np
import pytest
from lerobot.robots.config import RobotConfig

from lerobot_ff.control import SafetyLimits
from lerobot_ff.robots.ur_ff import UrFfConfig
from lerobot_ff.robots.ur_ff.config_ur_ff import CELL_WORKSPACE_MAX_M, CELL_WORKSPACE_MIN_M, safety_limits


@dataclasses.dataclass
class _Cli:
    robot: RobotConfig


def test_every_safety_limit_is_a_config_field_with_its_default():
    config = UrFfConfig()
    for limit in dataclasses.fields(SafetyLimits):
        if limit.name.startswith("workspace_"):
            continue
        assert getattr(config, limit.name) == limit.default, limit.name
    assert config.workspace_min_m == list(CELL_WORKSPACE_MIN_M)
    assert config.workspace_max_m == list(CELL_WORKSPACE_MAX_M)
    assert safety_limits(config) == dataclasses.replace(
        SafetyLimits(), workspace_min_m=CELL_WORKSPACE_MIN_M, workspace_max_m=CELL_WORKSPACE_MAX_M
    )


def test_safety_flags_parse_flat_and_reach_the_limits():
    args = [
        "--robot.type=ur_ff",
        "--robot.max_linear_speed_mps=0.3",
        "--robot.force_threshold_n=null",
        "--robot.reference_error_m=0.02",
        "--robot.workspace_min_m=[-0.5, -0.4, 0.1]",
    ]
    config = draccus.parse(_Cli, args=args).robot
    assert isinstance(config, UrFfConfig)
    limits = safety_limits(config)
    assert limits.max_linear_speed_mps == 0.3
    assert limits.force_threshold_n is None
    assert limits.reference_error_m == 0.02
    np.testing.assert_array_equal(limits.workspace_min_m, (-0.5, -0.4, 0.1))
    assert limits.workspace_max_m == CELL_WORKSPACE_MAX_M


def test_a_bad_limit_is_refused_by_safety_limits():
    with pytest.raises(ValueError, match="max_step_m"):
        safety_limits(UrFfConfig(max_step_m=0.0))


@pytest.mark.parametrize(
    "args, in_own_process",
    [
        ([], True),  # a real UR: the loop out of the LeRobot process's GIL unless told otherwise
        (["--robot.control_process=false"], False),
        (["--robot.backend=mujoco"], False),  # lock-step: the loop is stepped from send_action
        (["--robot.backend=mujoco", "--robot.control_process=false"], False),
    ],
)
def test_the_control_process_is_the_default_on_the_rtde_backend_only(args, in_own_process):
    """(True on the simulation is refused: test_ur_ff_robot.py::test_bad_config_is_rejected.)"""
    config = draccus.parse(_Cli, args=["--robot.type=ur_ff", *args]).robot
    assert config.runs_control_process is in_own_process
