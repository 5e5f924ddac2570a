"""sea-hri: adaptive human-robot interaction control for robots driven by series elastic actuators.

Implements and extends Li, Pan, Chen and Yu, "Adaptive Human-Robot Interaction Control for
Robots Driven by Series Elastic Actuators", IEEE T-RO 33(1), 2017.

The top level exports the core: robots, kinematics, regressors, the plant, the controller, the
closed-loop runner and scenarios. The viewer (:mod:`sea_hri.viz`) and the driver layer
(:mod:`sea_hri.drivers`) are imported on their own, as they pull in meshcat and CANopen.
"""

from .control import (
    Controller,
    ControllerConfig,
    EngagementConfig,
    GainReport,
    Gains,
    HRIController,
    check_gains,
)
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
from .human import NoHuman, PiecewiseForce, RampHoldForce, SinusoidForce, paper_push
from .kinematics import TaskKinematics, damped_pinv
from .measurement import Measurement
from .plant import ElasticJointPlant, NoiseConfig, Plant, PlantConfig
from .regressor import BaseParameters, FilteredRegressor, Regressors, true_parameters
from .robot import SEAParameters, SEARobot, TaskSpec, load_robot
from .scenario import Scenario, build, load_scenario
from .simulation import SimulationLog, simulate
from .trajectory import Circle, Constant, Sinusoid, paper_circle

__version__ = "0.1.0"

__all__ = [
    "BaseParameters",
    "Circle",
    "ConfigError",
    "Constant",
    "Controller",
    "ControllerConfig",
    "DriverError",
    "ElasticJointPlant",
    "EngagementConfig",
    "FilteredRegressor",
    "GainConditionError",
    "GainReport",
    "Gains",
    "HRIController",
    "Measurement",
    "MeasurementError",
    "NoHuman",
    "NoiseConfig",
    "PiecewiseForce",
    "Plant",
    "PlantConfig",
    "RampHoldForce",
    "Regressors",
    "RobotModelError",
    "SEAParameterError",
    "SEAParameters",
    "SEARobot",
    "SafetyStop",
    "Scenario",
    "SeaHriError",
    "SimulationLog",
    "Sinusoid",
    "SinusoidForce",
    "StaleMeasurementError",
    "TaskKinematics",
    "TaskSpec",
    "build",
    "check_gains",
    "damped_pinv",
    "load_robot",
    "load_scenario",
    "paper_circle",
    "paper_push",
    "simulate",
    "true_parameters",
]
