"""Pure numpy control: the admittance law with feedforward, wrench conditioning, the safety
layer, the control loop (one ``tick(t)``), its real-time runner and the telemetry log.
Imports no LeRobot; robot backends plug in through :mod:`lerobot_ff.control.driver`."""

from lerobot_ff.control.admittance import AdmittanceController, critical_damping, gain_matrix, pose_error
from lerobot_ff.control.driver import Driver, DriverError, Gripper, RobotState
from lerobot_ff.control.loop import (
    ControlLoop,
    ControlLoopError,
    LoopSnapshot,
    RealTimeRunner,
    TickResult,
    wait_until,
)
from lerobot_ff.control.plant import PlantDriver, VelocityPlant
from lerobot_ff.control.safety import (
    Limit,
    LimitAudit,
    SafetyLayer,
    SafetyLimits,
    SafetyStop,
    audit_telemetry,
)
from lerobot_ff.control.telemetry import TelemetryLog
from lerobot_ff.control.wrench import WrenchConditioner, payload_gravity

__all__ = [
    "AdmittanceController",
    "ControlLoop",
    "ControlLoopError",
    "Driver",
    "DriverError",
    "Gripper",
    "Limit",
    "LimitAudit",
    "PlantDriver",
    "RealTimeRunner",
    "RobotState",
    "SafetyLayer",
    "SafetyLimits",
    "SafetyStop",
    "TelemetryLog",
    "LoopSnapshot",
    "TickResult",
    "VelocityPlant",
    "WrenchConditioner",
    "audit_telemetry",
    "critical_damping",
    "gain_matrix",
    "payload_gravity",
    "pose_error",
    "wait_until",
]
