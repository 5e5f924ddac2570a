"""The core every other part builds on: errors, the measurement, validation, config tables and
the Controller / Plant / Driver protocols. It imports nothing else from sea_hri."""

from .errors import (
    ConfigError,
    DriverError,
    GainConditionError,
    MeasurementError,
    RobotModelError,
    SafetyStop,
    SeaHriError,
    SEAParameterError,
    StaleMeasurementError,
)
from .measurement import Measurement
from .protocols import Controller, Driver, DriverHealth, DriverInfo, Plant

__all__ = [
    "ConfigError",
    "Controller",
    "Driver",
    "DriverError",
    "DriverHealth",
    "DriverInfo",
    "GainConditionError",
    "Measurement",
    "MeasurementError",
    "Plant",
    "RobotModelError",
    "SEAParameterError",
    "SafetyStop",
    "SeaHriError",
    "StaleMeasurementError",
]
