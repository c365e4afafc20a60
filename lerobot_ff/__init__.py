"""lerobot-ff: velocity and acceleration feedforward for compliant industrial robots in LeRobot.

Importing this package registers every LeRobot type it provides (robot ``ur_ff``,
teleoperators ``omy_l100`` and ``ff_scripted``, env ``ff_cube_in_hole``, processor steps
``ff_delta_to_velocity``, ``ff_bspline`` and, for old checkpoints, ``ff_policy_provenance``) and the
rollout inference engine ``ff_rtc`` (registered once ``lerobot.rollout`` is imported; see
:mod:`lerobot_ff.rollout.hook`), makes ``lerobot-train`` checkpoints carry their dataset's
provenance and tells ``ur_ff``'s policy guard which policy the process loads or the async client
names (:mod:`lerobot_ff.policy_provenance`, each hook installed once its LeRobot module is
imported), installs the π0.5 preflight (:mod:`lerobot_ff.preflight`, once LeRobot's π0.5 is
imported) and its checks of LeRobot's async ``robot_client`` driving ``ur_ff``
(:mod:`lerobot_ff.async_inference.hook`, once that client is imported). Hardware SDKs and MuJoCo
load only when used.
"""

__version__ = "0.1.0"

# Registration by import (the order is irrelevant): processor steps, robot, env, teleoperators,
# the ff_rtc inference engine (deferred until lerobot.rollout is imported), the checkpoint
# provenance and policy hooks (the training and async-client ones deferred until their LeRobot
# module is imported), the pi0.5 preflight (deferred until LeRobot's pi05 is imported) and the
# async robot_client's checks (deferred until it is imported).
from lerobot_ff import processors  # noqa: E402,F401
from lerobot_ff.async_inference.hook import install_when_client_loads  # noqa: E402
from lerobot_ff.envs import cube_in_hole  # noqa: E402,F401
from lerobot_ff.policy_provenance import install_when_loaded  # noqa: E402
from lerobot_ff.preflight import install_when_pi05_loads  # noqa: E402
from lerobot_ff.robots import ur_ff  # noqa: E402,F401
from lerobot_ff.rollout.hook import install_when_rollout_loads  # noqa: E402
from lerobot_ff.teleoperators import ff_scripted, omy_l100  # noqa: E402,F401

install_when_rollout_loads()
install_when_loaded()
install_when_pi05_loads()
install_when_client_loads()
