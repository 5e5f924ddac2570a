"""Motor level (51)-(54): make the rotor ``θ`` follow the observed desired input ``θ^_d``.

(51) ``s^_θ = θ' − θ^_r' = Δθ^' + α_θ Δθ^``, ``Δθ^ = θ − θ^_d``;
(52) ``θ^_r' = θ^_d' − α_θ Δθ^``, hence ``θ^_r'' = θ^_d'' − α_θ (θ' − θ^_d')``;
(53) ``τ = K(θ − q) − K_θ s^_θ + B θ^_r'' + Y_θ(θ^_r') ψ^_θ`` with ``Y_θ(v) = diag(v)``;
(54) ``ψ^_θ' = −L_θ Y_θ(θ^_r') s^_θ`` (direct adaptation of ``D_θ``), explicit Euler, projected
on ``0 ≤ ψ^_θ ≤ ψ_θ,max`` (a friction is not negative, and a user knows a bound of it; the
projection on a convex set that holds the true value only removes a part of the update that moves
away from it, so the Lyapunov argument is kept). The upper bound matters with a fast ``L_θ``: the
motor's tracking lag (``θ^_d''`` is band-limited) correlates ``s^_θ`` with ``θ^_r'`` and (54) drifts
upwards, and an over-compensated friction is negative damping.

``θ^_d''`` comes from :class:`sea_hri.control.observer.FilteredDerivative` (see there why the
printed one is ill-posed).
"""

from __future__ import annotations

import numpy as np

_ZERO = np.array(0.0)  # a 0-d operand: a Python float costs a scalar conversion in every ufunc call


class MotorLevel:
    """The SEA torque law (53) with the adaptation (54).

    Args:
        B: Rotor inertias [kg·m²] (n,). alpha_theta: ``α_θ`` [1/s].
        K_theta: [N·m·s/rad] (n,). L_theta: (n,). dt: Control period [s].
        project: Clip ``ψ^_θ`` at ``≥ 0`` after each step (False: the printed (54)).
        psi_theta_max: Upper bound of ``ψ^_θ`` [N·m·s/rad] (n,), applied with ``project`` (inf: none).

    Attributes:
        psi_theta: ``ψ^_θ``, estimate of ``diag(D_θ)`` [N·m·s/rad].
        s_theta: last ``s^_θ`` [rad/s]. dtheta_r: last ``θ^_r'`` [rad/s]. ddtheta_r: last ``θ^_r''``.
    """

    def __init__(
        self,
        B: np.ndarray,
        alpha_theta: float,
        K_theta: np.ndarray,
        L_theta: np.ndarray,
        dt: float,
        project: bool = True,
        psi_theta_max: np.ndarray | None = None,
    ) -> None:
        n = B.size
        self.B = np.asarray(B, dtype=float)
        self.alpha = float(alpha_theta)
        self.K_theta = np.asarray(K_theta, dtype=float)
        self.L_theta = np.asarray(L_theta, dtype=float)
        self.dt = float(dt)
        self.project = bool(project)
        self.psi_theta_max = np.full(n, np.inf) if psi_theta_max is None else np.asarray(psi_theta_max, dtype=float)
        self._bounded = bool(np.any(np.isfinite(self.psi_theta_max)))
        # rows [B, ψ^_θ, K_θ] meet [θ^_r'', θ^_r', s^_θ] in one product (torque_stacked)
        self._coef = np.zeros((3, n))
        self._coef[0], self._coef[2] = self.B, self.K_theta
        self.psi_theta = self._coef[1]
        self._Q = np.zeros((3, n))  # rows θ^_r'', θ^_r', s^_θ
        self.ddtheta_r, self.dtheta_r, self.s_theta = self._Q
        self._Q_r = self._Q[:2]
        self._S = np.zeros((2, n))  # rows θ', θ
        self._S_rows = tuple(self._S)
        self._P = np.zeros((3, n))
        self._P_rows = tuple(self._P)
        self.tau = np.zeros(n)
        self._tmp = np.zeros(n)
        self._minus_dt_L = -self.dt * self.L_theta
        self._minus_alpha0 = np.array(-self.alpha)  # cheaper numpy operand than a Python float

    def reset(self, psi_theta: np.ndarray | None = None) -> None:
        """Set ``ψ^_θ`` (default 0)."""
        self.psi_theta[:] = 0.0 if psi_theta is None else psi_theta

    def torque(
        self,
        theta: np.ndarray,
        dtheta: np.ndarray,
        tau_o: np.ndarray,
        theta_hat: np.ndarray,
        dtheta_hat: np.ndarray,
        ddtheta_hat: np.ndarray,
    ) -> np.ndarray:
        """``τ`` of (53) [N·m] (array owned by this object).

        Args:
            theta, dtheta: ``θ`` [rad], ``θ'`` [rad/s]. tau_o: ``K(θ − q)`` [N·m].
            theta_hat, dtheta_hat, ddtheta_hat: ``θ^_d``, ``θ^_d'``, ``θ^_d''``.
        """
        return self.torque_stacked(theta, dtheta, tau_o, np.stack((ddtheta_hat, dtheta_hat, theta_hat)))

    def torque_stacked(self, theta: np.ndarray, dtheta: np.ndarray, tau_o: np.ndarray, hats: np.ndarray) -> np.ndarray:
        """:meth:`torque` with ``hats`` the (3, n) stack ``[θ^_d'', θ^_d', θ^_d]``
        (:attr:`sea_hri.control.observer.DesiredInputObserver.hats`, read in place on the hot path):
        ``θ^_r'`` (52), ``s^_θ`` (51), ``θ^_r''`` and ``τ`` (53) in few numpy calls on stacks."""
        S, Q, P = self._S, self._Q, self._P
        S0, S1 = self._S_rows
        S0[...] = dtheta
        S1[...] = theta
        R = np.subtract(S, hats[1:3], self._Q_r)  # [θ' − θ^_d', Δθ^]
        R *= self._minus_alpha0
        R += hats[0:2]  # [θ^_r'', θ^_r'] = [θ^_d'' − α (θ' − θ^_d'), θ^_d' − α Δθ^]
        np.subtract(dtheta, self.dtheta_r, self.s_theta)  # s^_θ = θ' − θ^_r'
        np.multiply(self._coef, Q, P)  # [B θ^_r'', ψ^_θ θ^_r', K_θ s^_θ]
        P0, P1, P2 = self._P_rows
        tau = np.add(P0, tau_o, self.tau)
        tau -= P2
        tau += P1
        return tau

    def adapt(self) -> None:
        """One Euler step of (54) with the last ``θ^_r'`` and ``s^_θ``."""
        tmp = np.multiply(self.dtheta_r, self.s_theta, self._tmp)
        tmp *= self._minus_dt_L
        self.psi_theta += tmp
        if self.project:
            np.maximum(self.psi_theta, _ZERO, out=self.psi_theta)  # projection: D_θ ≥ 0
            if self._bounded:
                np.minimum(self.psi_theta, self.psi_theta_max, out=self.psi_theta)  # and ≤ its bound
