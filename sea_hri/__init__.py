"""sea-hri: adaptive human-robot interaction control for robots driven by series elastic actuators.

Implements and extends Li, Pan, Chen and Yu, "Adaptive Human-Robot Interaction Control for
Robots Driven by Series Elastic Actuators", IEEE T-RO 33(1), 2017.

The subpackages are the architecture, each importing only from those before it:

* :mod:`sea_hri.core`: errors, the measurement, validation, config tables, the Controller /
  Plant / Driver protocols;
* :mod:`sea_hri.model`: the SEA robot and its loading, task kinematics, IK, regressors;
* :mod:`sea_hri.control`: the controller (weight factor, robot level, observer, motor level,
  gains, engagement shaping), baselines, and the trajectories it tracks;
* :mod:`sea_hri.sim`: the elastic-joint plant, integrators, noise, the closed-loop runner;
* :mod:`sea_hri.interaction`: human models, the virtual hand, obstacles and clearance;
* :mod:`sea_hri.scenario`: TOML scenarios, read and built;
* :mod:`sea_hri.viz`: the meshcat viewer, live view, replay and HTML export;
* :mod:`sea_hri.drivers`: real SEA joints (CANopen CiA 402, safety, real-time loop, emulation);
* :mod:`sea_hri.app`: the ``sea-hri`` command, runs, summaries and plots.

The top level exports the core of the API below. The viewer and the driver layer are imported on
their own, as they pull in meshcat and CANopen.
"""

from .control import ControllerConfig, EngagementConfig, GainReport, Gains, HRIController, check_gains
from .control.trajectory import Circle, Constant, Sinusoid, paper_circle
from .core import (
    ConfigError,
    Controller,
    DriverError,
    GainConditionError,
    Measurement,
    MeasurementError,
    Plant,
    RobotModelError,
    SafetyStop,
    SeaHriError,
    SEAParameterError,
    StaleMeasurementError,
)
from .interaction import NoHuman, PiecewiseForce, RampHoldForce, SinusoidForce, paper_push
from .model import (
    BaseParameters,
    FilteredRegressor,
    Regressors,
    SEAParameters,
    SEARobot,
    TaskKinematics,
    TaskSpec,
    damped_pinv,
    load_robot,
    true_parameters,
)
from .scenario import Scenario, build, load_scenario
from .sim import ElasticJointPlant, NoiseConfig, PlantConfig, SimulationLog, simulate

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
