"""Fixed-step integrators of the elastic-joint dynamics (3)-(4), compiled to linear maps.

The state of a robot with series elastic actuators is ``y = (q, q', θ, θ')`` (``4n``),

* (3) link side:  ``q'' = a(q, q', τ_link)`` with ``τ_link = τ_e − D_q q' − K (q − θ)``
  and ``a = M(q)⁻¹ (τ_link − C(q, q') q' − g(q))`` (Pinocchio's ABA),
* (4) rotor side: ``θ'' = B⁻¹ (τ − D_θ θ' − K (θ − q))`` (closed form),

with the motor torque ``τ`` held over the step (zero-order hold). Everything in an
explicit Runge-Kutta step except the link accelerations ``a`` is *linear* in ``y``,
``τ``, a joint-space interaction torque ``τ_e`` and the stage accelerations already
computed. So, with the work vector

``Z = [q, q', θ, θ', τ, τ_e, a_1, …, a_s]``  (``6n + s·n``),

stage ``i`` needs only ``W_i = P_i Z = [q_i, q'_i, τ_link,i]`` (one matrix-vector
product), then one ABA call ``a_i = a(q_i, q'_i, τ_link,i)`` written into ``Z``,
and the step ends with ``y ← P_final Z``. :func:`compile_step` builds the matrices
``P_i`` and ``P_final`` once (for the SEA parameters and step ``h``) from a
Butcher tableau, so a step costs ``s + 1`` small ``numpy.dot`` calls, ``s`` ABA calls
and ``s + 1`` copies, whatever ``n``. A task-space force enters as ``τ_e = Jᵀ(q_i) f_e``
added to ``τ_link,i`` per stage by the caller (see :mod:`sea_hri.sim.plant`).

Methods (``h`` the step [s]; their measured errors on robots are in :mod:`sea_hri.sim.plant`,
from ``benchmarks/bench_plant.py``; their orders are checked in ``tests/test_integrators.py``
against the exact solution of a linear elastic joint):

* ``"rk4"``: classical Runge-Kutta, order 4, 4 ABA calls per step.
* ``"heun"``: Heun's method (explicit trapezoid, RK2), order 2, 2 ABA calls per step.
* ``"symplectic_euler"``: semi-implicit Euler, ``v⁺ = v + h v'(y)``, ``p⁺ = p + h v⁺``
  (``p = (q, θ)``, ``v = (q', θ')``), order 1, 1 ABA call per step; symplectic for the
  undamped system, so its energy error stays bounded instead of drifting.

Example::

    import numpy as np
    from sea_hri.sim.integrators import compile_step, substep
    # one joint: K = 50 N·m/rad, B = 0.2 kg·m², no friction, a link of inertia 0.5 kg·m²
    maps = compile_step("rk4", 1e-3, K=np.array([50.0]), B=np.array([0.2]),
                        D_theta=np.zeros(1), D_q=np.zeros(1))
    Z = maps.new_work_vector()
    Z[maps.layout.q] = 0.1                       # q = 0.1 rad, everything else 0
    for _ in range(1000):                        # 1 s
        substep(maps, Z, lambda i, q, v, tau_link: tau_link / 0.5)
    print(Z[maps.layout.state])                  # q, q', θ, θ' at t = 1 s
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..core.errors import ConfigError

__all__ = [
    "ButcherTableau",
    "HEUN",
    "Layout",
    "METHODS",
    "RK4",
    "StepMaps",
    "compile_step",
    "largest_stable_step",
    "linear_step_matrix",
    "substep",
]


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge-Kutta method ``y⁺ = y + h Σ b_j k_j``, ``k_i = f(y + h Σ_{j<i} a_ij k_j)``.

    Attributes:
        name: Method name.
        a: Strictly lower-triangular coefficients, row ``i`` holds ``a_ij`` for ``j < i``.
        b: Weights ``b_j``.
        order: Order of accuracy of the method.
    """

    name: str
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    order: int

    @property
    def stages(self) -> int:
        """Number of stages ``s`` (= ABA calls per step)."""
        return len(self.b)


RK4 = ButcherTableau(
    "rk4",
    a=((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
    b=(1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0),
    order=4,
)
HEUN = ButcherTableau("heun", a=((), (1.0,)), b=(0.5, 0.5), order=2)

#: Known integrator names -> (number of ABA calls per step, order of accuracy).
METHODS: dict[str, tuple[int, int]] = {
    "rk4": (RK4.stages, RK4.order),
    "heun": (HEUN.stages, HEUN.order),
    "symplectic_euler": (1, 1),
}
_TABLEAUS = {"rk4": RK4, "heun": HEUN}


@dataclass(frozen=True)
class Layout:
    """Index slices of the work vector ``Z = [q, q', θ, θ', τ, τ_e, a_1, …, a_s]``."""

    n: int
    stages: int

    @property
    def size(self) -> int:
        """Length of ``Z``: ``6n + s·n``."""
        return (6 + self.stages) * self.n

    def _block(self, k: int) -> slice:
        return slice(k * self.n, (k + 1) * self.n)

    @property
    def q(self) -> slice:
        """Link angles ``q`` [rad]."""
        return self._block(0)

    @property
    def dq(self) -> slice:
        """Link velocities ``q'`` [rad/s]."""
        return self._block(1)

    @property
    def theta(self) -> slice:
        """Motor angles ``θ`` [rad]."""
        return self._block(2)

    @property
    def dtheta(self) -> slice:
        """Motor velocities ``θ'`` [rad/s]."""
        return self._block(3)

    @property
    def state(self) -> slice:
        """The whole state ``y = (q, q', θ, θ')``."""
        return slice(0, 4 * self.n)

    @property
    def tau(self) -> slice:
        """Motor torque ``τ`` [N·m], held over the step."""
        return self._block(4)

    @property
    def tau_e(self) -> slice:
        """Joint-space interaction torque ``τ_e`` [N·m] held over the step (for a joint task)."""
        return self._block(5)

    def accel(self, i: int) -> slice:
        """Link accelerations ``a_i`` [rad/s²] of stage ``i``."""
        return self._block(6 + i)


@dataclass(frozen=True)
class StepMaps:
    """The linear maps of one integration step of eqs (3)-(4) (see the module docstring).

    Attributes:
        method: Integrator name.
        h: Step [s].
        layout: Index slices of ``Z``.
        stage: Per stage, ``P_i`` of shape ``(3n, Z.size)``: ``P_i Z = [q_i, q'_i, τ_link,i]``.
        final: ``P_final`` of shape ``(4n, Z.size)``: ``P_final Z = y⁺``.
    """

    method: str
    h: float
    layout: Layout
    stage: tuple[np.ndarray, ...]
    final: np.ndarray

    def new_work_vector(self) -> np.ndarray:
        """A zeroed work vector ``Z`` (zeros matter: unused slots are multiplied by 0)."""
        return np.zeros(self.layout.size)


def compile_step(method: str, h: float, K: np.ndarray, B: np.ndarray, D_theta: np.ndarray, D_q: np.ndarray) -> StepMaps:
    """Build the linear maps of one step of ``method`` with step ``h`` [s] for eqs (3)-(4).

    Args:
        method: ``"rk4"``, ``"heun"`` or ``"symplectic_euler"``.
        h: Integration step [s], > 0.
        K: Spring stiffness [N·m/rad], ``(n,)``.
        B: Rotor inertia [kg·m²], ``(n,)``.
        D_theta: Rotor viscous friction [N·m·s/rad], ``(n,)``.
        D_q: Link viscous friction [N·m·s/rad], ``(n,)``.

    Raises:
        ConfigError: unknown method or a non-positive step.
    """
    if method not in METHODS:
        raise ConfigError(f"integrator {method!r} is unknown; known: {sorted(METHODS)}")
    if not (np.isfinite(h) and h > 0):
        raise ConfigError(f"integration step dt_s must be finite and > 0, got {h!r}")
    K, B, D_theta, D_q = (np.asarray(x, dtype=float).reshape(-1) for x in (K, B, D_theta, D_q))
    n = K.size
    stages = METHODS[method][0]
    L = Layout(n, stages)
    size = L.size
    Q, V, TH, DTH = L.q, L.dq, L.theta, L.dtheta

    def select(block: slice) -> np.ndarray:
        E = np.zeros((n, size))
        E[:, block] = np.eye(n)
        return E

    Y0 = np.zeros((4 * n, size))
    Y0[:, L.state] = np.eye(4 * n)
    E_tau, E_e = select(L.tau), select(L.tau_e)
    Kc, Bc, Dthc, Dqc = K[:, None], B[:, None], D_theta[:, None], D_q[:, None]

    def derivative(Y: np.ndarray, i: int) -> np.ndarray:
        """Map of ``y' = (q', a_i, θ', B⁻¹(τ − D_θ θ' − K(θ − q)))`` at the stage state ``Y Z``."""
        k = np.zeros_like(Y)
        k[Q] = Y[V]
        k[V] = select(L.accel(i))
        k[TH] = Y[DTH]
        k[DTH] = (E_tau - Dthc * Y[DTH] - Kc * (Y[TH] - Y[Q])) / Bc
        return k

    def stage_map(Y: np.ndarray) -> np.ndarray:
        """``[q, q', τ_link = τ_e − D_q q' − K (q − θ)]`` at the stage state ``Y Z``."""
        tau_link = E_e - Dqc * Y[V] - Kc * (Y[Q] - Y[TH])
        return np.vstack([Y[Q], Y[V], tau_link])

    if method == "symplectic_euler":
        k1 = derivative(Y0, 0)
        final = Y0.copy()
        final[V] = Y0[V] + h * k1[V]
        final[DTH] = Y0[DTH] + h * k1[DTH]
        final[Q] = Y0[Q] + h * final[V]
        final[TH] = Y0[TH] + h * final[DTH]
        stage: tuple[np.ndarray, ...] = (stage_map(Y0),)
    else:
        tab = _TABLEAUS[method]
        ks: list[np.ndarray] = []
        maps = []
        for i in range(tab.stages):
            Yi = Y0.copy()
            for j, aij in enumerate(tab.a[i]):
                if aij:
                    Yi += h * aij * ks[j]
            maps.append(stage_map(Yi))
            ks.append(derivative(Yi, i))
        final = Y0.copy()
        for bj, kj in zip(tab.b, ks):
            final += h * bj * kj
        stage = tuple(maps)
    for P in (*stage, final):
        P.setflags(write=False)
    return StepMaps(method, float(h), L, tuple(np.ascontiguousarray(P) for P in stage), np.ascontiguousarray(final))


LinkAcceleration = Callable[[int, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def substep(maps: StepMaps, Z: np.ndarray, accel: LinkAcceleration) -> None:
    """Advance ``Z``'s state by one step ``maps.h`` in place (reference implementation).

    Args:
        maps: From :func:`compile_step`.
        Z: Work vector (``maps.layout.size``,) holding the state, ``τ`` and ``τ_e``.
        accel: ``accel(i, q_i, q'_i, τ_link,i) -> a_i`` [rad/s²], the link accelerations of
            eq. (3) at stage ``i`` (e.g. ``pin.aba``; it may add ``Jᵀ f_e`` to ``τ_link``).

    :class:`sea_hri.sim.plant.ElasticJointPlant` runs the same arithmetic inlined, with
    preallocated buffers; this function is the readable version, used by the tests.
    """
    L = maps.layout
    n = L.n
    for i, P in enumerate(maps.stage):
        w = P @ Z
        Z[L.accel(i)] = accel(i, w[:n], w[n : 2 * n], w[2 * n :])
    Z[L.state] = maps.final @ Z


def linear_step_matrix(method: str, h: float, A: np.ndarray) -> np.ndarray:
    """The one-step map ``y⁺ = Φ y`` of ``method`` with step ``h`` [s] on the linear system ``y' = A y``.

    ``y = (p, v)`` with ``p`` the first half of ``y`` (positions) and ``v`` the second (their
    velocities), as the symplectic Euler split needs; the Runge-Kutta methods do not use the split.
    For an explicit Runge-Kutta method ``Φ = R(hA)`` with ``R`` its stability polynomial.
    """
    if method not in METHODS:
        raise ConfigError(f"integrator {method!r} is unknown; known: {sorted(METHODS)}")
    size = A.shape[0]
    eye = np.eye(size)
    if method == "symplectic_euler":
        half = size // 2
        P, V = slice(0, half), slice(half, size)
        Phi_v = eye[V] + h * A[V]  # v⁺ = v + h (A_vp p + A_vv v)
        Phi_p = eye[P] + h * Phi_v  # p⁺ = p + h v⁺
        return np.vstack([Phi_p, Phi_v])
    tab = _TABLEAUS[method]
    ks: list[np.ndarray] = []
    for i in range(tab.stages):
        Yi = eye.copy()
        for j, aij in enumerate(tab.a[i]):
            if aij:
                Yi = Yi + h * aij * ks[j]
        ks.append(A @ Yi)
    Phi = eye.copy()
    for bj, kj in zip(tab.b, ks):
        Phi = Phi + h * bj * kj
    return Phi


def largest_stable_step(method: str, A: np.ndarray, upper_s: float, tol: float = 1e-9) -> float:
    """The largest ``h ≤ upper_s`` [s] (to 0.1 %) whose step map on ``y' = A y`` has spectral radius ≤ ``1 + tol``.

    Assumes (true for the methods here on a damped mechanical system) that the steps below a
    stable one are stable.
    """

    def stable(h: float) -> bool:
        return bool(np.max(np.abs(np.linalg.eigvals(linear_step_matrix(method, h, A)))) <= 1.0 + tol)

    if stable(upper_s):
        return float(upper_s)
    lo, hi = 0.0, float(upper_s)
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo
