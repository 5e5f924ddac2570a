"""sea-hri: adaptive human-robot interaction control for robots driven by series elastic actuators.

Implements and extends Li, Pan, Chen and Yu, "Adaptive Human-Robot Interaction Control for
Robots Driven by Series Elastic Actuators", IEEE T-RO 33(1), 2017.
"""

from .errors import (
    ConfigError,
    DriverError,
    GainConditionError,
    MeasurementError,
    RobotModelError,
    SafetyStop,
    SEAParameterError,
    SeaHriError,
    StaleMeasurementError,
)
from .kinematics import TaskKinematics, damped_pinv
from .measurement import Measurement
from .robot import SEAParameters, SEARobot, TaskSpec, load_robot

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DriverError",
    "GainConditionError",
    "Measurement",
    "MeasurementError",
    "RobotModelError",
    "SEAParameterError",
    "SEAParameters",
    "SEARobot",
    "SafetyStop",
    "SeaHriError",
    "StaleMeasurementError",
    "TaskKinematics",
    "TaskSpec",
    "damped_pinv",
    "load_robot",
]
