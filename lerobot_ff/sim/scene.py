"""The cube-in-hole scene: where its MJCF lives, its geometry read from the model, randomisation.

Every dimension comes from the loaded model (geom sizes and positions), so the MJCF files in
``assets/`` are the only copy of the numbers. The functions take a model and its data and never
import ``mujoco`` (the scripted operator's planner uses :class:`HoleGeometry`).

Randomisation: ``reset_scene`` puts the cube at a random place in the start area
(:func:`random_cube_pose`), and every drop through the hole leaves through a random gap between
the fixture's legs: the simulation driver turns the deflection cone about the hole axis to a
direction from :func:`random_drop_direction` at every reset and whenever the cube enters the hole
from above (before it can reach the cone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ASSETS_DIR = Path(__file__).parent / "assets"
ROBOT_XML = ASSETS_DIR / "ur5e.xml"
SCENE_XML = ASSETS_DIR / "cube_in_hole.xml"

CAMERAS = ("front", "wrist")  # the scene's cameras (MJCF names)

ARM_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
# rad: tool pointing down above the table, TCP at about (-0.13, 0.49, 0.33) m in the base frame.
HOME_JOINT_POSITIONS = np.array([-np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])

# m: where reset_scene puts the cube (x range, y range; base frame), clear of the fixture and
# within comfortable reach; yaw is drawn from [-pi/4, pi/4] rad (the cube's symmetry covers the rest).
CUBE_START_X = (-0.30, -0.05)
CUBE_START_Y = (0.35, 0.60)
CUBE_START_YAW = (-np.pi / 4, np.pi / 4)
# m: how far above the hole's rim the cube's centre may be and still count as "in the hole region"
# (for the insertion force peak), beyond resting on the rim.
HOLE_REGION_ABOVE = 0.01
# rad: how far from the middle of a gap between the legs a drop is aimed. Measured in lock-step
# drops: up to 36 deg off the middle the cube leaves cleanly and rests flat on the table 0.15-0.22 m
# from the hole axis; from about 39 deg it can catch a leg.
CONE_EXIT_SPREAD = math.radians(20.0)


@dataclass(frozen=True)
class HoleGeometry:
    """The fixture as the task needs it, all in the base frame, m."""

    centre: tuple[float, float]  # hole axis (x, y)
    half_width: float  # half the hole's side
    chamfer: float  # width (and depth) of the 45 deg chamfer around the hole's edge
    top_z: float  # plate top surface
    bottom_z: float  # plate bottom surface
    cube_half: float  # half the cube's side
    plate_half: float  # half the plate's side: the fixture's footprint is the square of this half side

    @classmethod
    def from_model(cls, model, data) -> HoleGeometry:
        """Read the geometry from a model whose kinematics ``data`` holds (after ``mj_forward``)."""
        plate, rim = model.geom("plate_east"), model.geom("rim_east")
        centre = tuple(float(c) for c in data.xpos[model.body("fixture").id][:2])
        half_width = float(data.geom_xpos[rim.id][0] - rim.size[0] - centre[0])
        chamfer = float(data.geom_xpos[plate.id][0] - plate.size[0] - centre[0]) - half_width
        top = float(data.geom_xpos[plate.id][2] + plate.size[2])
        return cls(
            centre=centre,
            half_width=half_width,
            chamfer=chamfer,
            top_z=top,
            bottom_z=top - 2 * float(plate.size[2]),
            cube_half=float(model.geom("cube").size[0]),
            plate_half=float(data.geom_xpos[plate.id][0] + plate.size[0] - centre[0]),
        )

    @property
    def clearance(self) -> float:
        """m, hole side minus cube side (total, both sides together)."""
        return 2 * (self.half_width - self.cube_half)

    def in_hole_region(self, cube_pos: np.ndarray) -> bool:
        """True when the cube (centre (3,) m) overlaps the hole's footprint at the plate's height."""
        z = float(cube_pos[2])
        if not self.bottom_z - self.cube_half < z < self.top_z + self.cube_half + HOLE_REGION_ABOVE:
            return False
        reach = self.half_width + self.cube_half
        return (
            abs(float(cube_pos[0]) - self.centre[0]) < reach
            and abs(float(cube_pos[1]) - self.centre[1]) < reach
        )

    def through_hole(self, cube_pos: np.ndarray) -> bool:
        """True when the cube (centre (3,) m) is entirely below the plate, its centre under it."""
        if float(cube_pos[2]) >= self.bottom_z - self.cube_half:
            return False
        return self.over_footprint(cube_pos)

    def over_footprint(self, point: np.ndarray, margin: float = 0.0) -> bool:
        """True when ``point`` ((2,) or (3,) m) lies within ``margin`` m of the plate's square, seen
        from above."""
        reach = self.plate_half + margin
        return abs(float(point[0]) - self.centre[0]) < reach and abs(float(point[1]) - self.centre[1]) < reach


@dataclass
class TaskMonitor:
    """Success (latched), completion time and insertion force peak of a trial, and how many times
    the cube has gone through the hole since (trials in a row without a reset)."""

    hole: HoleGeometry
    start_t: float  # s, driver clock at the trial's start
    success: bool = False  # the cube has gone through the hole since start_t
    completion_time_s: float | None = None  # s from start_t to the first time through
    insertion_force_peak_n: float = 0.0  # N, largest |F| at the wrist while the cube was in the hole region
    insertions: int = 0  # times the cube went from the hole region through the hole
    _in_hole: bool = field(default=False, repr=False)  # in the hole region since the last insertion

    def update(self, t: float, cube_pos: np.ndarray, force_n: float) -> None:
        """Record time ``t`` (s), the cube's centre (3,) m and the wrist force magnitude (N)."""
        if self.hole.in_hole_region(cube_pos):
            self.insertion_force_peak_n = max(self.insertion_force_peak_n, force_n)
            self._in_hole = True
        elif self._in_hole and self.hole.through_hole(cube_pos):
            self._in_hole = False
            self.insertions += 1
            if not self.success:
                self.success = True
                self.completion_time_s = t - self.start_t


def random_cube_pose(rng: np.random.Generator, cube_half: float) -> tuple[np.ndarray, float]:
    """A resting place for the cube on the table: centre (3,) m and yaw rad."""
    position = np.array([rng.uniform(*CUBE_START_X), rng.uniform(*CUBE_START_Y), cube_half])
    return position, float(rng.uniform(*CUBE_START_YAW))


def leg_gap_directions(model, data) -> np.ndarray:
    """rad, (n,) sorted in (-pi, pi]: directions (base frame, from the hole axis) of the middles of
    the gaps between neighbouring legs of the fixture (its geoms named ``leg_*``)."""
    centre = data.xpos[model.body("fixture").id][:2]
    legs = [i for i in range(model.ngeom) if model.geom(i).name.startswith("leg_")]
    offsets = data.geom_xpos[legs][:, :2] - centre
    angles = np.sort(np.arctan2(offsets[:, 1], offsets[:, 0]))
    following = np.append(angles[1:], angles[0] + 2 * np.pi)
    middles = (angles + following) / 2
    return np.sort(np.arctan2(np.sin(middles), np.cos(middles)))


def cone_drop_direction(model, data) -> float:
    """rad (base frame): where the cone under the hole sends a cube that falls through, as placed in
    ``data`` (after ``mj_forward``): straight away from its apex's offset from the hole axis."""
    cone = model.geom("cone")
    first, count = model.mesh_vertadr[cone.dataid[0]], model.mesh_vertnum[cone.dataid[0]]
    vertices = model.mesh_vert[first : first + count] @ data.geom_xmat[cone.id].reshape(3, 3).T
    apex = vertices[np.argmax(vertices[:, 2])] + data.geom_xpos[cone.id]
    offset = apex[:2] - data.xpos[model.body("fixture").id][:2]
    return float(np.arctan2(-offset[1], -offset[0]))


def random_drop_direction(rng: np.random.Generator, gaps: np.ndarray) -> float:
    """rad: a direction within CONE_EXIT_SPREAD of the middle of a randomly chosen gap of ``gaps`` (rad)."""
    return float(gaps[rng.integers(len(gaps))] + rng.uniform(-CONE_EXIT_SPREAD, CONE_EXIT_SPREAD))
