"""Link velocity from the joint angle and the spring torque: an extended-state observer (beyond the paper).

Why: the law feeds ``q'`` to the motor torque with a high gain. Through ``w K_q s_q`` in (15),
the observer's ``β e_o`` in (49) and ``K_θ s^_θ`` in (53), a step of ``Δq'`` moves ``τ`` by about
``β K_θ (K_q / K) Δq'`` (800 N·m per rad/s with the paper's V-A gains). The usual ``q'`` of an
SEA joint, a filtered difference of a joint potentiometer, steps by ``(1 − a) Δq_lsb / T`` at
every count (0.015 rad/s for a 16-bit 340° potentiometer at 1 kHz and 30 Hz): 12 N·m torque
steps from quantisation alone, and more with noise.

The spring torque ``τ_o = K(θ − q)`` is the force that accelerates the link, measured. With
``M^, g^`` the joint-space inertia and gravity of the controller's *initial estimate*
``ψ^_q(0)`` (never the true model), the link obeys
``q'' = M^⁻¹(τ_o + τ_e − D^_q q' − C^ q' − g^) + d`` where ``d`` gathers the errors of the
estimate. The observer (states ``q^, v^, d^``, triple pole at ``−ω_o``) is

``q^' = v^ + 3ω_o e``, ``v^' = M^⁻¹(τ_o + τ_e − D^_q v^ − C^(q, v^) v^ − g^(q)) + d^ + 3ω_o² e``,
``d^' = ω_o³ e``,
``e = q − q^``,

integrated by explicit Euler at the control period: :meth:`LinkVelocityObserver.correct` with
the sample ``q_k`` first (so ``v^`` at sample ``k`` has seen ``q_k``), then
:meth:`LinkVelocityObserver.predict` with the torque of that sample. The measured acceleration input carries the fast
motion, so ``ω_o`` can be low (default 50 rad/s) and a count of ``q`` moves ``v^`` by only
``3ω_o² Δt Δq_lsb`` (7e-4 rad/s: 20 times less than the filtered difference). ``τ_e`` is the
measured external torque (``Jᵀ f_e`` with a force sensor, else 0: the human's torque is then
part of ``d`` and seen with the observer's lag ``~3/ω_o``).

Stability: the analysis (20)-(38) takes ``q'`` as measured; with the observer, ``q'`` is
replaced by ``v^ = q' − ṽ`` where ``ṽ`` is the observer's error, driven by the rate of change of
``d`` (bounded on a bounded motion) and decaying at ``ω_o``: the closed loop is the paper's
with a bounded, vanishing input ``ṽ``, as with any velocity filter.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..model.robot import SEARobot


def estimated_model(robot: SEARobot, psi_q: np.ndarray) -> pin.Model:
    """A copy of the robot's Pinocchio model with the inertias of ``psi_q``.

    Args:
        robot: The robot.
        psi_q: Parameters in the layout of :mod:`sea_hri.model.regressor` (10 per body first).

    Raises:
        ConfigError: an estimate whose mass matrix at ``robot.q0`` is not positive definite.
    """
    model = pin.Model(robot.model)
    for j in range(1, model.njoints):
        model.inertias[j] = pin.Inertia.FromDynamicParameters(np.asarray(psi_q[10 * (j - 1) : 10 * j], dtype=float))
    M = pin.crba(model, model.createData(), robot.configuration(robot.q0))
    M = np.triu(M) + np.triu(M, 1).T
    if not np.all(np.isfinite(M)) or np.linalg.eigvalsh(M).min() <= 0.0:
        raise ConfigError(
            "link_velocity = 'observer' needs initial estimates psi_q0 with a positive definite mass matrix"
        )
    return model


class LinkVelocityObserver:
    """Extended-state observer of ``q'`` (see the module docstring).

    Args:
        robot: The robot (configuration mapping).
        model: Model of :func:`estimated_model` (the inertial estimate).
        bandwidth: ``ω_o`` [rad/s], ``ω_o Δt < 0.5``.
        dt: Control period [s].
        D_q: Link friction estimate [N·m·s/rad] (scalar or (n,)).

    Attributes:
        v: ``v^`` [rad/s] after the last :meth:`update`. d: ``d^`` [rad/s²].
    """

    def __init__(
        self, robot: SEARobot, model: pin.Model, bandwidth: float, dt: float, D_q: np.ndarray | float = 0.0
    ) -> None:
        if not (0.0 < bandwidth * dt < 0.5):
            raise ConfigError(
                f"link_velocity_bandwidth_rad_s = {bandwidth!r}: needs 0 < bandwidth · control_dt_s < 0.5",
                key="link_velocity_bandwidth_rad_s",
            )
        n = robot.n
        self.robot = robot
        self.model = model
        self.data = model.createData()
        self.dt = float(dt)
        w = float(bandwidth)
        self._gains = (3.0 * w * self.dt, 3.0 * w * w * self.dt, w * w * w * self.dt)
        self.D_q = np.broadcast_to(np.asarray(D_q, dtype=float), (n,)).copy()
        self._tau = np.zeros(n)
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.d = np.zeros(n)
        self.out = np.zeros(n)
        self._e = np.zeros(n)
        self._tmp = np.zeros(n)
        self._identity_configuration = model.nq == n

    def _accel(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``M^⁻¹ (τ − D^_q v − C^(q, v) v − g^(q))`` [rad/s²] (Pinocchio's ABA)."""
        qc = q if self._identity_configuration else self.robot.configuration(q)
        t = np.multiply(self.D_q, v, self._tau)
        np.subtract(tau, t, t)
        return pin.aba(self.model, self.data, qc, v, t)

    def reset(self, q: np.ndarray, dq: np.ndarray, tau_link: np.ndarray) -> None:
        """Start at ``(q, q')`` in equilibrium: ``d^ = −M^⁻¹ (τ_link − g^)`` (no acceleration)."""
        self.q[:] = q
        self.v[:] = dq
        self.d[:] = -self._accel(q, self.v, tau_link)
        self.out[:] = dq

    def correct(self, q: np.ndarray) -> np.ndarray:
        """Take the sample ``q`` [rad]; return ``v^`` [rad/s] (owned array, valid until the next call)."""
        e = np.subtract(q, self.q, self._e)
        l1, l2, l3 = self._gains
        tmp = self._tmp
        self.q += np.multiply(e, l1, tmp)
        self.v += np.multiply(e, l2, tmp)
        self.d += np.multiply(e, l3, tmp)
        self.out[...] = self.v
        return self.out

    def predict(self, q: np.ndarray, tau_link: np.ndarray) -> None:
        """Advance one period with the link torque ``τ_o + τ_e`` [N·m] of this sample held."""
        acc = self._accel(q, self.v, tau_link)
        acc += self.d
        self.q += np.multiply(self.v, self.dt, self._tmp)
        self.v += np.multiply(acc, self.dt, self._tmp)
