"""Physics sanity of the cube-in-hole scene, in lock-step: real MuJoCo contacts, nothing teleported
during a trial (``place_cube`` only sets up the start)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

import mujoco  # noqa: E402

from lerobot_ff.sim import scene  # noqa: E402
from lerobot_ff.sim.driver import MujocoDriver  # noqa: E402
from tests.helpers.sim import (  # noqa: E402
    FIXTURE_DIMENSIONS_M,
    advance,
    drop_over_hole,
    grasp_cube,
    hole_at,
    servo_to,
)


def test_hole_leaves_one_millimetre_of_clearance(driver):
    hole = driver.hole
    assert hole.clearance == pytest.approx(1e-3, abs=1e-9)  # 41 mm hole, 40 mm cube
    assert hole.chamfer == pytest.approx(1e-3, abs=1e-9)
    assert hole.top_z - hole.bottom_z == pytest.approx(0.02)
    # tests/helpers/sim.py's copy of the dimensions, which the model-free tests use, is the model's
    for name, value in FIXTURE_DIMENSIONS_M.items():
        assert getattr(hole, name) == pytest.approx(value, abs=1e-9), name


def test_cube_dropped_in_the_hole_falls_through_and_is_deflected_by_the_cone(driver):
    drop_over_hole(driver, offset=0.0)
    state = driver.task_state()
    assert state["success"]
    assert 0.05 < state["completion_time_s"] < 0.5
    cube = state["cube_pose"]
    assert cube[2] == pytest.approx(driver.hole.cube_half, abs=1e-3)  # resting on the table
    plate_half = driver.model.geom("plate_north").size[0]
    assert np.hypot(*(cube[:2] - driver.hole.centre)) > plate_half  # out from under the fixture
    assert state["insertion_force_peak_n"] < 1e-6  # the tool never touched it


def drop_from_above(driver: MujocoDriver) -> np.ndarray:
    """Let the cube fall into the hole from above its region (as a release does) and come to rest;
    returns where it rests (3,) m."""
    hole = driver.hole
    driver.place_cube(np.array([*hole.centre, hole.top_z + hole.cube_half + scene.HOLE_REGION_ABOVE + 0.002]))
    advance(driver, 1.5)
    return driver.cube_pose()[:3]


def test_every_drop_leaves_through_a_random_gap_and_rests_clear_of_the_plate(driver):
    hole, gaps = driver.hole, scene.leg_gap_directions(driver.model, driver.data)
    palm = driver.model.geom("palm").size[:2]
    aims, rests = [], []
    for _ in range(8):
        before = driver.cone_direction
        rest = drop_from_above(driver)
        aim = driver.cone_direction
        assert aim != before  # redrawn when the cube entered the hole from above
        off_gap = np.abs(np.angle(np.exp(1j * (aim - gaps)))).min()
        assert off_gap <= scene.CONE_EXIT_SPREAD
        offset = rest[:2] - hole.centre
        assert rest[2] == pytest.approx(hole.cube_half, abs=1e-3)  # flat on the table
        # the palm, centred on the cube and turned any way, clears the plate's edge
        assert np.abs(offset).max() > hole.plate_half + np.hypot(*palm)
        assert abs(np.angle(np.exp(1j * (np.arctan2(offset[1], offset[0]) - aim)))) < np.radians(15)
        aims.append(aim)
        rests.append(rest)
    assert driver.task_state()["insertions"] == 8
    gaps_used = {int(np.argmin(np.abs(np.angle(np.exp(1j * (aim - gaps)))))) for aim in aims}
    assert len(gaps_used) >= 3
    rests = np.array(rests)
    distances = np.linalg.norm(rests[:, None, :2] - rests[None, :, :2], axis=-1)
    assert distances[np.triu_indices(len(rests), 1)].min() > 1e-3  # every resting place differs

    again = MujocoDriver(seed=0, camera_size=None)  # the same seed: the same drops
    again.connect()
    np.testing.assert_allclose(drop_from_above(again), rests[0], atol=1e-9)
    again.disconnect()


def test_aim_cone_turns_it_about_the_hole_axis_and_the_cube_follows(driver):
    model, data, hole = driver.model, driver.data, driver.hole
    np.testing.assert_allclose(
        scene.leg_gap_directions(model, data), [-np.pi / 2, 0.0, np.pi / 2, np.pi], atol=1e-9
    )
    cone = model.geom("cone")

    def vertices() -> np.ndarray:
        first, count = model.mesh_vertadr[cone.dataid[0]], model.mesh_vertnum[cone.dataid[0]]
        local = model.mesh_vert[first : first + count] @ data.geom_xmat[cone.id].reshape(3, 3).T
        return local + data.geom_xpos[cone.id] - [*hole.centre, 0.0]

    modelled = vertices()
    for aim in (-np.pi / 2, 0.0, 0.3, np.pi / 2):
        driver.aim_cone(aim)
        mujoco.mj_forward(model, data)
        assert scene.cone_drop_direction(model, data) == pytest.approx(aim, abs=1e-9)
        turned = vertices()
        np.testing.assert_allclose(turned[:, 2], modelled[:, 2], atol=1e-9)  # about the vertical
        np.testing.assert_allclose(  # the same shape around the axis
            np.sort(np.hypot(turned[:, 0], turned[:, 1])),
            np.sort(np.hypot(modelled[:, 0], modelled[:, 1])),
            atol=1e-9,
        )
    drop_over_hole(driver, offset=0.0)  # placed in the hole region: the cone keeps its aim
    assert driver.cone_direction == pytest.approx(np.pi / 2)
    assert driver.cube_pose()[1] - hole.centre[1] > hole.plate_half + hole.cube_half  # out towards +y
    with pytest.raises(ValueError, match="direction must be a finite angle"):
        driver.aim_cone(float("nan"))


@pytest.mark.parametrize(("offset", "yaw"), [(0.002, 0.0), (0.005, 0.0), (0.0, np.radians(10))])
def test_cube_off_the_hole_by_more_than_the_clearance_does_not_fall_through(driver, offset, yaw):
    drop_over_hole(driver, offset=offset, yaw=yaw)
    state = driver.task_state()
    assert not state["success"] and state["completion_time_s"] is None
    assert state["cube_pose"][2] > driver.hole.bottom_z  # jammed in or resting on the plate


def test_gripper_lifts_and_carries_the_cube(driver):
    grasp = grasp_cube(driver)
    cube_in_hand = driver.cube_pose()[:3] - driver.read_state().tcp_pose[:3]
    carry = grasp.copy()
    carry[2] += 0.15
    servo_to(driver, carry, 1.0)
    driver.command_twist(np.array([0.3, 0.1, 0.0, 0.0, 0.0, 0.0]), acceleration=2.0, dt=driver.period_s)
    advance(driver, 0.8)
    driver.stop()
    advance(driver, 0.3)
    tcp = driver.read_state().tcp_pose[:3]
    assert tcp[2] > 0.15
    np.testing.assert_allclose(driver.cube_pose()[:3] - tcp, cube_in_hand, atol=2e-3)  # held, not dropped


def test_pressing_the_held_cube_on_the_rim_registers_the_insertion_force(driver):
    grasp_cube(driver)
    hole = driver.hole
    lift = driver.read_state().tcp_pose.copy()
    lift[2] += 0.2
    servo_to(driver, lift, 1.0)
    assert driver.task_state()["insertion_force_peak_n"] < 1e-6  # carrying is not inserting
    tcp_above_cube = driver.read_state().tcp_pose[2] - driver.cube_pose()[2]
    above = lift.copy()
    above[:2] = np.array(hole.centre) + [0.008, 0.0]  # 8 mm off: the cube lands on the rim
    above[2] = hole.top_z + hole.cube_half + tcp_above_cube + 0.01
    servo_to(driver, above, 1.5)
    press = above.copy()
    press[2] -= 0.012  # 2 mm into the plate: the servo pushes
    servo_to(driver, press, 0.5)
    state = driver.task_state()
    assert not state["success"]
    assert state["cube_in_hole_region"]
    assert state["insertion_force_peak_n"] > 5.0
    assert driver.read_state().wrench[2] > 5.0  # the plate pushes the tool up


def test_task_monitor_latches_success_and_keeps_the_peak():
    hole = hole_at(0.0, 0.0)
    monitor = scene.TaskMonitor(hole, start_t=10.0)
    monitor.update(10.5, np.array([0.3, 0.0, 0.16]), force_n=4.0)  # far away: not counted
    assert monitor.insertion_force_peak_n == 0.0
    monitor.update(11.0, np.array([0.0, 0.0, 0.16]), force_n=6.0)
    monitor.update(11.1, np.array([0.0, 0.0, 0.14]), force_n=3.0)
    monitor.update(11.5, np.array([0.01, 0.0, 0.10]), force_n=0.0)
    monitor.update(12.0, np.array([0.2, 0.0, 0.02]), force_n=0.0)  # rolled away: still a success
    assert monitor.success and monitor.completion_time_s == pytest.approx(1.5)
    assert monitor.insertion_force_peak_n == 6.0
    assert monitor.insertions == 1


def test_task_monitor_counts_trials_in_a_row_not_a_cube_lying_beside_the_fixture():
    hole = hole_at(0.0, 0.0)
    monitor = scene.TaskMonitor(hole, start_t=0.0)
    monitor.update(1.0, np.array([0.05, 0.0, 0.02]), force_n=0.0)  # on the table, under the plate's edge
    assert monitor.insertions == 0 and not monitor.success  # it never came through the hole
    for trial in range(3):
        for k, z in enumerate((0.16, 0.14, 0.10, 0.02)):  # into the hole, through it, onto the table
            monitor.update(2.0 + trial + 0.1 * k, np.array([0.0, 0.0, z]), force_n=0.0)
        monitor.update(2.5 + trial, np.array([0.17, 0.0, 0.02]), force_n=0.0)  # rolled off the cone
    assert monitor.insertions == 3
    assert monitor.completion_time_s == pytest.approx(2.2)  # the first time through (z = 0.10)


def test_insertion_force_is_the_push_of_the_fixture_not_the_tools_inertia(driver):
    grasp_cube(driver)
    hole = driver.hole
    lift = driver.read_state().tcp_pose.copy()
    lift[2] += 0.2
    servo_to(driver, lift, 1.0)
    tcp_above_cube = driver.read_state().tcp_pose[2] - driver.cube_pose()[2]
    above = lift.copy()
    above[:2] = hole.centre
    above[2] = hole.top_z + hole.cube_half + tcp_above_cube + 0.006  # cube 6 mm above the plate
    servo_to(driver, above, 1.5)
    assert driver.task_state()["cube_in_hole_region"]
    raw_peak = 0.0
    for direction in (1.0, -1.0, 1.0, -1.0):  # shake sideways hard, without touching
        driver.command_twist(
            np.array([0.25 * direction, 0, 0, 0, 0, 0]), acceleration=8.0, dt=driver.period_s
        )
        for _ in range(40):
            driver.wait_period(driver.init_period())
            raw_peak = max(raw_peak, float(np.linalg.norm(driver.read_state().wrench[:3])))
    state = driver.task_state()
    assert state["cube_in_hole_region"] and not state["success"]
    assert raw_peak > 3.0  # the sensor feels the tool's own inertia ...
    assert state["insertion_force_peak_n"] < 1.0  # ... the insertion force does not (cube weight + inertia)
