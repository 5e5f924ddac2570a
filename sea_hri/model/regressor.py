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
  ``computeJointTorqueRegressor(q, v, a)`` (``Y(q, v, a)``) has the same ``v`` in both slots of
  ``C``; the bilinear term follows by polarization, ``C(q,a)b`` being symmetric in ``a, b``: with
  ``h = ½(q' + v)``, ``C(h)h − C(h − v)(h − v) = 2C(h)v − C(v)v = C(q')v``, so
  ``Y_q = Y(q, h, a) − Y(q, h − v, 0) + Y_g(q)`` (gravity cancels in the difference;
  ``Y_g = Y(q, 0, 0)`` is kept and reused for ``Y_n`` at the same ``q``).
* ``Y_p ψ = M(q) q'`` (generalized momentum) and
  ``Y_n ψ = −C(q, q')ᵀ q' + D_q q' + g(q)``, with ``C(q,q')ᵀ q' = ∂T/∂q`` (T the kinetic
  energy) computed exactly as ``Σ_i (∂v_i/∂q)ᵀ I_i v_i`` over the bodies' spatial velocities
  ``v_i = J_i q'`` (LOCAL), and ``M q' = Σ_i J_iᵀ I_i v_i`` from the same body terms.
  Since ``M q'' + C q' = (M q')' − Cᵀ q'`` (``M' = C + Cᵀ``), the link dynamics read
  ``(Y_p ψ)' + Y_n ψ = τ_link``, with no acceleration anywhere.
* (7) with ``F = λ/(λ + p)``: ``F[τ_link] = W_q ψ``, ``W_q = λ Y_p − λ F[Y_p] + F[Y_n]``.
  :class:`FilteredRegressor` discretizes every filter with the bilinear (Tustin) rule, for which
  ``λ(1 − F) = F s`` holds exactly in discrete time, so the only error left is that of the
  trapezoidal derivative, O(Δt²).
"""

from __future__ import annotations

from itertools import chain, starmap

import numpy as np
import pinocchio as pin
from numpy.lib.stride_tricks import as_strided

from ..core.errors import ConfigError
from .robot import SEARobot


def true_parameters(robot: SEARobot) -> np.ndarray:
    """The parameter vector ``ψ_q`` of the robot's true model (see the module docstring)."""
    model = robot.model
    parts = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    parts.append(np.asarray(robot.sea.D_q, dtype=float))
    if np.any(model.armature != 0):
        parts.append(np.asarray(model.armature, dtype=float))
    return np.concatenate(parts)


def parameter_scales(regressors: Regressors, psi0: np.ndarray, D_q_floor: float | np.ndarray = 0.0) -> np.ndarray:
    """Typical magnitude ``σ_j`` of every entry of ``ψ_q``, per parameter class, from a nominal ``psi0``.

    For body ``b`` with nominal mass ``m`` [kg] and length scale ``ℓ = max(‖mc‖/m, √(I_max/m))``
    [m] (centre-of-mass distance or radius of gyration): ``σ = m`` for the mass, ``m ℓ`` [kg·m]
    for the three first moments, ``m ℓ²`` [kg·m²] for the six inertia entries; ``max(D^_q, D_floor,
    0.1)`` [N·m·s/rad] for a link friction; for an armature, the inertia scale of its joint's body.
    A massless body takes the mean scales of the others. Adaptation gains multiplied by ``σ²``
    (``L_j = L σ_j²``) then move every parameter by the same fraction of its own size: one
    dimensionless ``L`` carries from a 1 kg arm to a 20 kg one (``sea_hri.control.robot_level``).

    Args:
        regressors: The robot's regressors (layout of ``ψ_q``).
        psi0: Nominal parameters (p,), e.g. the controller's initial estimate.
        D_q_floor: Lower bound of the link friction [N·m·s/rad] (scalar or (n,)).
    """
    n, nb = regressors.n, regressors.p_inertial // 10
    psi0 = np.asarray(psi0, dtype=float)
    body = np.abs(psi0[: 10 * nb].reshape(nb, 10))
    mass = body[:, 0]
    inertia = body[:, 4:]
    with np.errstate(divide="ignore", invalid="ignore"):
        ell = np.maximum(np.linalg.norm(body[:, 1:4], axis=1) / mass, np.sqrt(inertia.max(axis=1) / mass))
    ok = (mass > 0) & np.isfinite(ell) & (ell > 0)
    if not ok.any():
        mass, ell, ok = np.ones(nb), np.full(nb, 0.1), np.ones(nb, bool)
    mass = np.where(ok, mass, mass[ok].mean())
    ell = np.where(ok, ell, ell[ok].mean())
    scales = np.empty(regressors.p)
    per_body = scales[: 10 * nb].reshape(nb, 10)
    per_body[:, 0] = mass
    per_body[:, 1:4] = (mass * ell)[:, None]
    per_body[:, 4:] = (mass * ell * ell)[:, None]
    f0 = 10 * nb
    floor = np.broadcast_to(np.asarray(D_q_floor, dtype=float), (n,))
    scales[f0 : f0 + n] = np.maximum(np.maximum(np.abs(psi0[f0 : f0 + n]), floor), 0.1)
    if regressors.has_armature:
        joint_body = np.minimum(np.arange(n), nb - 1)
        scales[f0 + n :] = (mass * ell * ell)[joint_body]
    return scales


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
    for row, col, s, i in (
        (0, 2, -1.0, 2),
        (0, 3, 1.0, 1),
        (1, 1, 1.0, 2),
        (1, 3, -1.0, 0),
        (2, 1, -1.0, 1),
        (2, 2, 1.0, 0),
    ):
        put(row, col, s, 3 + i)
        put(3 + row, col, -s, i)
    # I ω with I = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]] in columns 4..9 = xx, xy, yy, xz, yz, zz
    for row, cols in ((3, (4, 5, 7)), (4, (5, 6, 8)), (5, (7, 8, 9))):
        for i, col in enumerate(cols):
            put(row, col, 1.0, 3 + i)
    return np.array(flat), np.array(src), np.array(sign)


_H_FLAT, _H_SRC, _H_SIGN = _momentum_regressor_pattern()
#: ``H_b.flat = v_b @ _H_MAP``: the pattern as a (6, 60) matrix, so one product builds every ``H_b``
_H_MAP = np.zeros((6, 60))
_H_MAP[_H_SRC, _H_FLAT] = _H_SIGN
_chain = chain.from_iterable
_HALF = np.array(0.5)  # a 0-d array operand is cheaper than a Python float in a numpy call
_TWO = np.array(2.0)
_INV_2_SQRT2 = np.array(0.5 / np.sqrt(2.0))


class _StackedViews:
    """Views of a stacked ``[Y_p, Y_n]`` buffer (2, n, ≥p) that :class:`Regressors` writes into."""

    def __init__(self, reg: Regressors, stack: np.ndarray) -> None:
        n, pi, nb = reg.n, reg.p_inertial, reg._nb
        self.Yp, self.Yn = stack[0, :, : reg.p], stack[1, :, : reg.p]
        inertial = stack[:, :, :pi]
        bodies = inertial.reshape(2, n, nb, 10)  # ten columns per body
        assert np.shares_memory(bodies, stack)
        # (bodies, 2, n, 10): [b, 0] is the Y_n block of body b, [b, 1] its Y_p block (both views)
        self.bodies = bodies[::-1].transpose(2, 0, 1, 3)
        self.Yn_inertial = stack[1, :, :pi]
        self.Yn_friction = _diagonal(stack[1], reg._f0, n)
        self.Yp_armature = _diagonal(stack[0], reg._a0, n) if reg.has_armature else None


def _diagonal(Y: np.ndarray, col: int, n: int) -> np.ndarray:
    """Writable view of the entries ``Y[i, col + i]``, ``i < n``, of a (possibly strided) 2-D array."""
    return as_strided(Y[:, col:], shape=(n,), strides=(Y.strides[0] + Y.strides[1],))


class Regressors:
    """Regressor matrices of one robot, linear in ``ψ_q`` (see the module docstring).

    Each method returns an ``(n, p)`` array that it owns and overwrites on the next call of the
    same method: copy it if you keep it. Inputs are joint coordinates ``q`` [rad] and joint
    vectors [rad/s], [rad/s²] of shape ``(n,)``, not validated (hot path).

    Pinocchio calls: :meth:`slotine_li` three ``computeJointTorqueRegressor``;
    :meth:`momentum_and_rest` one ``computeForwardKinematicsDerivatives`` and one
    ``getJointVelocityDerivatives`` per joint, plus one regressor call (``Y_g``) unless the gravity
    regressor at the same ``q`` is passed in (:attr:`last_gravity` after :meth:`slotine_li`).

    Attributes:
        n: Number of joints.
        p: Number of parameters.
        p_inertial: Number of inertial parameters (``10 × bodies``).
        has_armature: Whether armature columns are present.
        last_gravity: Inertial columns ``(n, p_inertial)`` of ``Y_g(q)`` at the ``q`` of the last
            :meth:`slotine_li` call (a by-product of it; ``None`` before the first call).
    """

    def __init__(self, robot: SEARobot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        n = robot.n
        self.n = n
        nb = robot.model.njoints - 1
        self._nb = nb
        self.p_inertial = 10 * nb
        self.has_armature = bool(np.any(robot.model.armature != 0))
        self.p = self.p_inertial + n + (n if self.has_armature else 0)
        self._continuous = robot.has_continuous_joints
        self._single = n == 1
        self._f0 = self.p_inertial  # first friction column
        self._a0 = self.p_inertial + n  # first armature column
        pi = self.p_inertial
        self._zero = np.zeros(n)
        self._half = np.zeros(n)
        self._half_minus = np.zeros(n)
        self._a_half = np.zeros(n)
        self._Y = np.zeros((n, self.p))
        # Pinocchio returns (p_inertial,) instead of (1, p_inertial) when nv = 1
        self._Y_inertial = self._Y[0, :pi] if self._single else self._Y[:, :pi]
        self._Y_friction = _diagonal(self._Y, self._f0, n)
        self._Y_armature = _diagonal(self._Y, self._a0, n) if self.has_armature else None
        self._G = np.zeros((n, self.p))
        self.last_gravity: np.ndarray | None = None
        self._YpYn = np.zeros((2, n, self.p))  # Y_p and Y_n stacked, so one filter step serves both
        self._Yp, self._Yn = self._YpYn[0], self._YpYn[1]
        self._views = _StackedViews(self, self._YpYn)
        # per body b: ∂v_b/∂q and J_b (LOCAL), as getJointVelocityDerivatives returns them
        self._dvJ = np.zeros((nb, 2, 6, n))
        self._dvJ_rows = self._dvJ.reshape(-1) if self._single else self._dvJ.reshape(nb * 12, n)
        self._dvJ_T = self._dvJ.transpose(0, 1, 3, 2)
        # [∂v_b/∂q; J_b] q' for every body in one matrix-vector product (a dot, cheaper than a batched
        # matmul over the J_b alone); the body velocities v_b = J_b q' are its J rows (a view)
        self._dvJ_2d = self._dvJ.reshape(nb * 12, n)
        self._v_all = np.zeros(nb * 12)
        self._vel = self._v_all.reshape(nb, 2, 6)[:, 1]
        self._H = np.zeros((nb, 6, 10))
        self._H_flat = self._H.reshape(nb, 60)
        self._H_b = self._H[:, None]
        self._joints = tuple(range(1, robot.model.njoints))
        self._vd_args = self._velocity_derivative_args(self.data)
        self._vd_args_other: tuple = ()

    def _velocity_derivative_args(self, data: pin.Data) -> tuple:
        """Arguments of the ``getJointVelocityDerivatives`` calls, one tuple per joint."""
        return tuple((self.model, data, j, pin.LOCAL) for j in self._joints)

    def _configuration(self, q: np.ndarray) -> np.ndarray:
        return self.robot.configuration(q) if self._continuous else q

    def slotine_li(
        self, q: np.ndarray, dq: np.ndarray, v: np.ndarray, a: np.ndarray, keep_gravity: bool = True
    ) -> np.ndarray:
        """``Y_q(q, q', v, a)`` of (6): ``Y_q ψ = M(q) a + C(q, q') v + D_q v + g(q)``.

        With ``h = ½(q' + v)``: ``Y_q = Y(q, h, a) − Y(q, h − v, 0) + Y_g(q)`` (polarization,
        see the module docstring); ``Y_g`` is kept in :attr:`last_gravity`. With
        ``keep_gravity=False`` two regressor calls instead of three:
        ``Y_q = 2 Y(q, (q'+v)/(2√2), a/2) − Y(q, (q'−v)/2, 0)`` (the ``C`` terms are
        ``¼[C(q'+v)(q'+v) − C(q'−v)(q'−v)] = C(q')v``, ``g`` counts ``2 − 1 = 1`` time), and
        :attr:`last_gravity` is ``None``.

        Args:
            q: Joint coordinates [rad]. dq: ``q'`` [rad/s]. v: e.g. ``q'_r`` [rad/s].
            a: e.g. ``q''_r`` [rad/s²].
            keep_gravity: Compute ``Y_g(q)`` on the way (for :meth:`momentum_and_rest`).
        """
        qp = self.robot.configuration(q) if self._continuous else q
        model, data, zero = self.model, self.data, self._zero
        regressor = pin.computeJointTorqueRegressor  # returns a new array on each call
        if not keep_gravity:
            self.last_gravity = None
            w1 = np.add(dq, v, self._half)
            w1 *= _INV_2_SQRT2
            w2 = np.subtract(dq, v, self._half_minus)
            w2 *= _HALF
            Y_plus = regressor(model, data, qp, w1, np.multiply(a, _HALF, self._a_half))
            Y_plus *= _TWO
            Y_plus -= regressor(model, data, qp, w2, zero)
            self._Y_inertial[...] = Y_plus
            self._Y_friction[...] = v
            if self._Y_armature is not None:
                self._Y_armature[...] = a
            return self._Y
        g = regressor(model, data, qp, zero, zero)
        self.last_gravity = g
        h = np.add(dq, v, self._half)
        h *= _HALF
        Y_plus = regressor(model, data, qp, h, a)  # M a + C(h) h + g
        Y_plus -= regressor(model, data, qp, np.subtract(h, v, self._half_minus), zero)
        Y_plus += g  # on contiguous arrays, then one copy into the (strided) inertial columns
        self._Y_inertial[...] = Y_plus
        self._Y_friction[...] = v
        if self._Y_armature is not None:
            self._Y_armature[...] = a
        return self._Y

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``Y_g(q)`` with ``Y_g ψ = g(q)`` (friction and armature columns zero)."""
        G = self._G
        G[:, : self.p_inertial] = pin.computeJointTorqueRegressor(
            self.model, self.data, self._configuration(q), self._zero, self._zero
        )
        return G

    def momentum_and_rest(
        self, q: np.ndarray, dq: np.ndarray, gravity: np.ndarray | None = None, kinematics: pin.Data | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(Y_p, Y_n)``: ``Y_p ψ = M(q) q'`` and ``Y_n ψ = −C(q,q')ᵀ q' + D_q q' + g(q)``.

        Args:
            q: Joint coordinates [rad]. dq: ``q'`` [rad/s].
            gravity: Optional inertial columns of ``Y_g(q)`` at this very ``q`` (e.g.
                :attr:`last_gravity` after ``slotine_li(q, …)``), to save one regressor call.
            kinematics: Optional Pinocchio ``Data`` of the same model in which
                ``computeJointJacobiansTimeVariation`` (or ``computeForwardKinematicsDerivatives``)
                was just run at this very ``(q, q')`` (e.g. ``TaskKinematics.data`` after
                ``update(q, q')``): the joint velocity derivatives are read from it, saving
                ``computeForwardKinematicsDerivatives``.
        """
        self._momentum_and_rest_into(self._views, q, dq, gravity, kinematics)
        return self._Yp, self._Yn

    def _momentum_and_rest_into(
        self,
        views: _StackedViews,
        q: np.ndarray,
        dq: np.ndarray,
        gravity: np.ndarray | None,
        kinematics: pin.Data | None = None,
    ) -> None:
        """Write ``Y_p, Y_n`` into the stacked buffer of ``views`` (columns of ``Y_p``'s
        friction block and of ``Y_n``'s armature block are left as they are: zero)."""
        model, data = self.model, self.data
        if gravity is None or kinematics is None:
            qp = self.robot.configuration(q) if self._continuous else q
            if gravity is None:
                gravity = pin.computeJointTorqueRegressor(model, data, qp, self._zero, self._zero)
        if kinematics is None:
            pin.computeForwardKinematicsDerivatives(model, data, qp, dq, self._zero)
            args = self._vd_args
        else:
            args = self._vd_args_other
            if not args or args[0][1] is not kinematics:
                args = self._vd_args_other = self._velocity_derivative_args(kinematics)
        np.concatenate(list(_chain(starmap(pin.getJointVelocityDerivatives, args))), out=self._dvJ_rows)
        self._dvJ_2d.dot(dq, self._v_all)  # body spatial velocities (linear, angular), LOCAL, in _vel
        self._vel.dot(_H_MAP, self._H_flat)  # I_b v_b = H_b π_b (a 2-D product: dot, cheaper than matmul)
        # per body: (∂v_b/∂q)ᵀ H_b into Y_n's block (∂T/∂q = Σ_b (∂v_b/∂q)ᵀ I_b v_b) and J_bᵀ H_b
        # into Y_p's block (M q' = Σ_b J_bᵀ I_b v_b), in one batched product
        np.matmul(self._dvJ_T, self._H_b, views.bodies)
        np.subtract(gravity, views.Yn_inertial, views.Yn_inertial)
        views.Yn_friction[...] = dq
        if views.Yp_armature is not None:
            views.Yp_armature[...] = dq


class FilteredRegressor:
    """The filtered regressor ``W_q`` of (7) and the filtered measured torque, per control step.

    With ``F = λ/(λ + p)`` discretized by the bilinear rule at period ``dt``
    (``y_k = a y_{k−1} + b (u_k + u_{k−1})``, ``a = (1 − λΔt/2)/(1 + λΔt/2)``,
    ``b = (λΔt/2)/(1 + λΔt/2)``), :meth:`update` returns
    ``W_q = λ Y_p − λ F[Y_p] + F[Y_n]`` and ``F[τ_meas]`` such that
    ``W_q ψ_q ≈ F[τ_meas]`` where ``τ_meas = τ_e + K(θ − q)`` is the torque the SEAs and the
    human apply to the links (3). Filters start in steady state at :meth:`reset`.

    Implementation: in the state form ``y_k = z_k + b u_k``, ``z_{k+1} = a z_k + (1 + a) b u_k``,
    with ``z_p, z_n`` the states of ``F[Y_p]``, ``F[Y_n]``:
    ``W_q = λ(1 − b) Y_p + b Y_n − λ z_p + z_n``. ``τ_meas`` rides in a spare column of ``Y_n``
    (its ``Y_p`` column stays 0), so one matrix product ``[W | F[τ]; z_p'; z_n'] =
    M_3×4 [z_p; z_n; Y_p; Y_n | τ]`` does all the filtering of a step.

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
        a = (1.0 - half) / (1.0 + half)
        b = half / (1.0 + half)
        self._a, self._b = a, b
        n, p = regressors.n, regressors.p
        self._p = p
        # rows [W | F[τ], z_p, z_n, Y_p, Y_n | τ], one spare column; two buffers used in turn
        self._bufs = (np.zeros((5, n, p + 1)), np.zeros((5, n, p + 1)))
        self._views = tuple(_StackedViews(regressors, buf[3:5]) for buf in self._bufs)
        self._inputs = tuple(buf[1:5].reshape(4, n * (p + 1)) for buf in self._bufs)
        self._outputs = tuple(buf[0:3].reshape(3, n * (p + 1)) for buf in self._bufs)
        self._tau_in = tuple(buf[4, :, p] for buf in self._bufs)
        self._W_out = tuple(buf[0, :, :p] for buf in self._bufs)
        self._Ftau_out = tuple(buf[0, :, p] for buf in self._bufs)
        lam = self.lam
        self._M = np.array(
            [
                [-lam, 1.0, lam * (1.0 - b), b],  # W = λ(1−b)Y_p + bY_n − λz_p + z_n
                [a, 0.0, (1.0 + a) * b, 0.0],  # z_p' = a z_p + (1+a) b Y_p
                [0.0, a, 0.0, (1.0 + a) * b],
            ]
        )  # z_n' = a z_n + (1+a) b Y_n
        self._k = 0  # the buffer holding the current inputs
        self._last = self._views[0]  # views of the inputs of the last reset/update
        self.W = self._bufs[1][0, :, :p]  # zero until the first update
        self._y_tau = self._bufs[1][0, :, p]

    @property
    def inputs(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Y_p, Y_n)`` of the last :meth:`reset` or :meth:`update` sample, (n, p) views (read only)."""
        return self._last.Yp, self._last.Yn

    @property
    def Ftau(self) -> np.ndarray:
        """``F[τ_meas]`` after the last update [N·m], shape ``(n,)``."""
        return self._y_tau

    def reset(self, q: np.ndarray, dq: np.ndarray, tau_meas: np.ndarray, gravity: np.ndarray | None = None) -> None:
        """Start every filter in steady state at the given sample (``gravity``: see
        :meth:`Regressors.momentum_and_rest`)."""
        buf = self._bufs[self._k]
        self._last = self._views[self._k]
        self.regressors._momentum_and_rest_into(self._last, q, dq, gravity)
        buf[4, :, self._p] = tau_meas
        # steady state: y = u  ⇒  z = (1 − b) u
        np.multiply(buf[3:5], 1.0 - self._b, out=buf[1:3])

    def update(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        tau_meas: np.ndarray,
        gravity: np.ndarray | None = None,
        kinematics: pin.Data | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance one sample; return ``(W_q, F[τ_meas])`` (arrays owned by this object,
        overwritten by the next update but one). ``gravity``, ``kinematics``: see
        :meth:`Regressors.momentum_and_rest`."""
        k = self._k
        self._last = self._views[k]
        self.regressors._momentum_and_rest_into(self._last, q, dq, gravity, kinematics)
        self._tau_in[k][...] = tau_meas
        self._M.dot(self._inputs[k], self._outputs[1 - k])
        k = 1 - k
        self._k = k
        self.W, self._y_tau = W, Ftau = self._W_out[k], self._Ftau_out[k]
        return W, Ftau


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
        from scipy.linalg import qr  # lazy: scipy.linalg costs ~0.3 s of start-up, only base parameters need it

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
