"""The robot model: an SEA robot (URDF + SEA parameters) and its loading, the task kinematics
(x = Γ(q), J, J', damped J⁺, inverse kinematics) and the dynamic regressors."""

from .ik import solve_ik
from .kinematics import TaskKinematics, damped_pinv
from .loading import list_example_robot_data, list_shipped_robots, load_robot, shipped_robots_dir
from .regressor import BaseParameters, FilteredRegressor, Regressors, true_parameters
from .robot import SEA_KEYS, TASK_KINDS, SEAParameters, SEARobot, TaskSpec

__all__ = [
    "SEA_KEYS",
    "TASK_KINDS",
    "BaseParameters",
    "FilteredRegressor",
    "Regressors",
    "SEAParameters",
    "SEARobot",
    "TaskKinematics",
    "TaskSpec",
    "damped_pinv",
    "list_example_robot_data",
    "list_shipped_robots",
    "load_robot",
    "shipped_robots_dir",
    "solve_ik",
    "true_parameters",
]
