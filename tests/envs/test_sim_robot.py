"""The simulated cell's robot (``lerobot_ff.envs.sim_robot``): one builder for every entry point, the
cell's workspace box, and why its reach check at connect is off (measured with the check itself)."""

from __future__ import annotations

import ast
import logging
from pathlib import Path

import pytest

pytest.importorskip("mujoco")

import lerobot_ff  # noqa: E402
from lerobot_ff.control.reach import check_box  # noqa: E402
from lerobot_ff.envs.sim_robot import sim_robot_config  # noqa: E402
from lerobot_ff.robots.ur_ff import UrFf  # noqa: E402
from lerobot_ff.robots.ur_ff.config_ur_ff import CELL_WORKSPACE_MAX_M, CELL_WORKSPACE_MIN_M  # noqa: E402
from lerobot_ff.sim.scene import CUBE_START_X, CUBE_START_Y  # noqa: E402

DROP_REACH_M = 0.22  # sim.scene: a drop through the cone rests 0.15-0.22 m from the hole axis
PACKAGE = Path(lerobot_ff.__file__).parent


@pytest.fixture(scope="module")
def robot():
    robot = UrFf(sim_robot_config(sim_seed=0, id="test"))
    robot.connect()
    yield robot
    robot.disconnect()


def test_the_cell_keeps_its_box_and_connects_without_a_warning(caplog):
    config = sim_robot_config(sim_seed=0, id="test")
    assert config.backend == "mujoco" and config.workspace_reach_check == "off"
    assert tuple(config.workspace_min_m) == CELL_WORKSPACE_MIN_M
    assert tuple(config.workspace_max_m) == CELL_WORKSPACE_MAX_M
    robot = UrFf(config)
    with caplog.at_level(logging.WARNING):
        robot.connect()
        robot.disconnect()
    assert not [record for record in caplog.records if record.levelno >= logging.WARNING], caplog.text
    with pytest.raises(ValueError, match="workspace_reach_check"):
        sim_robot_config(workspace_reach_check="warn")


def reach(robot, low, high):
    """The connect check's answer for the box ``low``..``high`` (m), the tool as it is at home."""
    driver = robot.driver
    rotvec = driver.read_state().tcp_pose[3:]
    return check_box(
        driver.solve_pose,
        low,
        high,
        rotvec,
        robot.limits.max_linear_speed_mps,
        driver.joint_speed_limit_radps,
    )


def test_the_arm_follows_neither_in_the_cells_box_nor_in_one_holding_where_the_cube_goes(robot):
    cell = reach(robot, CELL_WORKSPACE_MIN_M, CELL_WORKSPACE_MAX_M)
    assert (cell.checked, len(cell.unreachable), len(cell.too_fast)) == (27, 24, 3)
    hole_x, hole_y = robot.driver.hole.centre
    home_z = robot.driver.read_state().tcp_pose[2]
    cube_half = robot.driver.hole.cube_half
    task = reach(
        robot,
        (CUBE_START_X[0] - cube_half, min(CUBE_START_Y[0], hole_y - DROP_REACH_M) - cube_half, 0.0),
        (hole_x + DROP_REACH_M + cube_half, hole_y + DROP_REACH_M + cube_half, home_z),
    )
    assert not task.ok, task.describe()
    # a trial's start (the cube's start area, the fixture's plate, up to the home pose) alone it follows
    plate = hole_x + robot.driver.hole.plate_half
    assert reach(robot, (CUBE_START_X[0], CUBE_START_Y[0], 0.0), (plate, CUBE_START_Y[1], home_z)).ok


def test_nothing_else_builds_the_simulated_robot():
    """Only the builder (and the robot's own package) spell ``UrFfConfig(backend="mujoco", ...)``."""
    builders = []
    for path in PACKAGE.rglob("*.py"):
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] in ("robots", "benchmarks") or relative == Path("envs/sim_robot.py"):
            continue  # the benchmarks build their own: left to a change of theirs
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "UrFfConfig":
                builders.append(str(relative))
    assert not builders
