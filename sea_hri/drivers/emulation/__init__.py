"""Drives without hardware: emulated CiA 402 drives on a virtual CAN bus, a simulated driver over
the plant, and a motor-side PD stand-in controller."""

from .emulated_drive import EmulatedArm
from .simulated import SimulatedDriver, SimulatedDriverConfig
from .standin import MotorPDController

__all__ = ["EmulatedArm", "MotorPDController", "SimulatedDriver", "SimulatedDriverConfig"]
