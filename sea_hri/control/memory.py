"""Composite learning: a memory of the prediction-error data for (16) (beyond the paper).

Why: the prediction-error term of (16), ``W_qᵀ e_p`` with ``e_p = W_q ψ^_q − F[τ]``, is a gradient
step on the *current* sample. It fits the parameters that the present motion excites and forgets
the rest: after a human moves the arm elsewhere the estimate has moved to fit there, and the
return to the path starts from a worse model than the one the circle had taught (measured in
``docs/robustness.md``). Keeping the data instead of the last error (composite learning with a
memory of the regressor, as in Pan and Yu's interval-excitation designs) gives every sample of the
last ``~T`` seconds a say:

``Q' = −Q/T + c_p W_qᵀ W_q``, ``b' = −b/T + c_p W_qᵀ F[τ]``  (``c_p`` as in (16): no data from a
phase where ``τ_e`` is not measured and the human may act),

``r = Q ψ^_q − b = ∫ e^{−(t−s)/T} c_p W_qᵀ(s) (W_q(s) ψ^_q − F[τ](s)) ds``: the prediction errors
of *all* the remembered samples at the *current* estimate, and the update

``ψ^_q' += −γ_m L^{½} (A + εI)⁻¹ L^{½} r``, ``A = L^{½} Q L^{½}``, ``L = diag(L_q)``,
``ε = 10⁻³ tr(A)/p``

moves ``ψ^_q`` towards the least-squares fit of all that data at the rate ``γ_m`` [1/s] in every
direction the memory has seen excited (eigenvalues of ``A`` well above ``ε``), more slowly in the
others, whatever the robot and the units of ``ψ_q`` (``L_q`` only sets the metric): ``γ_m`` carries
from robot to robot.

Stability: with the data exact (``b = Q ψ_q``), ``r = Q Δψ`` and, with ``y = L^{-½} Δψ``, the term
adds ``−γ_m yᵀ (A + εI)⁻¹ A y ≤ 0`` to ``V' `` of (23) for ``V = ½ Δψᵀ L⁻¹ Δψ`` (``(A + εI)⁻¹ A``
is symmetric positive semi-definite: the two commute). (20)-(38) hold as with the printed term.
The solve runs every ``every`` control steps with the step ``every·Δt`` (explicit Euler,
``γ_m every Δt ≪ 1``).
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError


class RegressorMemory:
    """The data ``Q``, ``b`` of the composite-learning term and its update (see the module).

    Args:
        L_q: Adaptation gains of ``ψ^_q`` (p,), the metric (0: a parameter not adapted).
        memory_s: ``T`` [s]. gamma_m: ``γ_m`` [1/s]. dt: Control period [s].
        every: Solve and update every this many calls of :meth:`step`.

    Attributes:
        Q: ``∫ e^{−(t−s)/T} c_p W_qᵀ W_q ds`` (p, p). b: ``∫ e^{−(t−s)/T} c_p W_qᵀ F[τ] ds`` (p,).
    """

    def __init__(self, L_q: np.ndarray, memory_s: float, gamma_m: float, dt: float, every: int = 10) -> None:
        for name, value in (("composite_memory_s", memory_s), ("composite_memory_rate_per_s", gamma_m)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ConfigError(f"controller {name} = {value!r} must be > 0")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ConfigError(f"controller composite_memory_every = {every!r} must be an integer >= 1")
        if gamma_m * dt * every >= 0.1:
            raise ConfigError(
                f"controller composite_memory_rate_per_s = {gamma_m!r}: the Euler step needs "
                f"γ_m · every · Δt < 0.1 (every = {every}, Δt = {dt} s)"
            )
        self.sqrt_L = np.sqrt(np.asarray(L_q, dtype=float))
        p = self.sqrt_L.size
        self.p = p
        self.dt = float(dt)
        self.every = int(every)
        self.decay = math.exp(-self.dt / float(memory_s))
        self._decay0, self._c0 = np.array(self.decay), np.array(0.0)
        self.gamma_m = float(gamma_m)
        self.Q = np.zeros((p, p))
        self.b = np.zeros(p)
        self._count = 0
        self._WtW = np.zeros((p, p))
        self._Wtf = np.zeros(p)
        self._A = np.zeros((p, p))
        self._r = np.zeros(p)

    def reset(self) -> None:
        """Forget every sample."""
        self.Q[:] = 0.0
        self.b[:] = 0.0
        self._count = 0

    def record(self, W: np.ndarray, F_tau: np.ndarray, weight: float) -> None:
        """Add one sample ``(W_q, F[τ])`` with weight ``c_p`` (0 records nothing but still forgets)."""
        decay = self._decay0  # 0-d operands: a Python float costs a scalar conversion per ufunc call
        self.Q *= decay
        self.b *= decay
        if weight == 0.0:
            return
        c = self._c0
        c.fill(self.dt * weight)
        WtW = W.T.dot(W, self._WtW)
        WtW *= c
        self.Q += WtW
        Wtf = F_tau.dot(W, self._Wtf)
        Wtf *= c
        self.b += Wtf

    def step(self, psi: np.ndarray, c_p: float) -> None:
        """Every ``every`` calls: ``ψ^_q += −every Δt c_p γ_m L^{½} (A + εI)⁻¹ L^{½} (Q ψ^_q − b)`` in place."""
        self._count += 1
        if self._count < self.every:
            return
        self._count = 0
        if c_p == 0.0:
            return
        s = self.sqrt_L
        A = np.multiply(self.Q, s[:, None], self._A)
        A *= s[None, :]
        trace = float(np.trace(A))
        if not trace > 0.0:
            return
        A.flat[:: self.p + 1] += 1e-3 * trace / self.p
        r = np.dot(self.Q, psi, self._r)
        r -= self.b
        r *= s
        z = np.linalg.solve(A, r)
        z *= s
        z *= -self.every * self.dt * c_p * self.gamma_m
        psi += z
