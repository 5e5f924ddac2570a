"""A simple motor-side PD controller: the stand-in the driver layer is tested with.

Collocated PD on the motor angle towards the static-equilibrium motor angle of the desired
joint angle, with gravity feed-forward (SI, arrays (n,)):

    θ_d = q_d + K⁻¹ g(q_d),      τ = g(q_d) + K_p (θ_d − θ) − K_d θ'

At rest ``θ = θ_d`` and (4) gives ``K(θ − q) = g(q_d)``, so ``q = q_d``. It is not the paper's
controller (:class:`sea_hri.control.HRIController` is): it only needs ``θ, θ'``, is stable for any
positive gains on a passive SEA arm, and makes the protocol tests independent of the controller.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ...control.trajectory import Trajectory
from ...core.measurement import Measurement
from ...model.robot import SEARobot


class MotorPDController:
    """See the module docstring. ``trajectory.evaluate(t)`` gives ``q_d`` (a joint-space task)."""

    def __init__(self, robot: SEARobot, trajectory: Trajectory, kp: float = 200.0, kd: float = 10.0) -> None:
        self.robot = robot
        self.trajectory = trajectory
        self.kp, self.kd = float(kp), float(kd)
        self._K = np.asarray(robot.sea.K, dtype=float)
        self._signals: dict[str, np.ndarray | float] = {}

    def reset(self, measurement: Measurement) -> None:
        self._signals = {}

    def step(self, measurement: Measurement) -> np.ndarray:
        q_d = np.asarray(self.trajectory.evaluate(measurement.t)[0], dtype=float)
        g = self.robot.gravity(q_d)
        theta_d = q_d + g / self._K
        tau = g + self.kp * (theta_d - measurement.theta) - self.kd * measurement.dtheta
        self._signals = {"x_d": q_d, "theta_d": theta_d, "x": measurement.q}
        return tau

    @property
    def signals(self) -> Mapping[str, np.ndarray | float]:
        return self._signals
