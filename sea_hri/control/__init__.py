"""The adaptive HRI controller of Li et al. (T-RO 2017), made well-posed and safe.

Public API: :class:`Controller` (protocol), :class:`HRIController`, :class:`ControllerConfig`, :class:`Gains`,
:func:`check_gains`, :class:`GainReport`, :class:`EngagementConfig`, :class:`WeightFactor`.
"""

from ..core.protocols import Controller
from .controller import ControllerConfig, HRIController
from .engagement import EngagementConfig, ReferenceOffset, WeightShaper
from .gains import FIG7_SETTINGS, Condition, GainReport, Gains, check_gains, p_matrices
from .motor_level import MotorLevel
from .observer import DesiredInputObserver, FilteredDerivative
from .robot_level import RobotLevel
from .weight import WeightFactor, force_region

__all__ = [
    "Condition",
    "Controller",
    "ControllerConfig",
    "DesiredInputObserver",
    "EngagementConfig",
    "FIG7_SETTINGS",
    "FilteredDerivative",
    "GainReport",
    "Gains",
    "HRIController",
    "MotorLevel",
    "ReferenceOffset",
    "RobotLevel",
    "WeightFactor",
    "WeightShaper",
    "check_gains",
    "force_region",
    "p_matrices",
]
