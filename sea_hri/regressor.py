"""Dynamic regressors of the link side: Slotine–Li ``Y_q`` (6) and the filtered ``W_q`` (7).

Parameter vector ``ψ_q`` (length ``p``), in this order:

1. ten inertial parameters per body, Pinocchio's order
   ``[m, mc_x, mc_y, mc_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`` (inertia about the joint
   frame origin), bodies in joint order;
2. ``n`` link-side viscous friction coefficients ``D_q`` [N·m·s/rad];
3. ``n`` rotor armatures [kg·m²], only if the model has nonzero ``model.armature``.

Identities (all exact, tested to 1e-9 against ``crba``, ``computeCoriolisMatrix`` and
``computeGeneralizedGravity``):

* (6) ``Y_q(q, q', v, a) ψ = M(q) a + C(q, q') v + D_q v + g(q)``. Pinocchio's
  ``computeJointTorqueRegressor(q, v, a)`` has the same ``v`` in both slots of ``C``; the
  bilinear term follows by polarization, ``C(q,a)b`` being symmetric in ``a, b``:
  ``Y_q = Y(q, 0, a) + ¼ [Y(q, q'+v, 0) − Y(q, q'−v, 0)]`` (gravity cancels in the difference).
* ``Y_p ψ = M(q) q'`` (generalized momentum) and
  ``Y_n ψ = −C(q, q')ᵀ q' + D_q q' + g(q)``, with ``C(q,q')ᵀ q' = ∂T/∂q`` (T the kinetic
  energy) computed exactly as ``Σ_i (∂v_i/∂q)ᵀ I_i v_i`` over the bodies' spatial velocities.
  Since ``M q'' + C q' = (M q')' − Cᵀ q'`` (``M' = C + Cᵀ``), the link dynamics read
  ``(Y_p ψ)' + Y_n ψ = τ_link``, with no acceleration anywhere.
* (7) with ``F = λ/(λ + p)``: ``F[τ_link] = W_q ψ``, ``W_q = λ Y_p − λ F[Y_p] + F[Y_n]``.
  :class:`FilteredRegressor` discretizes every filter with the bilinear (Tustin) rule, for which
  ``λ(1 − F) = F s`` holds exactly in discrete time, so the only error left is that of the
  trapezoidal derivative, O(Δt²).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .errors import ConfigError
from .robot import SEARobot


def true_parameters(robot: SEARobot) -> np.ndarray:
    """The parameter vector ``ψ_q`` of the robot's true model (see the module docstring)."""
    model = robot.model
    parts = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    parts.append(np.asarray(robot.sea.D_q, dtype=float))
    if np.any(model.armature != 0):
        parts.append(np.asarray(model.armature, dtype=float))
    return np.concatenate(parts)


def _momentum_regressor_pattern() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sparsity pattern of the regressor of the spatial momentum ``h = I v`` of one body.

    For ``v = (u, ω)`` (linear, angular) and parameters ``[m, mc, I_xx, I_xy, I_yy, I_xz, I_yz,
    I_zz]`` (inertia about the frame origin): ``h_lin = m u + ω × mc`` and
    ``h_ang = mc × u + I ω``. Entry ``(flat[k] // 10, flat[k] % 10)`` of the 6×10 regressor is
    ``sign[k] · v[src[k]]``.
    """
    flat, src, sign = [], [], []

    def put(row: int, col: int, s: float, i: int) -> None:
        flat.append(10 * row + col)
        src.append(i)
        sign.append(s)

    for axis in range(3):
        put(axis, 0, 1.0, axis)  # m u
    # ω × mc = [ω]× mc (rows 0-2) and mc × u = −[u]× mc (rows 3-5)
    for row, col, s, i in ((0, 2, -1.0, 2), (0, 3, 1.0, 1), (1, 1, 1.0, 2), (1, 3, -1.0, 0),
                           (2, 1, -1.0, 1), (2, 2, 1.0, 0)):
        put(row, col, s, 3 + i)
        put(3 + row, col, -s, i)
    # I ω with I = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]] in columns 4..9 = xx, xy, yy, xz, yz, zz
    for row, cols in ((3, (4, 5, 7)), (4, (5, 6, 8)), (5, (7, 8, 9))):
        for i, col in enumerate(cols):
            put(row, col, 1.0, 3 + i)
    return np.array(flat), np.array(src), np.array(sign)


_H_FLAT, _H_SRC, _H_SIGN = _momentum_regressor_pattern()


class Regressors:
    """Regressor matrices of one robot, linear in ``ψ_q`` (see the module docstring).

    Each method returns an ``(n, p)`` array that it owns and overwrites on the next call of the
    same method: copy it if you keep it. Inputs are joint coordinates ``q`` [rad] and joint
    vectors [rad/s], [rad/s²] of shape ``(n,)``, not validated (hot path).

    Attributes:
        n: Number of joints.
        p: Number of parameters.
        p_inertial: Number of inertial parameters (``10 × bodies``).
        has_armature: Whether armature columns are present.
    """

    def __init__(self, robot: SEARobot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        n = robot.n
        self.n = n
        self.p_inertial = 10 * (robot.model.njoints - 1)
        self.has_armature = bool(np.any(robot.model.armature != 0))
        self.p = self.p_inertial + n + (n if self.has_armature else 0)
        self._zero = np.zeros(n)
        self._buf_v = np.zeros(n)
        self._Y = np.zeros((n, self.p))
        self._G = np.zeros((n, self.p))
        self._YpYn = np.zeros((2, n, self.p))  # Y_p and Y_n stacked, so one filter step serves both
        self._Yp, self._Yn = self._YpYn[0], self._YpYn[1]
        self._diag = np.arange(n)
        self._continuous = robot.has_continuous_joints
        self._single = n == 1
        self._f0 = self.p_inertial  # first friction column
        self._a0 = self.p_inertial + n  # first armature column
        nb = robot.model.njoints - 1
        self._dv_dq = np.zeros((nb, 6, n))
        self._jac = np.zeros((nb, 6, n))
        self._vel = np.zeros((nb, 6))
        self._H = np.zeros((nb, 6, 10))
        self._H_flat = self._H.reshape(nb, 60)
        self._h_values = np.zeros((nb, len(_H_FLAT)))
        self._dv_dqT = self._dv_dq.transpose(0, 2, 1)
        self._blocks = np.zeros((nb, n, 10))
        self._Yn_bodies = self._Yn[:, : self.p_inertial].reshape(n, nb, 10)  # a view
        assert np.shares_memory(self._Yn_bodies, self._Yn)

    def _configuration(self, q: np.ndarray) -> np.ndarray:
        return self.robot.configuration(q) if self._continuous else q

    def _torque_regressor(self, qp: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return pin.computeJointTorqueRegressor(self.model, self.data, qp, v, a)

    def slotine_li(self, q: np.ndarray, dq: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``Y_q(q, q', v, a)`` of (6): ``Y_q ψ = M(q) a + C(q, q') v + D_q v + g(q)``.

        Args:
            q: Joint coordinates [rad]. dq: ``q'`` [rad/s]. v: e.g. ``q'_r`` [rad/s].
            a: e.g. ``q''_r`` [rad/s²].
        """
        qp = self._configuration(q)
        Y = self._Y
        pi = self.p_inertial
        Y[:, :pi] = self._torque_regressor(qp, self._zero, a)
        np.add(dq, v, out=self._buf_v)
        plus = self._torque_regressor(qp, self._buf_v, self._zero)
        np.subtract(dq, v, out=self._buf_v)
        plus -= self._torque_regressor(qp, self._buf_v, self._zero)
        plus *= 0.25
        Y[:, :pi] += plus
        Y[self._diag, self._f0 + self._diag] = v
        if self.has_armature:
            Y[self._diag, self._a0 + self._diag] = a
        return Y

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``Y_g(q)`` with ``Y_g ψ = g(q)`` (friction and armature columns zero)."""
        G = self._G
        G[:, : self.p_inertial] = self._torque_regressor(self._configuration(q), self._zero, self._zero)
        return G

    def momentum_and_rest(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Y_p, Y_n)``: ``Y_p ψ = M(q) q'`` and ``Y_n ψ = −C(q,q')ᵀ q' + D_q q' + g(q)``."""
        model, data = self.model, self.data
        qp = self._configuration(q)
        pi = self.p_inertial
        Yp, Yn = self._Yp, self._Yn
        g = self._torque_regressor(qp, self._zero, self._zero)
        Yp[:, :pi] = self._torque_regressor(qp, self._zero, dq)
        Yp[:, :pi] -= g
        if self.has_armature:
            Yp[self._diag, self._a0 + self._diag] = dq
        # ∂T/∂q = Σ_i (∂v_i/∂q)ᵀ I_i v_i, with I_i v_i linear in the body's ten parameters
        pin.computeForwardKinematicsDerivatives(model, data, qp, dq, self._zero)
        dv_dq, jac = self._dv_dq, self._jac
        for j in range(1, model.njoints):
            dv_dq_j, jac_j = pin.getJointVelocityDerivatives(model, data, j, pin.LOCAL)
            if self._single:  # Pinocchio returns (6,) arrays, not (6, 1), when nv = 1
                dv_dq_j, jac_j = dv_dq_j[:, None], jac_j[:, None]
            dv_dq[j - 1], jac[j - 1] = dv_dq_j, jac_j
        np.matmul(jac, dq, out=self._vel)  # body spatial velocities (linear, angular), LOCAL
        np.take(self._vel, _H_SRC, axis=1, out=self._h_values)
        self._h_values *= _H_SIGN
        self._H_flat[:, _H_FLAT] = self._h_values  # I_b v_b = H_b π_b
        np.matmul(self._dv_dqT, self._H, out=self._blocks)  # (∂v_b/∂q)ᵀ H_b, (bodies, n, 10)
        Yn[:, :pi] = g
        self._Yn_bodies -= self._blocks.transpose(1, 0, 2)
        Yn[self._diag, self._f0 + self._diag] = dq
        return Yp, Yn


class FilteredRegressor:
    """The filtered regressor ``W_q`` of (7) and the filtered measured torque, per control step.

    With ``F = λ/(λ + p)`` discretized by the bilinear rule at period ``dt``
    (``y_k = a y_{k−1} + b (u_k + u_{k−1})``, ``a = (1 − λΔt/2)/(1 + λΔt/2)``,
    ``b = (λΔt/2)/(1 + λΔt/2)``), :meth:`update` returns
    ``W_q = λ Y_p − λ F[Y_p] + F[Y_n]`` and ``F[τ_meas]`` such that
    ``W_q ψ_q ≈ F[τ_meas]`` where ``τ_meas = τ_e + K(θ − q)`` is the torque the SEAs and the
    human apply to the links (3). Filters start in steady state at :meth:`reset`.

    Args:
        regressors: The robot's :class:`Regressors`.
        lam: Filter bandwidth ``λ`` [rad/s], > 0.
        dt: Sample period [s], > 0.
    """

    def __init__(self, regressors: Regressors, lam: float, dt: float) -> None:
        if not (lam > 0 and np.isfinite(lam)):
            raise ConfigError(f"filter bandwidth lam = {lam!r} rad/s must be > 0")
        if not (dt > 0 and np.isfinite(dt)):
            raise ConfigError(f"sample period dt = {dt!r} s must be > 0")
        self.regressors = regressors
        self.lam = float(lam)
        self.dt = float(dt)
        half = 0.5 * lam * dt
        self._a = (1.0 - half) / (1.0 + half)
        self._b = half / (1.0 + half)
        n, p = regressors.n, regressors.p
        # Bilinear filter in the form  y_k = z_k + b u_k,  z_{k+1} = a y_k + b u_k  (no u_{k-1} kept)
        self._y = np.zeros((2, n, p))  # F[Y_p], F[Y_n]
        self._z = np.zeros((2, n, p))
        self._tmp = np.zeros((2, n, p))
        self._y_tau = np.zeros(n)
        self._z_tau = np.zeros(n)
        self._tmp_tau = np.zeros(n)
        self.W = np.zeros((n, p))

    @property
    def Ftau(self) -> np.ndarray:
        """``F[τ_meas]`` after the last update [N·m], shape ``(n,)``."""
        return self._y_tau

    def reset(self, q: np.ndarray, dq: np.ndarray, tau_meas: np.ndarray) -> None:
        """Start every filter in steady state at the given sample."""
        self.regressors.momentum_and_rest(q, dq)
        u = self.regressors._YpYn
        self._z[:] = u
        self._z *= 1.0 - self._b  # steady state: y = u  ⇒  z = (1 − b) u
        self._z_tau[:] = tau_meas
        self._z_tau *= 1.0 - self._b

    def _filter(self, u: np.ndarray, y: np.ndarray, z: np.ndarray, tmp: np.ndarray) -> None:
        np.multiply(u, self._b, out=tmp)
        np.add(z, tmp, out=y)
        np.multiply(y, self._a, out=z)
        z += tmp

    def update(self, q: np.ndarray, dq: np.ndarray, tau_meas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance one sample; return ``(W_q, F[τ_meas])`` (arrays owned by this object)."""
        Yp, _ = self.regressors.momentum_and_rest(q, dq)
        self._filter(self.regressors._YpYn, self._y, self._z, self._tmp)
        self._filter(tau_meas, self._y_tau, self._z_tau, self._tmp_tau)
        W = self.W
        np.subtract(Yp, self._y[0], out=W)
        W *= self.lam
        W += self._y[1]
        return W, self._y_tau


class BaseParameters:
    """Base (identifiable) parameters: the columns of ``Y_q`` that are linearly independent.

    Many of the ``p`` parameters never act on the dynamics (the inertia of a body about its own
    joint axis in a plane, the mass of the first link of an arm...) or act only in fixed
    combinations. With random samples of the Slotine–Li regressor stacked into ``Ȳ`` and a
    rank-revealing QR with column pivoting ``Ȳ P = Q [R₁ R₂]``, the ``r`` pivot columns are the
    base columns and ``ψ_b = ψ[base] + β ψ[rest]`` with ``β = R₁⁻¹ R₂``, so that
    ``Y_q ψ = Y_q[:, base] ψ_b`` for every state. Adapting ``ψ_b`` (``r`` values) instead of
    ``ψ`` costs less and leaves no direction that the data cannot excite.

    Args:
        regressors: The robot's :class:`Regressors`.
        samples: Number of random states stacked.
        seed: Seed of the random states.
        tol: Relative rank tolerance on ``|diag R|``.

    Attributes:
        base: Indices of the base columns, shape ``(r,)``.
        rest: Indices of the other columns, shape ``(p − r,)``.
        beta: ``β``, shape ``(r, p − r)``.
    """

    def __init__(self, regressors: Regressors, samples: int = 60, seed: int = 0, tol: float = 1e-8) -> None:
        from scipy.linalg import qr

        robot = regressors.robot
        rng = np.random.default_rng(seed)
        rows = []
        for _ in range(samples):
            q = robot.random_coordinates(rng)
            dq, v, a = rng.normal(size=(3, robot.n))
            rows.append(regressors.slotine_li(q, dq, v, a).copy())
        stacked = np.vstack(rows)
        _, R, perm = qr(stacked, mode="economic", pivoting=True)
        diag = np.abs(np.diag(R))
        r = int(np.sum(diag > tol * diag[0]))
        self.base = np.sort(perm[:r])
        order = np.argsort(perm[:r])  # R's first r columns in sorted base order
        self.rest = np.sort(perm[r:])
        R1 = R[:r, :r][:, order]
        R2 = R[:r, r:][:, np.argsort(perm[r:])]
        self.beta = np.linalg.solve(R1, R2)
        self.p = regressors.p
        self.r = r

    def reduce(self, psi: np.ndarray) -> np.ndarray:
        """Base parameters ``ψ_b = ψ[base] + β ψ[rest]`` of a full parameter vector."""
        return psi[self.base] + self.beta @ psi[self.rest]

    def columns(self, Y: np.ndarray) -> np.ndarray:
        """The base columns ``Y[:, base]`` of a regressor (a new array)."""
        return Y[:, self.base]
