"""Generalised-momentum observer of the external joint torque, driven by the SEA torque ``τ_o``.

Why: the torque intent (65) takes ``‖τ_o‖ = ‖K(θ − q)‖``, but ``τ_o`` is the whole link-side
drive: ``M q'' + C q' + D_q q' + g = τ_o + τ_ext`` (3) with ``τ_ext = Jᵀ f_e`` the human's
torque. On an arm under gravity ``τ_o ≈ g(q)`` with nobody touching it, so ``w`` falls. The
observer estimates ``τ_ext`` alone from ``q, q', τ_o`` and the model.

Equations (De Luca's residual, in the package's regressors, :mod:`sea_hri.model.regressor`):
with the generalised momentum ``p = M(q) q' = Y_p(q, q') ψ`` and
``n(q, q') = −C(q, q')ᵀ q' + D_q q' + g(q) = Y_n(q, q') ψ``, the link dynamics (3) read
``p' = τ_o + τ_ext − n`` (``M' = C + Cᵀ``: no acceleration appears). The residual

``r(t) = K_O [ p(t) − p(0) − ∫₀ᵗ (τ_o − n + r) ds ]``

obeys ``r' = K_O (τ_ext − r)``: a first-order low-pass of ``τ_ext`` with bandwidth ``K_O``
[rad/s] (time constant ``1/K_O``), whatever the motion, when the model ``ψ`` is exact.
Here ``ψ = ψ^_q``, the controller's current estimate (the URDF's inertial parameters at the
start, then adapted by (16)); model error shows up in ``r`` as an apparent external torque.

Discretisation (period ``Δt``, sample ``k``): the momentum change over the period, with the
regressors of both samples and the current estimate, minus the trapezoidal integral of the
modelled drive, is the external impulse ``ε_k = (Y_p,k − Y_p,k−1) ψ − ½Δt (u_k + u_{k−1})``,
``u = τ_o − Y_n ψ`` (O(Δt³) per step for a smooth motion); the residual is the exact
solution of ``r' = K_O (ε_k/Δt − r)`` over the period:

``r_k = a r_{k−1} + (1 − a) ε_k / Δt``, ``a = exp(−K_O Δt)``

(stable for every ``K_O > 0``; a constant ``τ_ext`` is reached as ``1 − aᵏ``).

Cost per step: two (n, p)·(p,) products and a copy of ``Y_p``; the regressors are those the
controller's filtered regressor (7) already computes at this sample (``Y_p``, ``Y_n`` of
:meth:`~sea_hri.model.regressor.FilteredRegressor.update`).

Example::

    import numpy as np
    from sea_hri import load_robot
    from sea_hri.model.regressor import Regressors, true_parameters
    from sea_hri.control.momentum_observer import MomentumObserver

    robot = load_robot("two_link")
    reg = Regressors(robot)
    obs = MomentumObserver(robot.n, bandwidth_rad_s=50.0, dt=1e-3)
    q, dq = np.array([0.3, 0.5]), np.zeros(2)
    Yp, Yn = reg.momentum_and_rest(q, dq)
    psi = true_parameters(robot)
    obs.reset(Yp, Yn, psi, tau_o=Yn @ psi)  # at rest, the springs holding gravity: r = 0
    for _ in range(100):  # 0.1 s of 1 N·m more than gravity, and still at rest: held by −1 N·m
        obs.update(Yp, Yn, psi, tau_o=Yn @ psi + 1.0)
    print(obs.tau_ext)  # ≈ −(1 − exp(−50 · 0.1)) N·m = [−0.99, −0.99]
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError


class MomentumObserver:
    """Estimate ``τ^_ext`` [N·m] of the external joint torque (see the module docstring).

    Args:
        n: Number of joints.
        bandwidth_rad_s: ``K_O`` [rad/s], > 0: the estimate follows ``τ_ext`` with time
            constant ``1/K_O``.
        dt: Sample period ``Δt`` [s], > 0.

    Attributes:
        tau_ext: The estimate ``r_k`` [N·m], shape ``(n,)`` (an array this object owns and
            overwrites in place).
    """

    def __init__(self, n: int, bandwidth_rad_s: float, dt: float) -> None:
        if not (0.0 < bandwidth_rad_s < math.inf):
            raise ConfigError(f"momentum observer bandwidth = {bandwidth_rad_s!r} rad/s must be > 0 and finite")
        if not (0.0 < dt < math.inf):
            raise ConfigError(f"momentum observer dt = {dt!r} s must be > 0")
        self.n = int(n)
        self.bandwidth = float(bandwidth_rad_s)
        self.dt = float(dt)
        a = math.exp(-self.bandwidth * self.dt)
        self._a = np.array(a)
        self._gain = np.array((1.0 - a) / self.dt)
        self._half_dt = np.array(0.5 * self.dt)
        self.tau_ext = np.zeros(n)
        self._Yp_prev: np.ndarray | None = None
        self._u_prev = np.zeros(n)
        self._u = np.zeros(n)
        self._eps = np.zeros(n)
        self._dYp: np.ndarray | None = None

    def reset(self, Yp: np.ndarray, Yn: np.ndarray, psi: np.ndarray, tau_o: np.ndarray) -> None:
        """Start at sample 0 with ``r = 0`` (``Yp``, ``Yn``: (n, p) at that sample; ``psi``: (p,);
        ``tau_o`` [N·m] (n,))."""
        self._Yp_prev = np.array(Yp, dtype=float)
        self._dYp = np.zeros_like(self._Yp_prev)
        np.subtract(tau_o, np.dot(Yn, psi), self._u_prev)
        self.tau_ext[:] = 0.0

    def update(self, Yp: np.ndarray, Yn: np.ndarray, psi: np.ndarray, tau_o: np.ndarray) -> np.ndarray:
        """Advance to the next sample; return ``τ^_ext`` (the owned :attr:`tau_ext`).

        Args:
            Yp, Yn: ``Y_p``, ``Y_n`` at this sample, (n, p) (not kept: copied).
            psi: Current parameter estimate ``ψ^_q`` (p,).
            tau_o: SEA output torque ``K(θ − q)`` at this sample [N·m] (n,).
        """
        Yp_prev, dYp = self._Yp_prev, self._dYp
        if Yp_prev is None or dYp is None:
            raise ConfigError("MomentumObserver.update() before reset()")
        u, u_prev, eps = self._u, self._u_prev, self._eps
        Yn.dot(psi, u)
        np.subtract(tau_o, u, u)  # u_k = τ_o − Y_n ψ
        np.subtract(Yp, Yp_prev, dYp)
        dYp.dot(psi, eps)  # (Y_p,k − Y_p,k−1) ψ
        u_prev += u
        u_prev *= self._half_dt
        eps -= u_prev  # ε_k = Δp − ½Δt (u_k + u_{k−1})
        eps *= self._gain
        r = self.tau_ext
        r *= self._a
        r += eps  # r_k = a r_{k−1} + (1 − a) ε_k / Δt
        Yp_prev[...] = Yp
        u_prev[...] = u
        return r
