"""The scripted cube-in-hole operator, LeRobot teleoperator type ``ff_scripted`` (MuJoCo loads on use)."""

from lerobot_ff.teleoperators.ff_scripted.config_ff_scripted import FfScriptedConfig
from lerobot_ff.teleoperators.ff_scripted.ff_scripted import FfScripted

__all__ = ["FfScripted", "FfScriptedConfig"]
