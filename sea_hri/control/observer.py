"""Adaptive observer of the desired motor position (49)-(50) and a well-posed ``θ^_d''``.

(49) ``θ^_d' = η + β e_o``, ``η' = B⁻¹ (τ − K(θ − q) − D^_θo η + K_e e_o)``,
``e_o = θ_d − θ^_d`` (``θ_d`` from (15), computed algebraically each step);
(50) ``ψ^_o' = −L_o Y_θ(η) z``, ``z = θ' − η``, ``D^_θo = diag(ψ^_o)``, ``Y_θ(η) = diag(η)``,
projected on ``ψ^_o ≥ 0``.

Discretization: the control value of (49)-(50) at sample ``k`` uses the states at ``k``;
:meth:`DesiredInputObserver.advance` then integrates them over one control period with the
applied (saturated) torque held, by explicit Euler (the observer poles, roots of
``s² + βs + K_e/B``, must satisfy ``|p| Δt ≪ 1``: 0.096 for the paper's gains at 1 kHz).

**Why not the printed ``θ^_d''``.** The exact derivative of ``θ^_d' = η + β e_o`` contains
``η' ∝ B⁻¹ τ``, so ``B θ^_r''`` in (53) contains ``τ`` itself and the law is implicit (an
algebraic loop that cancels ``τ`` on both sides); a raw backward difference of ``θ^_d'``
closes that loop through one sample delay and diverges within 0.1 s (tested).
:class:`FilteredDerivative` gives the well-posed alternative used here: the band-limited
derivative ``N s / (s + N)`` of ``θ^_d'`` (Tustin), bandwidth ``N`` [rad/s] (default 5, see below):
its error at frequency ``ω`` is ``|N/(jω + N) − 1| = ω/√(ω² + N²)`` of the true derivative
(10 % at ``ω = N/10``: 0.5 % in gain, 5.7° in phase). ``"none"`` drops ``B θ^_d''``.

Why the bandwidth must be low: since ``B θ^_d''`` contains ``B η' = τ − …``, the feed-forward
``B θ^_d''`` filtered by ``N/(s + N)`` closes a loop ``τ → B θ^_d'' → τ`` of gain ``N/(s + N)``
(about 1 below ``N``): the torque law acquires an integrator of bandwidth ``N``. It stays
benign only well below the SEA resonance ``√(K/B)`` (15.8 rad/s on the two-link arm).
Measured on the two-link scenario with ``D_q = 0.5`` (``python tests/test_paper_two_link.py``),
peak ``|τ|`` / largest per-step ``|Δτ|`` after the release: ``N = 20``: 372 / 50 N·m;
``N = 10``: 111 / 12 N·m; ``N = 5`` (the default): 18.6 / 1.9 N·m; ``"none"``: 14.9 / 0.9 N·m.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ConfigError

DERIVATIVE_MODES = ("filtered", "none", "backward_difference")
_ZERO = np.array(0.0)  # a 0-d operand: a Python float costs a scalar conversion in every ufunc call


class FilteredDerivative:
    """Discrete derivative of a vector signal, one sample per call.

    Modes:

    * ``"filtered"``: ``N s/(s + N)`` by the bilinear rule,
      ``d_k = a d_{k−1} + b (u_k − u_{k−1})``, ``a = (2 − NΔt)/(2 + NΔt)``,
      ``b = 2N/(2 + NΔt)``, run in the state form ``d_k = ζ_k + b u_k``,
      ``ζ_{k+1} = a d_k − b u_k`` (no copy of ``u_{k−1}`` kept);
    * ``"backward_difference"``: ``(u_k − u_{k−1}) / Δt`` (what diverges in the printed law);
    * ``"none"``: 0.

    Args:
        size: Signal length. mode: See above. bandwidth: ``N`` [rad/s] (filtered mode).
        dt: Sample period [s]. out: The (size,) array to hold the derivative (default: a new one),
            e.g. the ``θ^_d''`` row of :attr:`DesiredInputObserver.hats`.
    """

    def __init__(self, size: int, mode: str, bandwidth: float, dt: float, out: np.ndarray | None = None) -> None:
        if mode not in DERIVATIVE_MODES:
            raise ConfigError(f"theta_d_ddot = {mode!r}; known: {DERIVATIVE_MODES}")
        if mode == "filtered" and not (0 < bandwidth < np.inf):
            raise ConfigError(f"theta_d_ddot_bandwidth_rad_s = {bandwidth!r} must be > 0")
        self.mode = mode
        self._filtered = mode == "filtered"
        self._none = mode == "none"
        self.N = float(bandwidth)
        self.dt = float(dt)
        nd = self.N * self.dt
        self._a = (2.0 - nd) / (2.0 + nd)
        self._b = 2.0 * self.N / (2.0 + nd)
        self._a0, self._b0 = np.array(self._a), np.array(self._b)  # cheaper numpy operands
        self.d = np.zeros(size) if out is None else out  # out: a row of another object's stack (written in place)
        self.d[...] = 0.0
        self._u_prev = np.zeros(size)
        self._zeta = np.zeros(size)  # ζ_k = a d_{k−1} − b u_{k−1} (filtered mode)
        self._tmp = np.zeros(size)

    def reset(self, u: np.ndarray, d: np.ndarray | None = None) -> None:
        """Start at ``u`` with derivative ``d`` (default 0)."""
        self._u_prev[:] = u
        self.d[:] = 0.0 if d is None else d
        np.multiply(self.d, self._a, out=self._zeta)
        self._zeta -= self._b * self._u_prev

    def update(self, u: np.ndarray) -> np.ndarray:
        """Take sample ``u``; return the derivative estimate (array owned by this object)."""
        if self._filtered:
            bu = np.multiply(u, self._b0, self._tmp)
            d = np.add(self._zeta, bu, self.d)  # d_k = ζ_k + b u_k
            np.multiply(d, self._a0, self._zeta)
            self._zeta -= bu  # ζ_{k+1} = a d_k − b u_k
            return d
        if self._none:
            return self.d
        np.subtract(u, self._u_prev, out=self._tmp)
        np.multiply(self._tmp, 1.0 / self.dt, out=self.d)
        self._u_prev[:] = u
        return self.d


class DesiredInputObserver:
    """The adaptive observer (49)-(50) of ``θ_d``, ``θ_d'``.

    Args:
        B: Rotor inertias [kg·m²] (n,). beta: ``β`` [1/s]. K_e: [N·m/rad] (n,).
        L_o: Adaptation gain of ``D^_θo`` (n,). dt: Control period [s].
        project: Clip ``ψ^_o`` at ``≥ 0`` after each step (False: the printed (50)).

    Attributes:
        theta_hat: ``θ^_d`` [rad]. eta: ``η`` [rad/s]. psi_o: ``ψ^_o`` = diag of ``D^_θo``
            [N·m·s/rad]. e_o: last ``θ_d − θ^_d``. dtheta_hat: last ``θ^_d'``.
    """

    def __init__(
        self, B: np.ndarray, beta: float, K_e: np.ndarray, L_o: np.ndarray, dt: float, project: bool = True
    ) -> None:
        n = B.size
        self.project = bool(project)
        self.B_inv = 1.0 / np.asarray(B, dtype=float)
        self.beta = float(beta)
        self.K_e = np.asarray(K_e, dtype=float)
        self.L_o = np.asarray(L_o, dtype=float)
        self.dt = float(dt)
        # rows [θ^_d'', θ^_d', θ^_d, η, e_o] (row 0 for the derivative filter, see hats): the motor level
        # reads [θ^_d'', θ^_d', θ^_d] as one stack, [η, e_o] meets [ψ^_o, −K_e] in one product
        # (D^_θo η − K_e e_o) and [θ^_d, η] is advanced by one sum
        self._buf = np.zeros((5, n))
        #: ``[θ^_d'', θ^_d', θ^_d]`` as one (3, n) view (row 0 written by a FilteredDerivative given it as out)
        self.hats = self._buf[0:3]
        self.dtheta_hat, self.theta_hat, self.eta, self.e_o = self._buf[1], self._buf[2], self._buf[3], self._buf[4]
        self._state = self._buf[3:5]
        self._advanced = self._buf[2:4]  # [θ^_d, η]
        self._gains = np.zeros((2, n))
        self.psi_o = self._gains[0]
        self._gains[1] = -self.K_e
        self._t2 = np.zeros(n)
        self._t3 = np.zeros((2, n))
        self._t3_rows = tuple(self._t3)
        self._dt_B_inv = self.dt * self.B_inv
        # increments [θ^_d' Δt, (τ − τ_o − D^_θo η + K_e e_o) Δt/B] of [θ^_d, η], scaled by one product
        self._incr = np.zeros((2, n))
        self._incr_rows = tuple(self._incr)
        self._incr_scale = np.vstack([np.full(n, self.dt), self._dt_B_inv])
        self._minus_dt_L = -self.dt * self.L_o
        self._beta0, self._dt0 = np.array(self.beta), np.array(self.dt)  # cheaper numpy operands

    def reset(self, theta_d: np.ndarray, dtheta: np.ndarray, psi_o: np.ndarray | None = None) -> None:
        """``θ^_d = θ_d`` (so ``e_o(0) = 0``), ``η = θ'`` (so ``z(0) = 0``), ``ψ^_o`` (default 0)."""
        self.theta_hat[:] = theta_d
        self.eta[:] = dtheta
        self.psi_o[:] = 0.0 if psi_o is None else psi_o
        self.e_o[:] = 0.0
        self.dtheta_hat[:] = dtheta

    def output(self, theta_d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(θ^_d, θ^_d', e_o)`` at the current sample for the algebraic ``θ_d`` of (15)."""
        np.multiply(np.subtract(theta_d, self.theta_hat, self.e_o), self._beta0, self.dtheta_hat)
        self.dtheta_hat += self.eta
        return self.theta_hat, self.dtheta_hat, self.e_o

    def advance(self, tau: np.ndarray, tau_o: np.ndarray, dtheta: np.ndarray, adapt: bool = True) -> None:
        """Integrate (49)-(50) over one period with the applied torque ``τ`` held.

        Args:
            tau: Applied motor torque [N·m]. tau_o: ``K(θ − q)`` [N·m]. dtheta: ``θ'`` [rad/s].
            adapt: Update ``ψ^_o`` (50).
        """
        # ψ^_o' = −L_o η ⊙ (θ' − η)   (with η at the current sample)
        if adapt:
            t2 = np.subtract(dtheta, self.eta, self._t2)
            t2 *= self.eta
            t2 *= self._minus_dt_L
        # θ^_d ← θ^_d + Δt θ^_d', η ← η + Δt B⁻¹ (τ − τ_o − D^_θo η + K_e e_o), both with the values
        # at the current sample: the two increments scaled by one product, added by one sum
        incr, t1 = self._incr, self._incr_rows[1]
        incr[0] = self.dtheta_hat
        np.subtract(tau, tau_o, t1)
        np.multiply(self._gains, self._state, self._t3)  # [D^_θo η, −K_e e_o]
        t1 -= self._t3_rows[0]
        t1 -= self._t3_rows[1]
        incr *= self._incr_scale
        self._advanced += incr
        if adapt:
            self.psi_o += self._t2
            if self.project:
                np.maximum(self.psi_o, _ZERO, out=self.psi_o)  # projection: D^_θo ≥ 0
