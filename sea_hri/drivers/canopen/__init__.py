"""CANopen CiA 402 drives in cyclic synchronous torque mode: the driver, the drive state
machine, and the shipped object dictionary (:mod:`.od`)."""

from .cia402 import DriveStateMachine, State, decode_state, enable_step
from .driver import CanBusConfig, CanopenDriver, CanopenDriverConfig, DriveConfig

__all__ = [
    "CanBusConfig",
    "CanopenDriver",
    "CanopenDriverConfig",
    "DriveConfig",
    "DriveStateMachine",
    "State",
    "decode_state",
    "enable_step",
]
