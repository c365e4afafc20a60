"""The scene of the scripted operator's model-free tests (no MuJoCo): hole, cube and home pose."""

from __future__ import annotations

import numpy as np

from lerobot_ff.teleoperators.ff_scripted.planner import tool_down
from tests.helpers.sim import hole_at

HOLE = hole_at(0.15, 0.5)
CUBE = np.array([-0.1, 0.45, 0.02, 0.0, 0.0, 0.3])  # on the table, yawed 0.3 rad
HOME = np.concatenate([[-0.13, 0.49, 0.33], tool_down(0.0)])  # the TCP's start, tool down
