"""Safety on hardware: the supervisor (limits, watchdog, faults, e-stop) and the safe state."""

from .safe_state import MotorHold
from .supervisor import EStop, SafetyLimits, SafetySupervisor, StopReason

__all__ = ["EStop", "MotorHold", "SafetyLimits", "SafetySupervisor", "StopReason"]
