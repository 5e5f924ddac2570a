"""Inverse kinematics of the task map: damped Newton steps within the joint limits."""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import numpy as np

from ..core.errors import ConfigError
from .kinematics import TaskKinematics
from .robot import SEARobot

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover
    pass


def solve_ik(
    robot: SEARobot,
    x_target: Sequence[float] | np.ndarray,
    q_seed: Sequence[float] | np.ndarray,
    *,
    tol: float = 1e-9,
    max_iter: int = 200,
    damping: float = 1e-6,
) -> np.ndarray:
    """Joint coordinates [rad] putting the task frame at ``x_target`` (task units), by damped
    Newton steps ``Δq = Jᵀ(JJᵀ + λ²I)⁻¹ (x* − x(q))`` from ``q_seed``, clipped to the joint limits.

    Raises:
        ConfigError: no convergence (``initial.x0_m`` out of reach); the message gives the residual.
    """

    kin = TaskKinematics(robot)
    target = np.asarray(x_target, dtype=float)
    q = np.array(q_seed, dtype=float)
    lower, upper = robot.lower_limits, robot.upper_limits
    zero = np.zeros(robot.n)
    residual = math.inf
    for _ in range(max_iter):
        kin.update(q, zero)
        err = target - kin.x
        residual = float(np.linalg.norm(err))
        if residual < tol:
            return q
        A = kin.J @ kin.J.T
        A.flat[:: A.shape[0] + 1] += damping
        step = kin.J.T @ np.linalg.solve(A, err)
        norm = float(np.linalg.norm(step))
        if norm > 0.5:
            step *= 0.5 / norm
        q = np.clip(q + step, lower, upper)
    unit = "rad" if robot.task.kind == "joint" else "m"
    raise ConfigError(
        f"initial.x0_{unit} = {list(target)}: inverse kinematics did not converge from {list(np.round(q_seed, 4))} "
        f"(residual {residual:.3g} {unit} after {max_iter} iterations): out of reach?"
    )
