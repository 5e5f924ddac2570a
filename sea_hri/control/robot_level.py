"""Robot level (11)-(16): the desired motor position ``θ_d`` and the composite adaptation.

Reference velocity (12), extended with a null-space posture term for redundant arms and
written for a re-planned reference ``x_ref`` (``= x_d`` in the printed law):

``q'_r = w [J⁺ u + N k_n (q_rest − q)]``, ``u = x_ref' − α_q (x − x_ref)``,
``N = I − J⁺J``, ``J⁺ = Jᵀ(JJᵀ + λ²I)⁻¹`` (damped least squares).

Its exact time derivative, with ``A = JJᵀ + λ²I`` factorized once per step (no ``q''``):

``q''_r = w' [J⁺u + N k_n e_n] + w [(J⁺)'(u − J k_n e_n) + J⁺(u' − J' k_n e_n) − k_n (q' − J⁺J q')]``,
``u' = x_ref'' − α_q (J q' − x_ref')``, ``e_n = q_rest − q``,
``(J⁺)' v = J'ᵀ y − J⁺ (J' Jᵀ y + J J'ᵀ y)``, ``y = A⁻¹ v``.

(11) ``s_q = q' − q'_r``; (15) ``θ_d = q − K⁻¹ (w K_q s_q − Y_q(q, q', q'_r, q''_r) ψ^_q)``.

(16), composite adaptation, with the sign that makes (21)-(23) hold:
``ψ^_q' = −L_q [c_s Y_qᵀ s_q + c_p W_qᵀ e_p] − σ L_q (ψ^_q − ψ^_q(0))``,
``e_p = W_q ψ^_q − F[τ_e + K(θ − q)]`` (predicted minus measured), ``F = λ/(s + λ)``.
The printed law has ``c_s = c_p = 1``, ``σ = 0``. Robust variant (default): ``c_s = w`` (no
tracking-driven drift while the human is in charge, when ``Y_q`` reduces to the gravity
regressor and ``s_q = q'`` is the human's motion), ``c_p = 1`` with a force sensor and
``c_p = w`` when ``τ_e`` is not measured (intent ``tau_o``, where ``τ_e ≈ 0`` is only assumed
in robot-in-charge), optional leakage ``σ`` and a projection keeping the friction
estimates ``≥ 0``. The update is skipped while the motor torque saturates.

Normalised prediction-error term (``γ_p > 0``, beyond the paper): ``W_qᵀ e_p`` becomes
``W_qᵀ N e_p`` with ``N = γ_p (W_q L_q W_qᵀ + ε I)⁻¹``, ``ε = 10⁻² tr(W_q L_q W_qᵀ)/n``, so that
the prediction error alone decays at ``γ_p`` [1/s] whatever the robot and the scale of ``L_q``;
``N`` is symmetric positive definite, so ``V'`` of (23) keeps ``−Δψᵀ W_qᵀ N W_q Δψ ≤ 0``.
The pseudoinverse gains damping near a singularity (:func:`singular_damping`), with its time
derivative in ``q''_r``.

Null space (``n > m``): the posture term pulls the self-motion towards ``q_rest`` with rate
``k_n`` [1/s] while the robot is in charge (it is weighted by ``w`` like the rest of
``q'_r``, so the arm stays passive in every direction when the human is in charge); the
task motion is not disturbed since ``J N ≈ 0``. For ``n ≤ m`` it is off.
"""

from __future__ import annotations

import numpy as np

from ..model.regressor import FilteredRegressor, Regressors

# hot path: module-level aliases and positional ``out`` (each numpy call costs ~0.3 µs here)
_add, _subtract, _multiply = np.add, np.subtract, np.multiply
# products as ``a.dot(b, out)``: the method skips np.dot's dispatch layer (~0.25 µs a call), same result
_ZERO = np.array(0.0)  # a 0-d operand: a Python float costs a scalar conversion (~1 µs) in every ufunc call


def _det_adjugate(A: np.ndarray, shift: float = 0.0) -> tuple[float, tuple[tuple[float, ...], ...]] | None:
    """``(det B, adj B)`` of ``B = A + shift·I`` for a small symmetric ``A`` (m ≤ 3), in Python floats
    (cheaper than numpy calls at this size); None for larger ones."""
    m = A.shape[0]
    if m == 1:
        return float(A[0, 0]) + shift, ((1.0,),)
    if m == 2:
        (a, b), (_, d) = A.tolist()
        a += shift
        d += shift
        return a * d - b * b, ((d, -b), (-b, a))
    if m == 3:
        (a, b, c), (_, e, f), (_, _, i) = A.tolist()
        a += shift
        e += shift
        i += shift
        c00, c01, c02 = e * i - f * f, c * f - b * i, b * f - c * e
        c11, c12, c22 = a * i - c * c, b * c - a * f, a * e - b * b
        return a * c00 + b * c01 + c * c02, ((c00, c01, c02), (c01, c11, c12), (c02, c12, c22))
    return None


def _inverse_spd_small(A: np.ndarray, lam2: float, out: np.ndarray) -> np.ndarray:
    """``(A + λ² I)⁻¹`` for a symmetric ``A``: closed form (adjugate) for m = 2, 3, else LAPACK."""
    m = A.shape[0]
    if m in (2, 3):
        det, adj = _det_adjugate(A, lam2)  # type: ignore[misc]  # not None for m ≤ 3
        out[...] = adj
        out *= np.array(1.0 / det)
        return out
    B = A.copy()
    B.flat[:: m + 1] += lam2
    out[...] = np.linalg.inv(B)
    return out


def singular_damping(
    J: np.ndarray, dJ: np.ndarray, threshold: float, damping: float, A0: np.ndarray | None = None
) -> tuple[float, float]:
    """Extra damping ``λ_s²`` of the pseudoinverse near a singularity and its time derivative.

    ``μ = det(JJᵀ) / (tr(JJᵀ)/(m − 1))^{m−1}`` (``= JJᵀ`` for ``m = 1``) is a smooth measure of
    the smallest squared singular value of ``J`` [task unit²]; ``λ_s² = λ_s,max² (1 − μ/ε²)²``
    while ``μ < ε²``, else 0 (C¹ in ``μ``). ``μ'`` uses ``(JJᵀ)' = J'Jᵀ + JJ'ᵀ`` and
    ``det' = tr(adj(JJᵀ) (JJᵀ)')``, so ``q''_r`` stays the exact derivative of ``q'_r``.

    Args:
        J, dJ: Task Jacobian and its time derivative (m, n). threshold: ``ε`` [task unit].
        damping: ``λ_s,max`` [task unit]. A0: ``JJᵀ`` if already computed.

    Returns:
        ``(λ_s², (λ_s²)')`` [task unit², task unit²/s]; ``(0, 0)`` for ``m > 3``.
    """
    A0 = J @ J.T if A0 is None else A0
    m = A0.shape[0]
    if m > 3:
        return 0.0, 0.0
    eps2 = threshold * threshold
    k = m - 1
    det, adj = _det_adjugate(A0)  # type: ignore[misc]  # not None for m ≤ 3
    if m > 1:  # tr(A0) in Python floats (the same sum as A0.trace(), without a numpy call)
        rows = A0.tolist()
        trace = rows[0][0] + rows[1][1] if m == 2 else rows[0][0] + rows[1][1] + rows[2][2]
        T = trace / k
    else:
        T = 1.0
    if T <= 0.0:  # J = 0: as singular as it gets (μ = 0), and no finite derivative of μ to follow
        return damping * damping, 0.0
    mu = det / T**k if m > 1 else det
    if mu >= eps2:  # away from a singularity there is nothing else to compute
        return 0.0, 0.0
    A0_dot = dJ @ J.T
    A0_dot += A0_dot.T
    det_dot = float(np.sum(np.asarray(adj) * A0_dot))
    if m == 1:
        mu_dot = det_dot
    else:
        T_dot = float(np.trace(A0_dot)) / k
        mu_dot = det_dot / T**k - k * det * T_dot / T ** (k + 1)
    r = 1.0 - mu / eps2
    lam2 = damping * damping
    return lam2 * r * r, -2.0 * lam2 * r * mu_dot / eps2


class RobotLevel:
    """Computes ``q'_r, q''_r, s_q, θ_d`` (11)-(15) and updates ``ψ^_q`` (16).

    Args:
        regressors: The robot's :class:`sea_hri.model.regressor.Regressors`.
        K: SEA stiffness [N·m/rad] (n,).
        alpha_q: ``α_q`` [1/s]. K_q: (n,) [N·m·s/rad]. L_q: (p,) adaptation gains.
        dt: Control period [s].
        pinv_damping: ``λ`` of ``J⁺``.
        null_space_gain: ``k_n`` [1/s] (ignored when ``n ≤ m``).
        filter_lambda: ``λ`` of the filtered regressor (7) [rad/s].
        composite: Use the prediction-error term of (16).
        leakage: ``σ`` [1/s] (0: none).
        friction_columns: Indices of the ``D_q`` parameters (projected to ``≥ 0``).
        composite_every: Run the filtered regressor and the prediction-error term every this
            many steps (filter sampled at ``composite_every·dt``, term weighted by
            ``composite_every`` so its mean rate is unchanged); 1 = every step.
        gamma_p: ``γ_p`` [1/s] of the normalised prediction-error term (0: printed ``W_qᵀ e_p``).
        singular_threshold, singular_damping: ``ε``, ``λ_s,max`` of :func:`singular_damping`
            [task unit] (0: constant damping only).
        printed_e_p_sign: Use the printed ``e_p = F[τ] − W_q ψ^_q`` (for the printed preset).
        project: Clip the friction estimates at ``≥ 0`` after each step.
    """

    def __init__(
        self,
        regressors: Regressors,
        K: np.ndarray,
        alpha_q: float,
        K_q: np.ndarray,
        L_q: np.ndarray,
        dt: float,
        pinv_damping: float,
        null_space_gain: float,
        filter_lambda: float,
        composite: bool = True,
        leakage: float = 0.0,
        friction_columns: np.ndarray | None = None,
        composite_every: int = 1,
        gamma_p: float = 0.0,
        singular_threshold: float = 0.0,
        singular_damping: float = 0.0,
        printed_e_p_sign: bool = False,
        project: bool = True,
    ) -> None:
        self.regressors = regressors
        n, p = regressors.n, regressors.p
        self.n, self.p = n, p
        self.K_inv = 1.0 / np.asarray(K, dtype=float)
        self.alpha = alpha_q
        self.K_q = np.asarray(K_q, dtype=float)
        self.L_q = np.asarray(L_q, dtype=float)
        self.dt = float(dt)
        self.lam2 = float(pinv_damping) ** 2
        self.singular_threshold = float(singular_threshold)
        self.singular_damping = float(singular_damping)
        self._adaptive = self.singular_threshold > 0.0 and self.singular_damping > 0.0
        self.lam2_s = 0.0  # singular damping of the last reference() [task unit²]
        self.k_n = null_space_gain
        self.composite = bool(composite) and bool(np.any(self.L_q > 0))
        self.leakage = float(leakage)
        self.friction_columns = (
            np.arange(regressors.p_inertial, regressors.p_inertial + n)
            if friction_columns is None
            else np.asarray(friction_columns)
        )
        self.every = int(composite_every)
        self.gamma_p = float(gamma_p)
        self.printed_e_p_sign = bool(printed_e_p_sign)
        self.project = bool(project)
        self._normalised = self.composite and self.gamma_p > 0.0
        self._gamma_p0 = np.array(self.gamma_p)
        self._gesv = None
        if self._normalised and n > 3:
            # LAPACK dgesv (LU with partial pivoting, as np.linalg.solve) through scipy's thin
            # wrapper: ~1.6 µs against ~17 µs for np.linalg.solve's Python layers at n = 7.
            # Imported here: scipy.linalg costs ~0.3 s of start-up, only this path needs it.
            from scipy.linalg.lapack import dgesv

            self._gesv = dgesv
        self._WL = np.zeros((n, p))
        self._G = np.zeros((n, n))
        self._G_diag = self._G.reshape(-1)[:: n + 1]  # view of G's diagonal (cheaper than G.flat)
        self._G_inv = np.zeros((n, n))
        self._Ne_p = np.zeros(n)
        self._count = 0
        self.filtered = FilteredRegressor(regressors, filter_lambda, dt * self.every)
        self.psi = np.zeros(p)
        self.psi0 = np.zeros(p)
        self._minus_dt_L = -self.dt * self.L_q
        # one gain for every parameter: −Δt L_q folds into the (n,) weights of the two products
        self._uniform_L = float(self._minus_dt_L[0]) if p and np.all(self._minus_dt_L == self._minus_dt_L[0]) else None
        fc = self.friction_columns
        contiguous = fc.size > 0 and np.all(np.diff(fc) == 1)
        self._psi_friction = self.psi[fc[0] : fc[-1] + 1] if contiguous else None  # a view
        self.q_rest = np.zeros(n)
        # outputs
        self.dq_r = np.zeros(n)
        self.ddq_r = np.zeros(n)
        self.s_q = np.zeros(n)
        self.theta_d = np.zeros(n)
        self.Y = np.zeros((n, p))
        self.e_p = np.zeros(n)
        self.W = np.zeros((n, p))
        self.F_tau = np.zeros(n)  # F[τ_meas] of the last composite step
        m = regressors.robot.m
        self.m = m
        # P = A⁻¹ [J | J'] (m, 2n); J⁺ = Jᵀ A⁻¹ is the transpose of its first block (a view)
        self._P = np.zeros((m, 2 * n))
        self._P_J = self._P[:, :n]
        self.J_pinv = self._P_J.T
        self._A = np.zeros((m, m))
        self._A_inv = np.zeros((m, m))
        # [J' | J | J'], so that [J | J'] and [J' | J] are both views (one product each)
        self._K3 = np.zeros((m, 3 * n))
        self._dJ_left, self._J, self._dJ_right = self._K3[:, :n], self._K3[:, n : 2 * n], self._K3[:, 2 * n :]
        self._J_dJ, self._dJ_J = self._K3[:, n:], self._K3[:, : 2 * n]
        self._R = np.zeros((3, m))  # rows x_ref, x_ref', x_ref''
        self._X = np.zeros((2, m))  # rows x, x' = J q'
        self._UD = np.zeros((2, m))  # rows u (then v = u − J k_n e_n), u'
        # the row views, made once and public: the controller writes x_ref, x_ref', x_ref'' into
        # reference_rows and reads x' from task_rows[1]; passing them back to reference() copies nothing
        self.reference_rows, self.task_rows, self._UD_rows = tuple(self._R), tuple(self._X), tuple(self._UD)
        self._R_head, self._R_tail = self._R[:2], self._R[1:]
        self._tmp_m = np.zeros(m)
        self._E2 = np.zeros(2 * n)  # [k_n e_n, −k_n q']
        self._BZ = np.zeros(2 * n)  # [J⁺v + k_n e_n, J'ᵀy − k_n q']
        self._BZ_halves = (self._BZ[:n], self._BZ[n:])
        self._E2_halves = (self._E2[:n], self._E2[n:])
        self._inner = np.zeros(n)
        self.w = 1.0
        self._w0, self._dw0, self._c0 = np.array(1.0), np.array(0.0), np.array(0.0)
        self._psi_dot = np.zeros(p)
        self._psi_dot2 = np.zeros(p)
        self._tmp_n = np.zeros(n)

    # α_q and k_n are kept as 0-d arrays too: a Python float operand costs a numpy call ~0.2 µs
    @property
    def alpha(self) -> float:
        """``α_q`` [1/s]."""
        return self._alpha

    @alpha.setter
    def alpha(self, value: float) -> None:
        self._alpha = float(value)
        self._alpha0 = np.array(self._alpha)

    @property
    def k_n(self) -> float:
        """``k_n`` [1/s] of the null-space posture term."""
        return self._k_n

    @k_n.setter
    def k_n(self, value: float) -> None:
        self._k_n = float(value)
        self._k_n0, self._minus_k_n0 = np.array(self._k_n), np.array(-self._k_n)

    def reset(
        self, q: np.ndarray, dq: np.ndarray, tau_meas: np.ndarray, psi0: np.ndarray, q_rest: np.ndarray | None = None
    ) -> None:
        """Set ``ψ^_q = psi0``, the posture ``q_rest`` (default ``q``), start the filters at rest."""
        self.psi[:] = psi0
        self.psi0[:] = psi0
        self.q_rest[:] = q if q_rest is None else q_rest
        self._count = 0
        if self.composite:
            self.filtered.reset(q, dq, tau_meas)

    def reference(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        x: np.ndarray,
        J: np.ndarray,
        dJ: np.ndarray,
        x_ref: np.ndarray,
        dx_ref: np.ndarray,
        ddx_ref: np.ndarray,
        w: float,
        dw: float,
        dx: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q'_r, q''_r)`` of (12) and its exact derivative (arrays owned by this object).

        Args:
            q, dq: ``q`` [rad], ``q'`` [rad/s]. x, J, dJ: task position, Jacobian and ``J'``.
            x_ref, dx_ref, ddx_ref: Reference and its derivatives (m,).
            w, dw: Weight ``w`` and ``w'`` [1/s].
            dx: ``x' = J q'`` if already computed (default: computed here).

        Implementation (same quantities as the module docstring, grouped so that each line is
        one numpy call): with ``e = k_n e_n``, ``v = u − J e``, ``y = A⁻¹ v``,
        ``b = Jᵀy + e`` (``= J⁺v + k_n e_n``, the bracket of ``q'_r``) and
        ``β = J'ᵀy − k_n q'``: ``q'_r = w b``, ``q''_r = w' b + w [J⁺ u'' + β]`` with
        ``u'' = x_ref'' − α_q (x' − x_ref') − J' b − J β``, which expands to the module
        docstring's ``q''_r`` (``(J⁺)'v = J'ᵀy − J⁺(J'Jᵀy + JJ'ᵀy)``, ``J⁺J q' = J⁺ x'``).
        ``P = A⁻¹[J | J']`` is formed once: ``[Jᵀy, J'ᵀy] = vᵀP`` and ``J⁺u'' = u''ᵀ P[:, :n]``
        (``J_pinv`` is a view of ``P[:, :n]ᵀ``). For ``w = 1, w' = 0`` the products by ``w, w'``
        are skipped (same values). The inputs may be the object's own buffers (``reference_rows``,
        ``task_rows``): then they are not copied.
        """
        # A = J Jᵀ + λ² I, factorized once (explicit inverse of an m×m matrix)
        A = J.dot(J.T, self._A)
        lam2, dlam2 = self.lam2, 0.0
        if self._adaptive and w != 0.0:
            lam2_s, dlam2 = singular_damping(J, dJ, self.singular_threshold, self.singular_damping, A)
            self.lam2_s = lam2_s
            lam2 += lam2_s
        A_inv = _inverse_spd_small(A, lam2, self._A_inv)
        self._J[...] = J
        self._dJ_left[...] = dJ
        self._dJ_right[...] = dJ
        P = A_inv.dot(self._J_dJ, self._P)  # A⁻¹ [J | J'], so J⁺ = P[:, :n]ᵀ
        R0, R1, R2 = self.reference_rows
        X0, X1 = self.task_rows
        if x_ref is not R0:
            R0[...] = x_ref
        if dx_ref is not R1:
            R1[...] = dx_ref
        if ddx_ref is not R2:
            R2[...] = ddx_ref
        if x is not X0:
            X0[...] = x
        if dx is None:
            J.dot(dq, X1)  # x' = J q'
        elif dx is not X1:
            X1[...] = dx
        # [u; u'] = [x_ref'; x_ref''] − α ([x; x'] − [x_ref; x_ref'])
        UD = _subtract(self._R_head, self._X, self._UD)
        UD *= self._alpha0
        UD += self._R_tail
        u, du = self._UD_rows
        BZ = self._BZ
        if self._k_n > 0.0 and self.n > self.m:
            kn_en, minus_kn_dq = self._E2_halves  # E2 = [k_n e_n, −k_n q']
            _subtract(self.q_rest, q, kn_en)
            kn_en *= self._k_n0
            _multiply(dq, self._minus_k_n0, minus_kn_dq)
            u -= J.dot(kn_en, self._tmp_m)  # v = u − J k_n e_n
            u.dot(P, BZ)  # [Jᵀy, J'ᵀy], y = A⁻¹v
            BZ += self._E2  # [b, β]
        else:
            u.dot(P, BZ)  # [b, β] = [Jᵀy, J'ᵀy]
        du -= self._dJ_J.dot(BZ, self._tmp_m)  # u'' = u' − J' b − J β
        if dlam2 != 0.0:  # (A⁻¹)' gains −(λ²)' A⁻² : u'' −= (λ²)' A⁻¹ v, v = u here
            du -= dlam2 * (A_inv @ u)
        inner = du.dot(self._P_J, self._inner)  # J⁺u''

        bracket, beta = self._BZ_halves
        inner += beta
        if w == 1.0 and dw == 0.0:  # robot in charge: q'_r = b, q''_r = J⁺u'' + β (same values)
            self.dq_r[...] = bracket
            self.ddq_r[...] = inner
        else:
            w0 = self._w0
            w0.fill(w)
            self._dw0.fill(dw)
            _multiply(bracket, w0, self.dq_r)
            _multiply(bracket, self._dw0, self.ddq_r)
            inner *= w0
            self.ddq_r += inner
        self.w = w
        return self.dq_r, self.ddq_r

    def desired_input(self, q: np.ndarray, dq: np.ndarray, w: float) -> np.ndarray:
        """``s_q`` (11) and ``θ_d`` (15) [rad] from the last :meth:`reference` (owned array)."""
        s_q = _subtract(dq, self.dq_r, self.s_q)
        # Y_g is a by-product worth keeping only if the next adapt() runs the filtered regressor
        keep = self.composite and self._count % self.every == 0
        self.Y = Y = self.regressors.slotine_li(q, dq, self.dq_r, self.ddq_r, keep)
        theta_d = Y.dot(self.psi, self.theta_d)
        tmp = _multiply(self.K_q, s_q, self._tmp_n)
        if w != 1.0:
            self._w0.fill(w)
            tmp *= self._w0
        theta_d -= tmp
        theta_d *= self.K_inv
        theta_d += q
        return theta_d

    def adapt(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau_meas: np.ndarray,
        c_s: float,
        c_p: float,
        enabled: bool = True,
        same_sample: bool = False,
        kinematics: object | None = None,
    ) -> None:
        """Update the filtered regressor with ``τ_meas = τ_e + K(θ − q)`` and step (16).

        Args:
            q, dq: Current sample. tau_meas: Measured link torque [N·m].
            c_s, c_p: Weights of the tracking and prediction-error terms.
            enabled: False freezes ``ψ^_q`` (the filters still run).
            same_sample: ``q`` is the sample of the last :meth:`desired_input`: its gravity
                regressor is reused by the filtered regressor (one Pinocchio call less).
            kinematics: Pinocchio ``Data`` with the joint kinematics of ``(q, q')`` computed
                (see :meth:`sea_hri.model.regressor.Regressors.momentum_and_rest`), or None.
        """
        composite_step = False
        if self.composite:
            composite_step = self._count % self.every == 0
            self._count += 1
            if composite_step:
                W, F_tau = self.filtered.update(
                    q, dq, tau_meas, self.regressors.last_gravity if same_sample else None, kinematics
                )
                self.W, self.F_tau = W, F_tau
                W.dot(self.psi, self.e_p)
                self.e_p -= F_tau
                if self.printed_e_p_sign:  # printed: measured minus predicted (destabilizing)
                    np.negative(self.e_p, out=self.e_p)
        if not enabled:
            return
        e_p = self.e_p
        if composite_step and self._normalised:
            # N e_p = γ_p (W L Wᵀ + ε I)⁻¹ e_p: the prediction error then decays at γ_p [1/s]
            WL = _multiply(self.W, self.L_q, self._WL)
            G = WL.dot(self.W.T, self._G)
            eps = 1e-2 * sum(self._G_diag.tolist()) / self.n + 1e-12  # trace: Python sum beats G.trace() at n ≤ ~10
            e_p = self._Ne_p
            if self.n <= 3:  # closed-form inverse of G + ε I (a LAPACK call costs ~10 µs here)
                _inverse_spd_small(G, eps, self._G_inv).dot(self.e_p, e_p)
            else:
                c0 = self._c0
                c0.fill(eps)
                self._G_diag += c0
                _, _, x, info = self._gesv(G, self.e_p)  # type: ignore[misc]  # set when n > 3
                if info != 0:
                    raise np.linalg.LinAlgError(f"W L Wᵀ + ε I is singular (LAPACK dgesv info = {info})")
                e_p[...] = x
            e_p *= self._gamma_p0
        psi_dot = self._psi_dot
        ell = self._uniform_L
        weighted = self._tmp_n
        if ell is not None and self.leakage == 0.0:
            # ψ^ += Yᵀ(−Δt L c_s s_q) + Wᵀ(−Δt L c_p every e_p)
            c0 = self._c0
            c0.fill(ell * c_s)
            _multiply(self.s_q, c0, weighted).dot(self.Y, psi_dot)
            if composite_step and c_p != 0.0:
                c0.fill(ell * c_p * self.every)
                psi_dot += _multiply(e_p, c0, weighted).dot(self.W, self._psi_dot2)
        else:
            self.s_q.dot(self.Y, psi_dot)  # Yᵀ s_q
            if c_s != 1.0:
                c0 = self._c0
                c0.fill(c_s)
                psi_dot *= c0
            if composite_step and c_p != 0.0:
                c0 = self._c0
                c0.fill(c_p * self.every)
                psi_dot += _multiply(e_p, c0, weighted).dot(self.W, self._psi_dot2)
            if self.leakage > 0.0:
                psi_dot += self.leakage * (self.psi - self.psi0)
            psi_dot *= self._minus_dt_L
        self.psi += psi_dot
        if self.project:
            self.project_friction()

    def project_friction(self) -> None:
        """The projection of ``ψ^_q`` on friction estimates ``≥ 0`` (in place)."""
        if self._psi_friction is not None:
            np.maximum(self._psi_friction, _ZERO, out=self._psi_friction)
        elif self.friction_columns.size:
            self.psi[self.friction_columns] = np.maximum(self.psi[self.friction_columns], 0.0)
