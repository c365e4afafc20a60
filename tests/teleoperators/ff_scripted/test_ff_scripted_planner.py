"""The scripted operator's pure planning logic: minimum-jerk segments, yaw helpers, phase machine,
reaction delay, update rate and B-spline outputs (no LeRobot objects, no MuJoCo)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_ff.sim.scene import CUBE_START_X, CUBE_START_Y
from lerobot_ff.teleoperators.ff_scripted.operator import ScriptedOperator
from lerobot_ff.teleoperators.ff_scripted.planner import (
    SEARCH_PATTERN,
    Perception,
    Phase,
    PhaseMachine,
    Skill,
    face_yaw,
    minimum_jerk,
    move_duration,
    square_yaw,
    tool_down,
    yaw_of,
)
from lerobot_ff.trajectory.so3 import rotvec_difference
from tests.helpers.operator import CUBE, HOLE, HOME


def test_minimum_jerk_starts_and_ends_at_rest_with_the_textbook_peak_speed():
    start = HOME.copy()
    goal = np.concatenate([[0.1, 0.3, 0.2], tool_down(0.8)])
    for t in (0.0, 1.2):
        _, twist, acc = minimum_jerk(start, goal, 1.2, t)
        np.testing.assert_allclose(twist, 0, atol=1e-12)
        np.testing.assert_allclose(acc, 0, atol=1e-12)
    np.testing.assert_allclose(minimum_jerk(start, goal, 1.2, 5.0)[0][:3], goal[:3])
    assert np.linalg.norm(rotvec_difference(minimum_jerk(start, goal, 1.2, 5.0)[0][3:], goal[3:])) < 1e-9
    pose, twist, _ = minimum_jerk(start, goal, 1.2, 0.6)
    distance = np.linalg.norm(goal[:3] - start[:3])
    assert np.linalg.norm(twist[:3]) == pytest.approx(1.875 * distance / 1.2)
    np.testing.assert_allclose(pose[:3], (start[:3] + goal[:3]) / 2)
    assert yaw_of(pose[3:]) == pytest.approx(0.4)  # halfway round the fixed axis


def test_move_duration_keeps_the_peak_speeds():
    goal = HOME.copy()
    goal[0] += 0.3
    assert move_duration(HOME, goal, 0.5, 1.0, 0.1) == pytest.approx(1.875 * 0.3 / 0.5)
    turn = HOME.copy()
    turn[3:] = tool_down(1.0)
    assert move_duration(HOME, turn, 0.5, 2.0, 0.1) == pytest.approx(1.875 * 1.0 / 2.0)
    assert move_duration(HOME, HOME, 0.5, 1.0, 0.25) == 0.25


@pytest.mark.parametrize("yaw", [-2.5, -0.7, 0.0, 0.4, 3.0])
def test_yaw_round_trip_and_square_folding(yaw):
    assert math.remainder(yaw_of(tool_down(yaw)) - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    folded = square_yaw(yaw)
    assert -math.pi / 4 <= folded < math.pi / 4
    assert math.remainder(folded - yaw, math.pi / 2) == pytest.approx(0.0, abs=1e-9)


def test_face_yaw_of_a_cube_lying_on_any_face():
    for yaw in (-0.7, 0.0, 0.3, 1.2):
        upright = Rotation.from_euler("z", yaw).as_rotvec()
        assert face_yaw(upright) == square_yaw(yaw_of(upright))  # the x axis's heading, as before
        for tumble in ("x", "y"):  # rolled a quarter turn: one side face now lies on the table
            for quarter in (np.pi / 2, -np.pi / 2, np.pi):
                rolled = (Rotation.from_euler("z", yaw) * Rotation.from_euler(tumble, quarter)).as_rotvec()
                assert math.remainder(face_yaw(rolled) - yaw, math.pi / 2) == pytest.approx(0.0, abs=1e-9)


def seen(t, tcp, cube=CUBE, gripper=0.0) -> Perception:
    return Perception(t, np.asarray(tcp, float), np.asarray(cube, float), gripper)


def test_phase_machine_picks_the_cube_where_it_lies():
    machine = PhaseMachine(HOLE)
    step = machine.decide(seen(0.0, HOME), move_done=True)
    assert step.phase is Phase.APPROACH and step.gripper == 0.0
    skill = machine.skill
    np.testing.assert_allclose(step.goal[:2], CUBE[:2])
    assert step.goal[2] == pytest.approx(skill.grasp_height_m + skill.hover_m)  # cube bottom at z = 0
    assert square_yaw(yaw_of(step.goal[3:]) - 0.3) == pytest.approx(0.0, abs=1e-9)  # fingers on faces
    # not there yet (the robot lags): keep waiting
    assert machine.decide(seen(1.0, HOME), move_done=True).goal is None
    step = machine.decide(seen(1.1, machine._goal), move_done=True)
    assert step.phase is Phase.DESCEND and step.goal[2] == pytest.approx(skill.grasp_height_m)


def test_approach_from_the_start_position_goes_straight_to_the_cube():
    """A reset trial (robot at home, cube in the start area) is planned as it always was."""
    machine = PhaseMachine(HOLE)
    for x in CUBE_START_X:
        for y in CUBE_START_Y:
            cube = np.array([x, y, 0.02, 0.0, 0.0, 0.0])
            above = machine._above_cube(seen(0.0, HOME, cube))
            assert not machine._crosses_fixture(HOME[:3], above[:3])


def passes_low_over_the_plate(machine, start, goal, reach) -> bool:
    """The straight TCP move start -> goal comes within ``reach`` m of the plate below its top."""
    for s in np.linspace(0.0, 1.0, 200):
        point = start[:3] + s * (goal[:3] - start[:3])
        if point[2] - machine.fingertip_offset_m < HOLE.top_z and HOLE.over_footprint(point, reach):
            return True
    return False


@pytest.mark.parametrize("side", [(1, 0), (0, 1), (-1, 0), (0, -1)])
def test_approach_from_above_the_hole_keeps_its_height_until_clear_of_the_plate(side):
    """After a drop the cube lies beside the fixture: the hand goes over at the retreat height,
    then straight down to hover above the cube."""
    machine = PhaseMachine(HOLE)
    over_hole = np.concatenate([[*HOLE.centre, HOLE.top_z + machine.skill.retreat_m], tool_down(0.0)])
    cube = np.array([HOLE.centre[0] + 0.17 * side[0], HOLE.centre[1] + 0.17 * side[1], 0.02, 0, 0, 0.1])
    palm_half_diagonal = math.hypot(0.055, 0.025)
    straight = machine._above_cube(seen(0.0, over_hole, cube))
    assert passes_low_over_the_plate(machine, over_hole, straight, palm_half_diagonal)  # what it avoids
    step = machine.decide(seen(0.0, over_hole, cube), move_done=True)
    assert step.phase is Phase.APPROACH
    np.testing.assert_allclose(step.goal[:2], cube[:2])
    assert step.goal[2] == pytest.approx(over_hole[2])  # the height kept
    via = step.goal
    assert machine.decide(seen(0.5, over_hole, cube), move_done=False).goal is None  # on its way
    step = machine.decide(seen(1.0, via, cube), move_done=True)
    assert step.phase is Phase.APPROACH
    np.testing.assert_allclose(step.goal, straight)  # then down to hover above the cube
    for start, goal in ((over_hole, via), (via, straight)):
        assert not passes_low_over_the_plate(machine, start, goal, palm_half_diagonal)
    step = machine.decide(seen(1.5, straight, cube), move_done=True)
    assert step.phase is Phase.DESCEND


def test_phase_machine_moves_to_where_the_cube_went():
    machine = PhaseMachine(HOLE)
    machine.decide(seen(0.0, HOME), move_done=False)
    pushed = CUBE.copy()
    pushed[0] += 0.05
    step = machine.decide(seen(0.1, HOME, pushed), move_done=False)
    assert step.phase is Phase.APPROACH and step.goal[0] == pytest.approx(pushed[0])


def grasped_machine(gripper: float = 0.55, skill: Skill | None = None):
    """A machine that has closed on the cube at the grasp pose (gripper settled at ``gripper``)."""
    machine = PhaseMachine(HOLE, skill)
    machine.decide(seen(0.0, HOME), move_done=True)
    machine.decide(seen(0.1, machine._goal), move_done=True)  # -> DESCEND
    grasp = machine._goal.copy()
    assert machine.decide(seen(0.2, grasp), move_done=True).phase is Phase.GRASP
    t, step = 0.3, None
    while step is None or step.phase is Phase.GRASP:
        step = machine.decide(seen(t, grasp, gripper=gripper), move_done=True)
        t += 0.05
    return machine, grasp, step, t


def test_grasp_waits_for_the_fingers_then_lifts_above_the_fixture():
    machine, grasp, step, _ = grasped_machine()
    assert step.phase is Phase.LIFT and step.gripper == 1.0
    assert step.goal[2] - grasp[2] == pytest.approx(
        HOLE.top_z + machine.skill.lift_clearance_m
    )  # cube bottom


def test_grasp_that_closes_on_nothing_opens_and_tries_again():
    _, _, step, _ = grasped_machine(gripper=1.0)
    assert step.phase is Phase.RELEASE and step.gripper == 0.0


def test_a_cube_left_behind_on_the_lift_is_released_and_picked_again():
    machine, grasp, step, t = grasped_machine()
    lifted = step.goal
    step = machine.decide(seen(t, lifted, CUBE, gripper=0.55), move_done=True)  # cube still on the table
    assert step.phase is Phase.RELEASE and step.gripper == 0.0


class HeldCube:
    """The cube rigidly held as grasped at TCP pose ``grasp``: perceptions for any TCP pose."""

    def __init__(self, grasp: np.ndarray, cube: np.ndarray = CUBE):
        tool = Rotation.from_rotvec(grasp[3:])
        self.offset = tool.inv().apply(cube[:3] - grasp[:3])  # tool frame
        self.relative = tool.inv() * Rotation.from_rotvec(cube[3:])
        self.slip = np.zeros(3)  # m, base frame

    def seen(self, t: float, tcp: np.ndarray) -> Perception:
        tool = Rotation.from_rotvec(tcp[3:])
        cube = np.concatenate(
            [tcp[:3] + tool.apply(self.offset) + self.slip, (tool * self.relative).as_rotvec()]
        )
        return Perception(t, np.asarray(tcp, float), cube, 0.55)


def decide_until_move(machine, perceive, t0: float):
    """Decide every 50 ms (robot at rest at the perceived pose) until the machine moves the hand."""
    for k in range(40):
        step = machine.decide(perceive(t0 + 0.05 * k), move_done=True)
        if step.goal is not None:
            return step, t0 + 0.05 * k
    raise AssertionError(f"no move decided, phase {machine.phase}")


def test_transfer_align_insert_release_with_a_correction():
    machine, grasp, step, t = grasped_machine()
    cube = HeldCube(grasp)
    step, t = decide_until_move(machine, lambda t: cube.seen(t, step.goal), t)
    assert step.phase is Phase.TRANSFER
    over = step.goal
    held = cube.seen(t, over).cube_pose
    np.testing.assert_allclose(held[:2], HOLE.centre, atol=1e-9)  # grasp offset compensated
    assert square_yaw(yaw_of(held[3:])) == pytest.approx(0.0, abs=1e-9)  # square to the hole
    step, t = decide_until_move(machine, lambda t: cube.seen(t, over), t)
    assert step.phase is Phase.ALIGN and step.speed_mps == machine.skill.near_speed_mps
    above = step.goal
    assert cube.seen(t, above).cube_pose[2] - HOLE.cube_half == pytest.approx(
        HOLE.top_z + machine.skill.align_gap_m
    )
    cube.slip[:] = (0.001, 0.0, 0.0)  # the cube hangs 1 mm off: the operator moves the hand back by that
    step, t = decide_until_move(machine, lambda t: cube.seen(t, above), t)
    assert step.phase is Phase.ALIGN and step.speed_mps == machine.skill.fine_speed_mps
    np.testing.assert_allclose(step.goal[:3] - above[:3], [-0.001, 0.0, 0.0], atol=1e-9)
    corrected = step.goal
    step, t = decide_until_move(machine, lambda t: cube.seen(t, corrected), t)
    assert step.phase is Phase.INSERT and step.gripper == 1.0
    assert corrected[2] - step.goal[2] == pytest.approx(
        machine.skill.align_gap_m + machine.skill.insert_depth_m
    )
    inserted = step.goal
    step = machine.decide(cube.seen(t + 0.5, inserted), move_done=True)
    assert step.phase is Phase.RELEASE and step.gripper == 0.0


def test_a_jammed_insertion_backs_up_and_aligns_again():
    machine, grasp, step, t = grasped_machine()
    cube = HeldCube(grasp)
    for _ in range(3):  # transfer, align, insert
        goal = step.goal
        step, t = decide_until_move(machine, lambda t, goal=goal: cube.seen(t, goal), t)
    assert step.phase is Phase.INSERT
    stuck = step.goal.copy()
    stuck[2] += machine.skill.insert_depth_m  # the robot cannot get down: the cube sits on the rim
    step, t = decide_until_move(machine, lambda t: cube.seen(t, stuck), t)
    assert step.phase is Phase.ALIGN
    assert t > machine.skill.jam_timeout_s


def test_a_jammed_insertion_searches_around_the_jam_then_aligns_again():
    """With a search step the operator pecks: up to the alignment gap, over to the next point of the
    pattern around where it first jammed, down again; once every point jammed it aligns again."""
    step_m = 0.002
    machine, grasp, step, t = grasped_machine(skill=Skill(search_step_m=step_m))
    skill, cube = machine.skill, HeldCube(grasp)
    for _ in range(3):  # transfer, align, insert
        goal = step.goal
        step, t = decide_until_move(machine, lambda t, goal=goal: cube.seen(t, goal), t)
    assert step.phase is Phase.INSERT
    first, lift = step.goal.copy(), skill.align_gap_m + skill.insert_depth_m
    for offset in SEARCH_PATTERN:
        stuck = step.goal.copy()
        stuck[2] += skill.insert_depth_m  # the cube sits on the plate
        step, t = decide_until_move(machine, lambda t, stuck=stuck: cube.seen(t, stuck), t)
        assert step.phase is Phase.SEARCH and step.gripper == 1.0
        np.testing.assert_allclose(step.goal[:2] - first[:2], np.array(offset) * step_m, atol=1e-12)
        assert step.goal[2] == pytest.approx(first[2] + lift)
        over = step.goal
        step, t = decide_until_move(machine, lambda t, over=over: cube.seen(t, over), t)
        assert step.phase is Phase.INSERT and step.goal[2] == pytest.approx(first[2])
        np.testing.assert_allclose(step.goal[:2], over[:2])
    stuck = step.goal.copy()
    stuck[2] += skill.insert_depth_m
    step, t = decide_until_move(machine, lambda t: cube.seen(t, stuck), t)
    assert step.phase is Phase.ALIGN  # the pattern is spent: look again


def test_a_search_that_finds_the_hole_releases_the_cube():
    machine, grasp, step, t = grasped_machine(skill=Skill(search_step_m=0.002))
    cube = HeldCube(grasp)
    for _ in range(3):
        goal = step.goal
        step, t = decide_until_move(machine, lambda t, goal=goal: cube.seen(t, goal), t)
    stuck = step.goal.copy()
    stuck[2] += machine.skill.insert_depth_m
    step, t = decide_until_move(machine, lambda t: cube.seen(t, stuck), t)
    over = step.goal
    step, t = decide_until_move(machine, lambda t: cube.seen(t, over), t)
    assert step.phase is Phase.INSERT
    inserted = step.goal
    assert machine.decide(cube.seen(t + 0.5, inserted), move_done=True).phase is Phase.RELEASE


def test_operator_publishes_at_its_rate_and_acts_on_what_it_saw_a_reaction_ago():
    operator = ScriptedOperator(HOLE, rate_hz=5.0, reaction_delay_s=0.2)
    published = []
    for k in range(60):  # 20 ms calls for 1.2 s
        t = 0.02 * k
        operator.observe(seen(t, HOME))
        if operator.step(t):
            published.append(t)
    np.testing.assert_allclose(np.diff(published), 0.2, atol=1e-9)
    assert operator.phase is Phase.APPROACH
    # the last decision (at t = 1.18 s) acted on the perception of 0.2 s before
    assert operator.machine._last.t == pytest.approx(1.18 - 0.2)


def test_bspline_outputs_lead_the_hand_by_the_lookahead():
    hand = ScriptedOperator(HOLE, rate_hz=10.0, reaction_delay_s=0.0)
    points = ScriptedOperator(HOLE, rate_hz=10.0, reaction_delay_s=0.0, action_space="bspline")
    poses, controls = [], []
    for k in range(20):
        t = 0.1 * k
        for operator, out in ((hand, poses), (points, controls)):
            operator.observe(seen(t, HOME))
            operator.step(t)
            out.append(operator.output_pose.copy())
    poses, controls = np.array(poses), np.array(controls)
    # after the first decision both follow the same plan; control point k ~ hand pose k + 2
    segment = points._segment
    for k in range(3, 15):
        pose, _, acc = segment.sample(0.1 * k + 0.2)
        np.testing.assert_allclose(controls[k, :3], pose[:3] - 0.01 / 6 * acc[:3], atol=1e-12)
    assert np.abs(controls[5:12, :3] - poses[7:14, :3]).max() < 0.01


def test_misjudgements_of_the_cube_follow_the_seed():
    def first_goal(seed, error):
        operator = ScriptedOperator(HOLE, skill=Skill(perception_error_m=error), seed=seed)
        operator.observe(seen(0.0, HOME))
        operator.step(0.0)
        return operator._segment.goal

    exact = first_goal(0, 0.0)
    np.testing.assert_allclose(exact[:2], CUBE[:2])
    np.testing.assert_array_equal(first_goal(3, 0.001), first_goal(3, 0.001))
    off = first_goal(3, 0.001)[:2] - CUBE[:2]
    assert 0 < np.linalg.norm(off) < 0.005
    assert np.linalg.norm(first_goal(4, 0.001)[:2] - CUBE[:2] - off) > 1e-6


def test_operator_refuses_bad_settings():
    with pytest.raises(ValueError, match="rate_hz"):
        ScriptedOperator(HOLE, rate_hz=0.0)
    with pytest.raises(ValueError, match="action_space"):
        ScriptedOperator(HOLE, action_space="joints")
    with pytest.raises(ValueError, match="needs a rate_hz"):
        ScriptedOperator(HOLE, rate_hz=None, action_space="bspline")
    with pytest.raises(ValueError, match="reaction_delay_s"):
        ScriptedOperator(HOLE, reaction_delay_s=-0.1)
    with pytest.raises(RuntimeError, match="seen nothing"):
        ScriptedOperator(HOLE).step(0.0)


def test_skill_defaults_are_gentle_enough_for_the_safety_limits():
    skill = Skill()
    assert skill.speed_mps < 0.5  # ur_ff's default max_linear_speed_mps
    assert skill.fine_speed_mps < skill.near_speed_mps < skill.speed_mps
