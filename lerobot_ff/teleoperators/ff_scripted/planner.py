"""The scripted operator's planning logic: minimum-jerk segments and the phase machine.

Pure numpy (no LeRobot, no MuJoCo). The operator behaves like the paper's human: it looks at the
scene (the TCP pose, the cube pose and the gripper, as it saw them a reaction time ago), moves its
hand along smooth point-to-point segments (minimum jerk, speed-limited), and before each next step
waits until the robot has actually got there. Poses are ``(6,)`` base-frame position (m) and
rotation vector (rad); the tool points down and turns about the vertical only.

Trials follow one another without a reset: after a drop the operator picks the cube wherever the
cone sent it. When the straight way to it would pass low over the fixture (it starts above the
hole), the hand keeps its height until it is above the cube, then descends.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from lerobot_ff.sim.scene import HoleGeometry
from lerobot_ff.trajectory.so3 import compose_rotvec, rotation_matrix, rotvec_difference

PATH_SAMPLES = 33  # points along a straight move checked against the fixture's footprint
# The search's points around the first jam, in units of Skill.search_step_m: the four sides first,
# then the corners (a step of 2 mm with a 1.5 mm catch of the chamfer covers errors up to 3 mm).
SEARCH_PATTERN = ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1))


def minimum_jerk(start: np.ndarray, goal: np.ndarray, duration: float, t: float):
    """Pose (6,), twist (6,) and acceleration (6,) at ``t`` s into a minimum-jerk move of
    ``duration`` s from pose ``start`` to ``goal``; the rotation turns about the fixed axis of
    ``R_goal R_start^T``. Before 0 it is at ``start``, after ``duration`` at ``goal``, at rest."""
    tau = min(max(t / duration, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2 / duration
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / duration**2
    turn = rotvec_difference(goal[3:], start[3:])
    delta = np.concatenate([goal[:3] - start[:3], turn])
    pose = np.empty(6)
    pose[:3] = start[:3] + s * delta[:3]
    pose[3:] = compose_rotvec(s * turn, start[3:])
    return pose, ds * delta, dds * delta


def move_duration(
    start: np.ndarray, goal: np.ndarray, speed: float, angular_speed: float, shortest: float
) -> float:
    """s: the minimum-jerk duration whose peak speed (1.875 distance / duration) stays within
    ``speed`` m/s and ``angular_speed`` rad/s, at least ``shortest`` s."""
    distance = float(np.linalg.norm(goal[:3] - start[:3]))
    angle = float(np.linalg.norm(rotvec_difference(goal[3:], start[3:])))
    return max(shortest, 1.875 * distance / speed, 1.875 * angle / angular_speed)


@dataclass(frozen=True)
class Segment:
    """A minimum-jerk move from ``start`` to ``goal`` (poses (6,)) beginning at ``t0`` s."""

    t0: float
    duration: float
    start: np.ndarray
    goal: np.ndarray

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    def sample(self, t: float):
        """(pose, twist, acceleration) at time ``t`` s."""
        return minimum_jerk(self.start, self.goal, self.duration, t - self.t0)


def tool_down(yaw: float) -> np.ndarray:
    """Rotation vector (3,) of the tool pointing down (tool z = -base z), turned by ``yaw`` rad."""
    return math.pi * np.array([math.cos(yaw / 2), math.sin(yaw / 2), 0.0])


def yaw_of(rotvec: np.ndarray) -> float:
    """rad: heading of the frame's x axis in the base xy plane."""
    angle = float(np.linalg.norm(rotvec))
    if angle < 1e-12:
        return 0.0
    kx, ky, kz = np.asarray(rotvec) / angle
    c, s = math.cos(angle), math.sin(angle)
    return math.atan2(ky * kx * (1 - c) + kz * s, c + kx * kx * (1 - c))


def square_yaw(yaw: float) -> float:
    """rad: ``yaw`` folded onto [-pi/4, pi/4] (a square looks the same every quarter turn)."""
    return (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4


def face_yaw(rotvec: np.ndarray) -> float:
    """rad in [-pi/4, pi/4]: heading of the side faces of a cube lying on any face, from its rotation
    vector: of its x axis, or of its y axis when the x axis points up or down (the cube rolled)."""
    rotation = rotation_matrix(rotvec)
    if abs(rotation[2, 0]) < math.sqrt(0.5):
        return square_yaw(yaw_of(rotvec))
    return square_yaw(math.atan2(rotation[1, 1], rotation[0, 1]))


@dataclass(frozen=True)
class Perception:
    """What the operator saw at time ``t`` (s, the driver's clock)."""

    t: float
    tcp_pose: np.ndarray  # (6,) robot TCP, base frame
    cube_pose: np.ndarray  # (6,) cube centre and orientation, base frame
    gripper: float  # measured gripper position, 0 open .. 1 closed


@dataclass(frozen=True)
class Skill:
    """How the operator moves (m, rad, s). Defaults: an unhurried but practised human."""

    speed_mps: float = 0.45  # peak speed of a free move
    angular_speed_radps: float = 1.2
    near_speed_mps: float = 0.12  # peak speed of the last descent to just above the hole
    fine_speed_mps: float = 0.05  # peak speed of alignment corrections and of the insertion
    shortest_move_s: float = 0.25
    hover_m: float = 0.04  # fingertips above the cube's top before descending to it
    grasp_height_m: float = 0.022  # fingertips above the cube's bottom when grasping
    lift_clearance_m: float = 0.03  # cube's bottom above the plate's top while carrying
    align_gap_m: float = 0.003  # cube's bottom above the plate's top before inserting
    insert_depth_m: float = 0.012  # cube's bottom below the plate's top when released
    retreat_m: float = 0.06  # fingertips above the plate after releasing (the clearance height)
    hand_reach_m: float = 0.07  # the hand's reach around the TCP (palm half-diagonal 60 mm + 10 mm):
    # below the clearance height the TCP keeps this far from the plate's footprint
    arrive_tolerance_m: float = 0.015  # robot "there" after a free move (above the cube, lifted, carried)
    place_tolerance_m: float = 0.002  # robot "there" with the fingers around the cube / over the hole
    align_tolerance_m: float = 0.0004  # cube centred on the hole before inserting
    align_tolerance_rad: float = 0.006
    settle_speed_mps: float = 0.01  # cube "at rest"
    grip_wait_s: float = 0.15  # a reading unchanged this long: done moving (gripper, cube, robot)
    jam_timeout_s: float = 1.0  # no progress this long after an insertion move: jammed, retry
    max_corrections: int = 6  # alignment corrections before inserting anyway
    perception_error_m: float = 0.0006  # standard deviation of the operator's judgement of the cube's x, y
    # Lateral spacing of the search after a jam: the cube is lifted to the alignment gap, moved to the
    # next point of SEARCH_PATTERN around where it jammed and inserted again (a peck search, as people
    # feel for a hole). 0: no search, after a jam the operator backs up and aligns again.
    search_step_m: float = 0.0
    # s: a search point's insertion counts as jammed after this (instead of jam_timeout_s)
    search_wait_s: float = 0.3


class Phase(enum.Enum):
    APPROACH = "approach"  # above the cube, fingers turned to its faces (not low over the fixture)
    DESCEND = "descend"  # fingertips around the cube
    GRASP = "grasp"  # close, wait for the fingers to stop
    LIFT = "lift"  # straight up, above the fixture
    TRANSFER = "transfer"  # over the hole, cube turned square to it
    ALIGN = "align"  # just above the hole, centred (closed loop on the cube)
    INSERT = "insert"  # down into the hole (compliance does the rest)
    SEARCH = "search"  # jammed: up to the alignment gap and over to the next point around the jam
    RELEASE = "release"  # open, wait for the fingers
    RETREAT = "retreat"  # up, clear of the fixture
    WAIT = "wait"  # watch the cube until it rests, then start over


@dataclass(frozen=True)
class Step:
    """What the operator decides on seeing a perception: the phase to be in, where to move the
    hand (None: keep the current move), how fast, and the gripper command (0 open, 1 closed)."""

    phase: Phase
    goal: np.ndarray | None
    gripper: float
    speed_mps: float | None = None  # peak speed of the move; None: the free-move speed


class PhaseMachine:
    """Decides the next move from (delayed) perceptions. ``fingertip_offset_m``: how far the
    fingertips lie beyond the TCP along the tool axis (0 when the TCP is at the fingertips)."""

    def __init__(self, hole: HoleGeometry, skill: Skill | None = None, fingertip_offset_m: float = 0.0):
        self.hole = hole
        self.skill = skill or Skill()
        self.fingertip_offset_m = float(fingertip_offset_m)
        self.phase = Phase.APPROACH
        self.trials_completed = 0  # cubes seen through the hole
        self.corrections = 0  # alignment corrections in the current ALIGN
        self._since = 0.0  # s (perception clock): the phase began
        self._done_since: float | None = None  # s: first perception after the hand's move ended
        self._still_since: float | None = None  # s: the watched quantity stopped changing
        self._grasp_offset = np.zeros(3)  # cube centre from the TCP, tool frame, m
        self._detour = False  # the approach is heading for the point above the cube at clearance height
        self._last: Perception | None = None
        self._goal: np.ndarray | None = None
        self._cube_speed = 0.0  # m/s, from the last two perceptions
        self._search_centre: np.ndarray | None = None  # (2,) m: the insertion's (x, y) at the first jam
        self._searched = 0  # points of SEARCH_PATTERN tried since
        self._tcp_speed = 0.0

    def decide(self, seen: Perception, move_done: bool) -> Step:
        """The step for perception ``seen``; ``move_done``: the hand's current move has ended."""
        self._speeds(seen)
        if move_done and self._done_since is None:
            self._done_since = seen.t
        return getattr(self, f"_{self.phase.value}")(seen, move_done)

    # --- phases ---------------------------------------------------------------------------------

    def _approach(self, seen, move_done) -> Step:
        if self._goal is None or self._cube_moved(seen):
            return self._enter(Phase.APPROACH, seen, self._approach_goal(seen), 0.0)
        if self._arrived(seen, move_done) and self._cube_speed < self.skill.settle_speed_mps:
            if self._detour:  # above the cube, clear of the plate: now down to the hover height
                self._detour = False
                return self._enter(Phase.APPROACH, seen, self._above_cube(seen), 0.0)
            return self._enter(Phase.DESCEND, seen, self._grasp_pose(seen), 0.0)
        return self._stay(0.0)

    def _descend(self, seen, move_done) -> Step:
        if self._cube_moved(seen):
            return self._enter(Phase.APPROACH, seen, self._above_cube(seen), 0.0)
        if self._arrived(seen, move_done, tolerance=self.skill.place_tolerance_m):
            return self._enter(Phase.GRASP, seen, None, 1.0)
        return self._stay(0.0)

    def _grasp(self, seen, move_done) -> Step:
        if not self._settled(seen.t, abs(seen.gripper - self._last_gripper) < 1e-3):
            return self._stay(1.0)
        if seen.gripper > 0.9:  # closed on nothing: the cube is not between the fingers
            return self._enter(Phase.RELEASE, seen, None, 0.0)
        self._grasp_offset = self._cube_in_tool(seen)
        return self._enter(Phase.LIFT, seen, self._lift_pose(seen), 1.0)

    def _lift(self, seen, move_done) -> Step:
        if not self._holding(seen):
            return self._enter(Phase.RELEASE, seen, None, 0.0)
        if self._arrived(seen, move_done):
            return self._enter(Phase.TRANSFER, seen, self._over_hole(seen), 1.0)
        return self._stay(1.0)

    def _transfer(self, seen, move_done) -> Step:
        if not self._holding(seen):
            return self._enter(Phase.RELEASE, seen, None, 0.0)
        if self._arrived(seen, move_done):
            self._grasp_offset = self._cube_in_tool(seen)
            self.corrections = 0
            self._search_centre, self._searched = None, 0
            over = self._over_hole(seen, self.skill.align_gap_m)
            return self._enter(Phase.ALIGN, seen, over, 1.0, self.skill.near_speed_mps)
        return self._stay(1.0)

    def _align(self, seen, move_done) -> Step:
        if not self._holding(seen):
            return self._enter(Phase.RELEASE, seen, None, 0.0)
        still = self._tcp_speed < self.skill.settle_speed_mps
        if not (
            self._arrived(seen, move_done, self.skill.place_tolerance_m) and self._settled(seen.t, still)
        ):
            return self._stay(1.0)
        error = self._hole_error(seen)
        aligned = (
            np.all(np.abs(error[:2]) < self.skill.align_tolerance_m)
            and abs(error[2]) < self.skill.align_tolerance_rad
        )
        if aligned or self.corrections >= self.skill.max_corrections:
            down = self._goal.copy()
            down[2] -= self.skill.align_gap_m + self.skill.insert_depth_m
            return self._enter(Phase.INSERT, seen, down, 1.0, self.skill.fine_speed_mps)
        self.corrections += 1
        corrected = self._goal.copy()  # closed loop: move the hand by what the cube is off
        corrected[:2] += error[:2]
        corrected[3:] = tool_down(yaw_of(corrected[3:]) + error[2])
        return self._enter(Phase.ALIGN, seen, corrected, 1.0, self.skill.fine_speed_mps)

    def _insert(self, seen, move_done) -> Step:
        if self._inserted(seen):
            return self._enter(Phase.RELEASE, seen, None, 0.0)
        timeout = self.skill.search_wait_s if self._searched else self.skill.jam_timeout_s
        if self._done_since is not None and seen.t - self._done_since > timeout:
            up = self._goal.copy()  # jammed: back up to the alignment gap
            up[2] += self.skill.align_gap_m + self.skill.insert_depth_m
            if self.skill.search_step_m > 0 and self._searched < len(SEARCH_PATTERN):
                if self._search_centre is None:
                    self._search_centre = up[:2].copy()
                offset = np.array(SEARCH_PATTERN[self._searched], dtype=float) * self.skill.search_step_m
                up[:2] = self._search_centre + offset
                self._searched += 1
                return self._enter(Phase.SEARCH, seen, up, 1.0, self.skill.near_speed_mps)
            self.corrections = 0  # and align again
            self._search_centre, self._searched = None, 0
            return self._enter(Phase.ALIGN, seen, up, 1.0, self.skill.fine_speed_mps)
        return self._stay(1.0)

    def _search(self, seen, move_done) -> Step:
        if not self._holding(seen) or self._inserted(seen):  # dropped it, or it went in on the way
            return self._enter(Phase.RELEASE, seen, None, 0.0)
        if self._arrived(seen, move_done, self.skill.place_tolerance_m):
            down = self._goal.copy()
            down[2] -= self.skill.align_gap_m + self.skill.insert_depth_m
            return self._enter(Phase.INSERT, seen, down, 1.0, self.skill.fine_speed_mps)
        return self._stay(1.0)

    def _release(self, seen, move_done) -> Step:
        opened = seen.gripper < 0.2 and abs(seen.gripper - self._last_gripper) < 1e-3
        if not self._settled(seen.t, opened):
            return self._stay(0.0)
        up = seen.tcp_pose.copy()
        up[2] = max(up[2], self._clearance_z())
        if self._goal is not None:
            up[3:] = self._goal[3:]
        return self._enter(Phase.RETREAT, seen, up, 0.0)

    def _retreat(self, seen, move_done) -> Step:
        if self._arrived(seen, move_done):
            return self._enter(Phase.WAIT, seen, None, 0.0)
        return self._stay(0.0)

    def _wait(self, seen, move_done) -> Step:
        if not self._settled(seen.t, self._cube_speed < self.skill.settle_speed_mps):
            return self._stay(0.0)
        if seen.cube_pose[2] < self.hole.bottom_z:
            self.trials_completed += 1
        self._goal = None
        return self._approach(seen, move_done)

    # --- bookkeeping ----------------------------------------------------------------------------

    def _enter(
        self, phase: Phase, seen: Perception, goal, gripper: float, speed: float | None = None
    ) -> Step:
        self.phase, self._since = phase, seen.t
        self._still_since = None
        if goal is not None:
            self._goal, self._done_since = goal, None
        return Step(phase, goal, gripper, speed)

    def _stay(self, gripper: float) -> Step:
        return Step(self.phase, None, gripper)

    def _speeds(self, seen: Perception) -> None:
        last = self._last
        self._last_gripper = seen.gripper if last is None else last.gripper
        if last is not None and seen.t > last.t:
            dt = seen.t - last.t
            self._cube_speed = float(np.linalg.norm(seen.cube_pose[:3] - last.cube_pose[:3])) / dt
            self._tcp_speed = float(np.linalg.norm(seen.tcp_pose[:3] - last.tcp_pose[:3])) / dt
        self._last = seen

    def _inserted(self, seen: Perception) -> bool:
        """The cube's bottom is down in the hole (within 2 mm of the insertion depth)."""
        bottom = seen.cube_pose[2] - self.hole.cube_half
        return bottom < self.hole.top_z - self.skill.insert_depth_m + 0.002

    def _settled(self, t: float, still: bool) -> bool:
        """True once ``still`` has held for the skill's wait time (perception clock)."""
        if not still:
            self._still_since = None
            return False
        if self._still_since is None:
            self._still_since = t
        return t - self._still_since >= self.skill.grip_wait_s

    def _arrived(self, seen: Perception, move_done: bool, tolerance: float | None = None) -> bool:
        """The hand's move has ended and the robot's TCP is within ``tolerance`` m of its goal."""
        tolerance = self.skill.arrive_tolerance_m if tolerance is None else tolerance
        return move_done and float(np.linalg.norm(seen.tcp_pose[:3] - self._goal[:3])) < tolerance

    # --- geometry -------------------------------------------------------------------------------

    def _cube_yaw(self, seen: Perception) -> float:
        return face_yaw(seen.cube_pose[3:])

    def _clearance_z(self) -> float:
        """m: TCP height with the fingertips ``retreat_m`` above the plate."""
        return self.hole.top_z + self.skill.retreat_m + self.fingertip_offset_m

    def _approach_goal(self, seen: Perception) -> np.ndarray:
        """Above the cube; when the straight way there passes low over the fixture, first above the
        cube at the current height (at least the clearance height), to descend from there."""
        above = self._above_cube(seen)
        self._detour = self._crosses_fixture(seen.tcp_pose[:3], above[:3])
        if not self._detour:
            return above
        via = above.copy()
        via[2] = max(float(seen.tcp_pose[2]), self._clearance_z())
        return via

    def _crosses_fixture(self, start: np.ndarray, goal: np.ndarray) -> bool:
        """True when the TCP's straight move from ``start`` to ``goal`` ((3,) m) passes below the
        clearance height within the hand's reach of the plate's footprint."""
        clearance = self._clearance_z()
        for s in np.linspace(0.0, 1.0, PATH_SAMPLES):
            point = start + s * (goal - start)
            if point[2] < clearance and self.hole.over_footprint(point, self.skill.hand_reach_m):
                return True
        return False

    def _grasp_pose(self, seen: Perception) -> np.ndarray:
        """Fingertips around the cube, turned (the least from the current tool yaw) to its faces."""
        cube = seen.cube_pose
        tool = yaw_of(seen.tcp_pose[3:])
        yaw = tool + square_yaw(self._cube_yaw(seen) - tool)
        z = cube[2] - self.hole.cube_half + self.skill.grasp_height_m + self.fingertip_offset_m
        return np.concatenate([[cube[0], cube[1], z], tool_down(yaw)])

    def _above_cube(self, seen: Perception) -> np.ndarray:
        pose = self._grasp_pose(seen)
        pose[2] += self.skill.hover_m
        return pose

    def _lift_pose(self, seen: Perception) -> np.ndarray:
        """Straight up until the cube's bottom is at the carrying height."""
        pose = self._goal.copy()
        pose[2] += self.hole.top_z + self.skill.lift_clearance_m - (seen.cube_pose[2] - self.hole.cube_half)
        return pose

    def _over_hole(self, seen: Perception, gap: float | None = None) -> np.ndarray:
        """TCP pose that puts the held cube's centre over the hole, square to it, its bottom ``gap``
        m above the plate (default: the carrying height)."""
        rotvec = tool_down(yaw_of(seen.tcp_pose[3:]) - self._cube_yaw(seen))
        gap = self.skill.lift_clearance_m if gap is None else gap
        cube = np.array(
            [self.hole.centre[0], self.hole.centre[1], self.hole.top_z + gap + self.hole.cube_half]
        )
        return np.concatenate([cube - rotation_matrix(rotvec) @ self._grasp_offset, rotvec])

    def _hole_error(self, seen: Perception) -> np.ndarray:
        """(dx m, dy m, dyaw rad): how far the cube must still move to sit square over the hole."""
        return np.array(
            [
                self.hole.centre[0] - seen.cube_pose[0],
                self.hole.centre[1] - seen.cube_pose[1],
                -self._cube_yaw(seen),
            ]
        )

    def _cube_in_tool(self, seen: Perception) -> np.ndarray:
        return rotation_matrix(seen.tcp_pose[3:]).T @ (seen.cube_pose[:3] - seen.tcp_pose[:3])

    def _holding(self, seen: Perception) -> bool:
        slipped = float(np.linalg.norm(self._cube_in_tool(seen) - self._grasp_offset))
        return slipped < 0.01 and seen.gripper < 0.9

    def _cube_moved(self, seen: Perception) -> bool:
        """The cube is no longer where the current approach is heading (m)."""
        if self._goal is None:
            return False
        return float(np.linalg.norm(self._grasp_pose(seen)[:2] - self._goal[:2])) > 0.005
