"""Driver layer for real SEA joints: driver protocol, simulated and CANopen (CiA 402 CST) drivers,
calibration of the SEA sensor chain, emulated drives, real-time loop, safety supervisor, black box.

Modules: :mod:`~.base` (protocol), :mod:`~.simulated`, :mod:`~.canopen_driver`, :mod:`~.cia402`,
:mod:`~.calibration`, :mod:`~.emulated_drive`, :mod:`~.loop`, :mod:`~.supervisor`,
:mod:`~.safe_state`, :mod:`~.blackbox`, :mod:`~.config`, :mod:`~.cli`, :mod:`~.standin`.
"""

from .base import Driver, DriverHealth, DriverInfo
from .blackbox import BlackBox, BlackBoxLog, read_blackbox
from .calibration import ArmCalibration, JointCalibration
from .canopen_driver import CanBusConfig, CanopenDriver, CanopenDriverConfig, DriveConfig
from .cia402 import DriveStateMachine, State, decode_state, enable_step
from .config import DriveSystemConfig, load_drive_config, parse_drive_config
from .emulated_drive import EmulatedArm
from .loop import LoopConfig, LoopResult, LoopStats, RealTimeLoop, blackbox_fields
from .safe_state import MotorHold
from .simulated import SimulatedDriver, SimulatedDriverConfig
from .standin import MotorPDController
from .supervisor import EStop, SafetyLimits, SafetySupervisor, StopReason

__all__ = [
    "ArmCalibration", "BlackBox", "BlackBoxLog", "CanBusConfig", "CanopenDriver",
    "CanopenDriverConfig", "DriveConfig", "DriveStateMachine", "DriveSystemConfig", "Driver",
    "DriverHealth", "DriverInfo", "EStop", "EmulatedArm", "JointCalibration", "LoopConfig", "LoopResult",
    "LoopStats", "MotorHold", "MotorPDController", "RealTimeLoop", "SafetyLimits", "SafetySupervisor",
    "SimulatedDriver", "SimulatedDriverConfig", "State", "StopReason", "blackbox_fields", "decode_state",
    "enable_step", "load_drive_config", "parse_drive_config", "read_blackbox",
]
