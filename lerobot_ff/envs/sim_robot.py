"""The simulated cell's ``ur_ff``: the one builder of its config, for everything that runs the
MuJoCo cube-in-hole cell (``lerobot-ff demo``, the sweeps and the policy study of
:mod:`lerobot_ff.experiments`, the ``ff_cube_in_hole`` env).

The workspace box is the cell's (``CELL_WORKSPACE_MIN_M`` .. ``CELL_WORKSPACE_MAX_M``: x and y within
0.9 m of the base, z from the table top at 0 to 1 m), the box every seeded number of the
experiments was measured in, and the reach check at connect is off. That check asks whether the
arm, tool pointing down, reaches and follows the commands at the box's corners and edges. In this
box it does not (24 of 27 sampled points out of reach, 3 needing a joint beyond its speed limit),
nor in a box that holds what the cell's operator visits: the cube's start area, and where the cone
drops it (0.15-0.22 m from the hole axis, to x = 0.37 m and y = 0.28-0.72 m; the demo's operator
picks it up from there), whose corners the task never visits lie out of reach (the check:
``tests/envs/test_sim_robot.py``). A box the check passes cuts into the task, and the safety layer
clips the operator's targets to it: with x -0.27..0.22, y 0.30..0.62, z 0..0.37 m, scene seed 3
(cube at x = -0.279 m) fails where it succeeded and seed 11's insertion force peak changes. So the
cell keeps its box and its connects do not warn about corners nothing goes to; on hardware the
check stays on (``ur_ff``'s default, ``warn``).
"""

from __future__ import annotations

from lerobot_ff.robots.ur_ff import UrFfConfig

OWN_FIELDS = ("backend", "workspace_reach_check")  # what the builder sets; everything else is the caller's


def sim_robot_config(**settings) -> UrFfConfig:
    """``ur_ff``'s config on the MuJoCo backend (the simulated cell: its workspace box, no reach check
    at connect); ``settings``: any other :class:`~lerobot_ff.robots.ur_ff.UrFfConfig` field."""
    clash = sorted(set(OWN_FIELDS) & set(settings))
    if clash:
        raise ValueError(f"sim_robot_config sets {clash} itself (the simulated cell's)")
    return UrFfConfig(backend="mujoco", workspace_reach_check="off", **settings)
