"""ROBOTIS OMY-L100 leader arm, LeRobot teleoperator type ``omy_l100`` (dynamixel_sdk loads on connect)."""

from lerobot_ff.teleoperators.omy_l100.config_omy_l100 import OmyL100Config
from lerobot_ff.teleoperators.omy_l100.omy_l100 import OmyL100
from lerobot_ff.teleoperators.omy_l100.stream import LeaderSample

__all__ = ["LeaderSample", "OmyL100", "OmyL100Config"]
