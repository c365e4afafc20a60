"""The placement probe and the failure cause of a trial (lerobot_ff.sim.placement): on constructed
cube motions and trials (every cause reachable), on real drops and grasps in the MuJoCo scene, and
on a short trial of the scripted operator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lerobot_ff.sim.placement import (
    ATTEMPT_HEIGHT_M,
    CAUSES,
    LIFT_M,
    Placement,
    PlacementProbe,
    capture_m,
    cube_tilt_and_yaw,
    failure_cause,
)
from tests.helpers.sim import advance, drop_over_hole, grasp_cube, hole_at, servo_to

HOLE = hole_at(0.15, 0.5)
LEVEL = np.eye(3)


def rotation_about(axis: int, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` rad about base axis ``axis`` (0 x, 1 y, 2 z)."""
    c, s = math.cos(angle), math.sin(angle)
    i, j = [k for k in range(3) if k != axis]
    rotation = np.eye(3)
    rotation[i, i], rotation[i, j], rotation[j, i], rotation[j, j] = c, -s, s, c
    return rotation


def placement_at(dx: float, dy: float = 0.0) -> Placement:
    return Placement(time_s=5.0, offset_xy_m=(dx, dy), tilt_rad=0.0, yaw_rad=0.0)


def test_the_capture_is_half_the_clearance_plus_the_chamfer():
    assert capture_m(HOLE) == pytest.approx(0.0005 + 0.001)
    assert placement_at(0.0015, -0.0015).within_capture(HOLE)  # per axis, not radial
    assert not placement_at(0.0, 0.0016).within_capture(HOLE)
    assert placement_at(0.003, 0.004).offset_m == pytest.approx(0.005)


TRIAL = {"success": False, "force_stopped": False, "lifted": True, "placement": None, "cube_held": True}
CASES = [
    ({"success": True, "placement": placement_at(0.0)}, "success"),
    ({"success": True, "force_stopped": True}, "success"),  # through the hole before the stop
    ({"force_stopped": True, "placement": placement_at(0.0005)}, "force_stop"),
    ({"force_stopped": True, "lifted": False}, "force_stop"),
    ({"lifted": False, "cube_held": False}, "never_grasped"),
    ({"placement": placement_at(0.002)}, "placed_off_axis"),
    ({"placement": placement_at(0.0, -0.0016), "cube_held": False}, "placed_off_axis"),
    ({"placement": placement_at(0.001, 0.0014)}, "jammed"),
    ({"cube_held": False}, "dropped_in_transfer"),
    ({}, "timeout"),
]


@pytest.mark.parametrize(("trial", "cause"), CASES)
def test_a_trial_has_the_first_cause_that_applies(trial, cause):
    assert failure_cause(HOLE, **{**TRIAL, **trial}) == cause


def test_every_cause_is_reachable():
    assert {cause for _, cause in CASES} == set(CAUSES)


def lower(probe: PlacementProbe, x: float, y: float, rotation=LEVEL, step_m=0.0001) -> int:
    """Lower the cube's centre from 0.25 m to 0.10 m at (x, y), one ``step_m`` per period (t = step
    number); returns the step at which the probe recorded an attempt (-1: none)."""
    for step, z in enumerate(np.arange(0.25, 0.10, -step_m)):
        probe.update(float(step), np.array([x, y, z]), rotation)
        if probe.placement is not None:
            return step
    return -1


def test_the_attempt_is_the_first_period_at_the_plates_height_over_the_opening():
    probe = PlacementProbe(HOLE, start_t=-2.0, rest_z=HOLE.cube_half)
    probe.update(0.0, np.array([-0.1, 0.45, HOLE.cube_half + LIFT_M]), LEVEL)
    assert not probe.lifted  # not more than LIFT_M above its rest
    x, y = HOLE.centre[0] + 0.002, HOLE.centre[1] - 0.001
    step = lower(probe, x, y)
    assert probe.lifted
    bottom = 0.25 - step * 0.0001 - HOLE.cube_half
    assert HOLE.top_z + ATTEMPT_HEIGHT_M - 0.0001 - 1e-9 < bottom <= HOLE.top_z + ATTEMPT_HEIGHT_M + 1e-9
    placement = probe.placement
    assert placement.time_s == pytest.approx(step + 2.0)  # s since the trial's start
    assert placement.offset_xy_m == pytest.approx((0.002, -0.001))
    assert (placement.tilt_rad, placement.yaw_rad) == pytest.approx((0.0, 0.0))
    probe.update(step + 1.0, np.array([*HOLE.centre, 0.16]), LEVEL)
    assert probe.placement is placement  # the first attempt stays


def test_a_tilted_cube_reaches_the_plate_with_its_lowest_corner_first():
    tilt = 0.1
    level, tilted = (PlacementProbe(HOLE, 0.0, HOLE.cube_half) for _ in range(2))
    steps = [
        lower(probe, *HOLE.centre, rotation)
        for probe, rotation in ((level, LEVEL), (tilted, rotation_about(0, tilt)))
    ]
    extra = HOLE.cube_half * (math.cos(tilt) + math.sin(tilt) - 1)  # m the corner reaches below a level face
    assert steps[0] - steps[1] == pytest.approx(extra / 0.0001, abs=1)
    assert tilted.placement.tilt_rad == pytest.approx(tilt)


@pytest.mark.parametrize(
    ("angle_axis", "angle", "tilt", "yaw"),
    [
        (0, 0.1, 0.1, 0.0),
        (2, 0.1, 0.0, 0.1),
        (2, 0.1 + math.pi / 2, 0.0, 0.1),
        (2, -0.3, 0.0, -0.3),
        (1, math.pi / 2 + 0.05, 0.05, 0.0),
    ],
)
def test_tilt_and_yaw_do_not_depend_on_which_face_is_down(angle_axis, angle, tilt, yaw):
    assert cube_tilt_and_yaw(rotation_about(angle_axis, angle)) == pytest.approx((tilt, yaw), abs=1e-9)


def test_no_attempt_under_the_plate_or_clear_of_the_opening():
    reach = HOLE.half_width + HOLE.chamfer + HOLE.cube_half  # the cube's footprint overlaps the opening
    probe = PlacementProbe(HOLE, 0.0, HOLE.cube_half)
    probe.update(0.0, np.array([*HOLE.centre, HOLE.cube_half]), LEVEL)  # on the table under the fixture
    assert probe.placement is None
    assert lower(probe, HOLE.centre[0] + reach + 0.0005, HOLE.centre[1]) == -1  # on the plate beside it
    assert lower(probe, HOLE.centre[0], HOLE.centre[1] + reach - 0.0005) > 0  # overlapping by 0.5 mm
    assert probe.placement.offset_xy_m[1] == pytest.approx(reach - 0.0005)


# --- in the MuJoCo scene -------------------------------------------------------------------------


def test_a_cube_dropped_on_the_axis_goes_through_and_its_placement_comes_first(driver):
    drop_over_hole(driver, offset=0.0)
    outcome, state = driver.trial_outcome(force_stopped=False), driver.task_state()
    assert outcome["cause"] == "success" and outcome["cube_lifted"] and not outcome["cube_held"]
    assert outcome["placement"]["offset_m"] < 1e-4 and outcome["placement"]["tilt_rad"] < 0.01
    assert outcome["placement"]["time_s"] < state["completion_time_s"]
    assert driver.trial_outcome(force_stopped=True)["cause"] == "success"  # through before any stop


@pytest.mark.parametrize(
    ("offset", "cause"),
    [(0.0005, "success"), (0.001, "jammed"), (0.003, "placed_off_axis")],
)
def test_a_cube_released_beside_the_axis_goes_in_jams_on_the_chamfer_or_rests_on_the_plate(
    driver, offset, cause
):
    """Released 3 mm above the plate and nothing pushing it: within the clearance it falls through,
    on the chamfer (1 mm off) it stops there, beyond the chamfer it rests on the flat plate."""
    drop_over_hole(driver, offset=offset)
    outcome = driver.trial_outcome(force_stopped=False)
    assert outcome["placement"]["offset_xy_m"] == pytest.approx([offset, 0.0], abs=2e-4)
    assert outcome["cause"] == cause
    if cause != "success":
        assert driver.trial_outcome(force_stopped=True)["cause"] == "force_stop"


def test_a_cube_left_alone_was_never_grasped_and_one_let_go_after_the_lift_was_dropped(driver):
    advance(driver, 0.3)
    assert driver.trial_outcome(False) == {
        "cause": "never_grasped", "cube_lifted": False, "cube_held": False, "placement": None
    }  # fmt: skip
    lift = grasp_cube(driver).copy()
    assert driver.trial_outcome(False)["cube_held"]
    lift[2] += 2 * LIFT_M
    servo_to(driver, lift, 0.8)
    outcome = driver.trial_outcome(False)
    assert outcome["cause"] == "timeout" and outcome["cube_lifted"] and outcome["cube_held"]
    driver.gripper.move(0.0)
    advance(driver, 0.8)
    assert driver.cube_pose()[2] == pytest.approx(driver.hole.cube_half, abs=1e-3)  # back on the table
    assert driver.trial_outcome(False)["cause"] == "dropped_in_transfer"


def test_a_trial_of_the_scripted_operator_succeeds_from_a_placement_within_the_capture():
    """A real trial: ``ff_scripted`` drives ``ur_ff`` (MuJoCo, lock-step) until the cube is through."""
    pytest.importorskip("mujoco")
    from lerobot_ff.teleoperators.ff_scripted import FfScripted, FfScriptedConfig
    from tests.helpers.robots import operator_robot

    robot = operator_robot("finite_difference", 15.0, seed=0)
    teleop = FfScripted(FfScriptedConfig(rate_hz=15.0, action_space="pose", seed=0, id="op"))
    teleop.connect()
    robot.connect()
    try:
        for _ in range(20 * 15):
            robot.get_observation()
            robot.send_action(teleop.get_action())
            if robot.driver.task_state()["success"]:
                break
        outcome, state = robot.driver.trial_outcome(False), robot.driver.task_state()
        hole = robot.driver.hole
    finally:
        robot.disconnect()
        teleop.disconnect()
    assert state["success"] and outcome["cause"] == "success" and outcome["cube_lifted"]
    placement = outcome["placement"]
    assert max(map(abs, placement["offset_xy_m"])) <= capture_m(hole)
    assert 0 < placement["time_s"] < state["completion_time_s"]
