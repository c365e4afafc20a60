"""The placement probe of a cube-in-hole trial, and the trial's outcome as exactly one cause.

The probe watches the cube after every control period (:meth:`PlacementProbe.update`):

- *lifted*: the cube's centre has risen more than :data:`LIFT_M` above where it lay at the trial's
  start;
- the *insertion attempt* (:class:`Placement`): the first period at which the cube's lowest point
  is at most :data:`ATTEMPT_HEIGHT_M` above the plate's top (or below it, its centre still above
  the plate's bottom) while its footprint overlaps the hole's opening with the chamfer (half side
  ``half_width + chamfer``, seen from above). It records the cube centre's lateral offset from
  the hole axis (m), its tilt (rad: the angle between vertical and the cube's axis nearest to it)
  and its yaw against the hole's sides (rad, in [-pi/4, pi/4)).

:func:`failure_cause` turns what the trial did into one of :data:`CAUSES`, the first that applies:

1. ``success``: the cube went through the hole within the cutoff;
2. ``force_stop``: the safety layer stopped the robot before that (the trial ended early);
3. ``never_grasped``: the cube was never lifted;
4. ``placed_off_axis``: the attempt put the cube's centre further than :func:`capture_m` from the
   axis along x or y (half the clearance plus the chamfer: its edge lands on the flat plate);
5. ``jammed``: the attempt was within the capture and the cube did not go through;
6. ``dropped_in_transfer``: lifted, no attempt, and the cube is not between the fingers at the end;
7. ``timeout``: lifted, no attempt, the cube still held at the cutoff.

Imports nothing but numpy (the geometry is :class:`lerobot_ff.sim.scene.HoleGeometry`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from lerobot_ff.sim.scene import HoleGeometry

LIFT_M = 0.02  # m: the cube counts as lifted this far above its resting height at the start
ATTEMPT_HEIGHT_M = 0.0005  # m: the cube's lowest point this close to the plate's top is an attempt
CAUSES = (
    "success",
    "force_stop",
    "never_grasped",
    "placed_off_axis",
    "jammed",
    "dropped_in_transfer",
    "timeout",
)


def capture_m(hole: HoleGeometry) -> float:
    """m: the largest offset from the hole axis along x or y that the chamfer guides the cube in
    from: half the clearance plus the chamfer's width (1.5 mm in the study's fixture)."""
    return hole.half_width - hole.cube_half + hole.chamfer


@dataclass(frozen=True)
class Placement:
    """The cube at the first insertion attempt of a trial (module doc)."""

    time_s: float  # s since the trial's start
    offset_xy_m: tuple[float, float]  # cube centre minus hole axis (x, y), base frame, m
    tilt_rad: float  # angle between vertical and the cube's axis nearest to it
    yaw_rad: float  # rotation about vertical against the hole's sides, in [-pi/4, pi/4)

    @property
    def offset_m(self) -> float:
        """m: lateral distance of the cube's centre from the hole axis."""
        return math.hypot(*self.offset_xy_m)

    def within_capture(self, hole: HoleGeometry) -> bool:
        """Whether the chamfer can guide the cube in from here (:func:`capture_m`, per axis)."""
        return max(abs(self.offset_xy_m[0]), abs(self.offset_xy_m[1])) <= capture_m(hole)

    def to_dict(self) -> dict:
        return {**asdict(self), "offset_xy_m": list(self.offset_xy_m), "offset_m": self.offset_m}


def cube_tilt_and_yaw(rotation: np.ndarray) -> tuple[float, float]:
    """(tilt, yaw) rad of a cube whose rotation matrix (3, 3) (body to base) is ``rotation``: tilt
    the angle between vertical and the cube axis nearest to it, yaw the horizontal direction of
    the next axis modulo the cube's quarter turn, in [-pi/4, pi/4)."""
    vertical = np.abs(rotation[2])
    nearest = int(np.argmax(vertical))
    tilt = math.acos(min(1.0, float(vertical[nearest])))
    side = rotation[:, (nearest + 1) % 3]
    yaw = math.atan2(float(side[1]), float(side[0]))
    return tilt, (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4


class PlacementProbe:
    """Watches one trial's cube: whether it was lifted and its first insertion attempt."""

    def __init__(self, hole: HoleGeometry, start_t: float, rest_z: float):
        self.hole, self.start_t, self.rest_z = hole, float(start_t), float(rest_z)  # s, m
        self.lifted = False
        self.placement: Placement | None = None

    def update(self, t: float, cube_pos: np.ndarray, rotation: np.ndarray) -> None:
        """The cube's centre (3,) m and rotation matrix (3, 3) at time ``t`` (s)."""
        z = float(cube_pos[2])
        if not self.lifted and z > self.rest_z + LIFT_M:
            self.lifted = True
        if self.placement is not None:
            return
        hole = self.hole
        dx, dy = float(cube_pos[0]) - hole.centre[0], float(cube_pos[1]) - hole.centre[1]
        reach = hole.half_width + hole.chamfer + hole.cube_half
        if abs(dx) >= reach or abs(dy) >= reach or z <= hole.bottom_z:
            return
        lowest = z - hole.cube_half * float(np.abs(rotation[2]).sum())
        if lowest <= hole.top_z + ATTEMPT_HEIGHT_M:
            tilt, yaw = cube_tilt_and_yaw(rotation)
            self.placement = Placement(float(t) - self.start_t, (dx, dy), tilt, yaw)


def failure_cause(
    hole: HoleGeometry,
    *,
    success: bool,
    force_stopped: bool,
    lifted: bool,
    placement: Placement | None,
    cube_held: bool,
) -> str:
    """The trial's outcome as one of :data:`CAUSES` (the first that applies, module doc)."""
    if success:
        return "success"
    if force_stopped:
        return "force_stop"
    if not lifted:
        return "never_grasped"
    if placement is not None:
        return "jammed" if placement.within_capture(hole) else "placed_off_axis"
    return "timeout" if cube_held else "dropped_in_transfer"
