"""lerobot-ff: velocity and acceleration feedforward for compliant industrial robots in LeRobot.

Importing this package registers every LeRobot type it provides (robot ``ur_ff``,
teleoperators ``omy_l100`` and ``ff_scripted``, env ``ff_cube_in_hole``, processor steps
``ff_delta_to_velocity`` and ``ff_bspline``) and the rollout inference engine ``ff_rtc``
(registered once ``lerobot.rollout`` is imported; see :mod:`lerobot_ff.rollout.hook`). Hardware SDKs
and MuJoCo load only when used.
"""

__version__ = "0.1.0"

# Registration by import (the order is irrelevant): processor steps, robot, env, teleoperators,
# and the ff_rtc inference engine (deferred until lerobot.rollout is imported).
from lerobot_ff import processors  # noqa: E402,F401
from lerobot_ff.envs import cube_in_hole  # noqa: E402,F401
from lerobot_ff.robots import ur_ff  # noqa: E402,F401
from lerobot_ff.teleoperators import ff_scripted, omy_l100  # noqa: E402,F401
from lerobot_ff.rollout.hook import install_when_rollout_loads  # noqa: E402

install_when_rollout_loads()
