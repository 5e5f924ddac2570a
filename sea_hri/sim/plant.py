"""Simulated robot with series elastic actuators: the elastic-joint plant of eqs (3)-(4).

The true dynamics of Li et al. (T-RO 2017), per joint vector of ``n`` joints (SI units):

* (3) ``M(q) q'' + C(q, q') q' + D_q q' + g(q) + K (q − θ) = τ_e``  (link side),
* (4) ``B θ'' + D_θ θ' + K (θ − q) = τ``                           (rotor side),
* (5) ``τ_o = K (θ − q)`` (SEA output torque), ``τ_e = J(q)ᵀ f_e`` (interaction torque),

``q`` link angles [rad], ``θ`` motor angles reflected to the joint [rad], ``τ`` motor
torque [N·m], ``f_e`` the task-space force [N] a human applies at the task frame
(for a ``joint`` task ``f_e`` is a joint torque [N·m] and ``τ_e = f_e``). ``K, B, D_θ,
D_q`` are the diagonal SEA parameters of :class:`sea_hri.model.robot.SEAParameters`.

The link side is solved by Pinocchio's articulated-body algorithm,
``q'' = ABA(q, q', τ_e − D_q q' − K (q − θ))`` (which adds ``−C q' − g`` and inverts
``M``); the rotor side in closed form, ``θ'' = B⁻¹(τ − D_θ θ' − K (θ − q))``.
The controller calls :meth:`ElasticJointPlant.step` every ``control_dt_s``; ``τ`` and
``f_e`` are held over that period (zero-order hold) while a fixed-step integrator
(:mod:`sea_hri.sim.integrators`) takes ``control_dt_s / dt_s`` internal steps. ``τ_e = Jᵀ(q) f_e``
is re-evaluated at every integrator stage (rows of the ``LOCAL_WORLD_ALIGNED`` frame
Jacobian that match the task, as :class:`sea_hri.model.kinematics.TaskKinematics`); with no
force (``None`` or all zeros) the Jacobian is skipped. Pinocchio sees ``q`` through
``robot.configuration`` (continuous joints); the state keeps joint coordinates.

Integrators and their measured error (``benchmarks/bench_plant.py``): largest link-angle
error [rad] over a 3 s open-loop run at 1 kHz control (sinusoidal τ around the gravity-holding
torque plus a 5 N task force, arms swinging 4-6 rad), against a converged RK4 run at
dt = 1.6e-5 s (itself converged to < 1e-11 rad), benchmark SEA parameters K = 2000 N·m/rad,
B = 0.5 kg·m², D_θ = 2, D_q = 1 N·m·s/rad on every joint:

==================== ========= ========= ========= =========  ================
integrator           dt_s [s]  two_link  ur5       panda      ABA calls / step
==================== ========= ========= ========= =========  ================
``rk4`` (default)    1e-3      9.1e-9    5.4e-8    8.3e-8     4
``rk4``              5e-4      5.7e-10   3.3e-9    5.2e-9     4
``rk4``              2.5e-4    3.6e-11   2.1e-10   3.2e-10    4
``rk4``              1e-4      3.0e-12   5.2e-12   8.3e-12    4
``heun``             2.5e-4    9.2e-7    1.3e-6    1.6e-6     2
``heun``             1e-4      1.5e-7    2.1e-7    2.6e-7     2
``heun``             5e-5      3.7e-8    5.2e-8    6.4e-8     2
``symplectic_euler`` 1e-4      9.3e-4    6.5e-4    8.1e-4     1
``symplectic_euler`` 1e-5      9.3e-5    6.5e-5    8.1e-5     1
==================== ========= ========= ========= =========  ================

Observed orders (error ratio per halving of dt_s, ``tests/test_plant.py``): RK4 16.0, Heun 4.0,
symplectic Euler 2.0. Of the configurations measured, RK4 at dt_s = control_dt_s = 1 ms makes
the fewest ABA calls per simulated second (4000) and is still more accurate than every Heun
or symplectic-Euler row; the cheap methods only pay off where a coarse answer is enough.
Symplectic Euler keeps a bounded (not drifting) energy error on an undamped system (shown on
a linear elastic joint in ``tests/test_integrators.py``). With ``D_q = D_θ = 0`` and no input,
RK4 at dt_s = 1e-4 s conserves the energy over 10 s to a relative 1.7e-11 (two_link), 1.9e-11 (ur5), 1.7e-9 (panda).

Example::

    import numpy as np
    from sea_hri import load_robot
    from sea_hri.sim import ElasticJointPlant, NoiseConfig, PlantConfig

    robot = load_robot("two_link")
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-4, integrator="rk4",
                                                 noise=NoiseConfig(q_rad=1e-4, seed=1)))
    meas = plant.reset(np.array([0.3, 0.5]))        # θ at static equilibrium, at rest
    tau_hold = robot.gravity(plant.q)              # τ = g(q) holds the arm still
    for k in range(1000):                          # 1 s
        meas = plant.step(tau_hold, f_e=np.array([1.0, 0.0]))   # push 1 N along x
    print(meas.t, meas.q, plant.energy())
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError, MeasurementError
from ..core.measurement import Measurement
from ..core.validation import positive
from ..model.robot import TASK_KINDS, SEARobot
from .integrators import METHODS, StepMaps, compile_step, largest_stable_step
from .noise import NoiseConfig

__all__ = [
    "ElasticJointPlant",
    "EnergyTerms",
    "NoiseConfig",
    "PlantConfig",
    "PlantStep",
    "check_plant_step",
    "integer_substeps",
    "stable_plant_step",
]

#: The default step is this fraction of the largest stable one (the linear bound ignores
#: Coriolis terms and the configurations not sampled).
STEP_SAFETY = 0.5


def integer_substeps(control_dt_s: float, dt_s: float) -> int | None:
    """``control_dt_s / dt_s`` [s/s] if it is a positive integer (to 1e-9 relative), else ``None``."""
    ratio = control_dt_s / dt_s
    k = round(ratio)
    return k if k >= 1 and abs(ratio - k) <= 1e-9 * ratio else None


def _elastic_matrix(robot: SEARobot, q: np.ndarray) -> np.ndarray:
    """``A`` of the elastic model (3)-(4) at rest at ``q``, no gravity, no input, state ``(q, θ, q', θ')``."""
    n = robot.n
    data = robot.model.createData()
    M = pin.crba(robot.model, data, robot.configuration(q))
    M = np.triu(M) + np.triu(M, 1).T
    light = [robot.joint_names[i] for i in np.flatnonzero(np.diag(M) <= 1e-12 * max(1.0, float(np.max(np.diag(M)))))]
    if light:
        raise ConfigError(
            f"{robot.name}: M(q) is singular, joint(s) {light} move no inertia (lock them, e.g. a gripper's fingers)"
        )
    sea = robot.sea
    K, Bi = np.diag(sea.K), np.diag(1.0 / np.asarray(sea.B))
    Mi = np.linalg.inv(M)
    Z, eye = np.zeros((n, n)), np.eye(n)
    return np.block(
        [
            [Z, Z, eye, Z],
            [Z, Z, Z, eye],
            [-Mi @ K, Mi @ K, -Mi @ np.diag(sea.D_q), Z],
            [Bi @ K, -Bi @ K, Z, -Bi @ np.diag(sea.D_theta)],
        ]
    )


@dataclass(frozen=True)
class PlantStep:
    """A plant step and the mode that limits it (:func:`stable_plant_step`).

    Attributes:
        dt_s: The step [s]: ``control_dt_s / k`` for the smallest integer ``k`` with
            ``dt_s ≤ STEP_SAFETY · limit_s``.
        limit_s: The largest stable step of the integrator on the linearised elastic model [s].
        mode: The limiting mode, in words (eigenvalue, joint, link or motor side).
        integrator: The integrator.
    """

    dt_s: float
    limit_s: float
    mode: str
    integrator: str


def _describe(robot: SEARobot, A: np.ndarray) -> str:
    """The stiffest mode of ``A`` (largest ``|λ|``) in words."""
    lam, vec = np.linalg.eig(A)
    i = int(np.argmax(np.abs(lam)))
    n = robot.n
    v = np.abs(vec[: 2 * n, i])
    j = int(np.argmax(v))
    side, joint = ("link", j) if j < n else ("motor", j - n)
    name = robot.joint_names[joint]
    if abs(lam[i].imag) < 1e-9 * abs(lam[i]):
        return f"the real mode lambda = {lam[i].real:.4g} 1/s (link damping over inertia; mostly the {side} of {name})"
    return (
        f"the {abs(lam[i]) / (2 * math.pi):.4g} Hz mode lambda = {lam[i].real:.4g} {lam[i].imag:+.4g}j 1/s "
        f"(spring and inertia; mostly the {side} of {name})"
    )


def stable_plant_step(
    robot: SEARobot,
    control_dt_s: float,
    integrator: str = "rk4",
    configurations: list[np.ndarray] | None = None,
) -> PlantStep:
    """The default plant step: from the stiffest mode of the elastic model, a divisor of ``control_dt_s`` [s].

    The linearised elastic model (3)-(4) at rest, without gravity (springs ``K``, rotor inertias
    ``B``, dampings ``D_q``, ``D_θ`` and ``M(q)`` at ``q0`` and 8 random configurations, seed 0)
    gives the largest step ``h*`` for which the integrator's step map has spectral radius ≤ 1
    (:func:`sea_hri.sim.integrators.largest_stable_step`); the step is the largest
    ``control_dt_s / k`` (integer ``k``) not above :data:`STEP_SAFETY` ``· h*``.
    """
    positive("control_dt_s", control_dt_s, "s")
    if integrator not in METHODS:
        raise ConfigError(f"integrator {integrator!r} is unknown; known: {sorted(METHODS)}")
    if configurations is None:
        rng = np.random.default_rng(0)
        configurations = [np.asarray(robot.q0, dtype=float)] + [robot.random_coordinates(rng) for _ in range(8)]
    limit, worst = math.inf, None
    for q in configurations:
        A = _elastic_matrix(robot, q)
        h = largest_stable_step(integrator, A, min(limit, control_dt_s / STEP_SAFETY))
        if h < limit or worst is None:
            limit, worst = h, A
    assert worst is not None
    k = max(1, math.ceil(control_dt_s / (STEP_SAFETY * limit) - 1e-9))
    return PlantStep(dt_s=control_dt_s / k, limit_s=limit, mode=_describe(robot, worst), integrator=integrator)


def check_plant_step(robot: SEARobot, control_dt_s: float, dt_s: float, integrator: str = "rk4") -> PlantStep:
    """:func:`stable_plant_step`, and refuse ``dt_s`` [s] if it is above the stable limit.

    Raises:
        ConfigError: ``dt_s`` is unstable; the message names the limiting mode and a step that works.
    """
    choice = stable_plant_step(robot, control_dt_s, integrator)
    if dt_s > choice.limit_s:
        raise ConfigError(
            f"plant step dt_s = {dt_s:g} s is unstable with {integrator} on {robot.name}: {choice.mode} "
            f"needs dt_s <= {choice.limit_s:.3g} s; use dt_s = {choice.dt_s:g} s "
            f"(control_dt_s / {round(control_dt_s / choice.dt_s)})"
        )
    return choice


@dataclass(frozen=True)
class EnergyTerms:
    """The mechanical energy of the elastic-joint plant by term [J].

    ``link_kinetic = ½ q'ᵀ M(q) q'``, ``rotor_kinetic = ½ θ'ᵀ B θ'``,
    ``spring = ½ (θ − q)ᵀ K (θ − q)``, ``gravity`` = Pinocchio's potential energy (zero at the
    world origin). With ``D_q = D_θ = 0``, ``τ = 0`` and ``f_e = 0`` their sum is conserved by
    eqs (3)-(4); in general ``E' = τᵀθ' + (Jᵀf_e)ᵀq' − q'ᵀD_q q' − θ'ᵀD_θ θ'``.
    """

    link_kinetic: float
    rotor_kinetic: float
    spring: float
    gravity: float

    @property
    def total(self) -> float:
        """The sum of the four terms [J]."""
        return float(sum((self.link_kinetic, self.rotor_kinetic, self.spring, self.gravity)))


@dataclass(frozen=True)
class PlantConfig:
    """Rates and integrator of :class:`ElasticJointPlant`.

    Attributes:
        control_dt_s: Control period [s]: ``step`` advances by it; ``τ`` and ``f_e`` are held
            (zero-order hold). A positive integer multiple of ``dt_s``.
        dt_s: Internal integration step [s], > 0.
        integrator: ``"rk4"`` (order 4), ``"heun"`` (order 2) or ``"symplectic_euler"`` (order 1).
        noise: Measurement noise, or ``None`` for exact measurements.
        saturate_torque: Clip ``τ`` to ``±tau_max`` of the SEA parameters (motor saturation).
            Off by default: eqs (3)-(4) have no saturation.
    """

    control_dt_s: float = 1e-3
    dt_s: float = 1e-4
    integrator: str = "rk4"
    noise: NoiseConfig | None = None
    saturate_torque: bool = False

    def __post_init__(self) -> None:
        for key in ("control_dt_s", "dt_s"):
            object.__setattr__(self, key, positive(f"PlantConfig.{key}", getattr(self, key), "s"))
        if integer_substeps(self.control_dt_s, self.dt_s) is None:
            raise ConfigError(
                f"PlantConfig.control_dt_s ({self.control_dt_s!r} s) must be a positive integer multiple "
                f"of PlantConfig.dt_s ({self.dt_s!r} s); the ratio is {self.control_dt_s / self.dt_s!r}"
            )
        if self.integrator not in METHODS:
            raise ConfigError(f"PlantConfig.integrator {self.integrator!r} is unknown; known: {sorted(METHODS)}")
        if self.noise is not None and not isinstance(self.noise, NoiseConfig):
            raise ConfigError(f"PlantConfig.noise must be a NoiseConfig or None, got {type(self.noise).__name__}")
        if not isinstance(self.saturate_torque, bool):
            raise ConfigError(f"PlantConfig.saturate_torque must be a bool, got {self.saturate_torque!r}")

    @property
    def substeps(self) -> int:
        """Internal steps per control period, ``control_dt_s / dt_s`` (an integer: checked on construction)."""
        k = integer_substeps(self.control_dt_s, self.dt_s)
        assert k is not None  # __post_init__ refused any other ratio
        return k


#: ``Measurement`` (a frozen dataclass, no ``__post_init__``, no slots) can be made by filling the
#: instance dict: its generated ``__init__`` does nothing else, at one ``object.__setattr__`` per field
_FILL_MEASUREMENT = (
    not hasattr(Measurement, "__post_init__")
    and not hasattr(Measurement, "__slots__")
    and [f.name for f in dataclasses.fields(Measurement)] == ["t", "q", "dq", "theta", "dtheta", "f_e", "tau_o"]
)


def new_measurement(
    t: float,
    q: np.ndarray,
    dq: np.ndarray,
    theta: np.ndarray,
    dtheta: np.ndarray,
    f_e: np.ndarray | None,
    tau_o: np.ndarray | None,
) -> Measurement:
    """``Measurement(t, q, dq, theta, dtheta, f_e, tau_o)``, the same object made cheaper (~3 µs less)."""
    if not _FILL_MEASUREMENT:
        return Measurement(t, q, dq, theta, dtheta, f_e, tau_o)
    new = object.__new__(Measurement)
    new.__dict__.update(t=t, q=q, dq=dq, theta=theta, dtheta=dtheta, f_e=f_e, tau_o=tau_o)
    return new


def _square_norm(x: np.ndarray) -> float:
    """``xᵀx``: NaN or ±inf anywhere makes it non-finite (the cheapest such test, 0.5 µs;
    |x| > 1e154 overflows it too, a false alarm the callers re-check element-wise)."""
    return float(x.dot(x))


class ElasticJointPlant:
    """Robot with series elastic actuators, eqs (3)-(4), integrated at a fixed step.

    Args:
        robot: The robot (Pinocchio model + SEA parameters + task).
        config: Rates, integrator and noise.

    The plant starts at ``robot.q0``, at rest, with the motors at static equilibrium
    (as ``reset(robot.q0)``).

    Attributes:
        robot: The robot.
        config: The configuration.
        n: Number of joints.
        m: Task dimension (length of ``f_e``).
    """

    def __init__(self, robot: SEARobot, config: PlantConfig = PlantConfig()) -> None:
        if not isinstance(robot, SEARobot):
            raise ConfigError(f"ElasticJointPlant needs an SEARobot, got {type(robot).__name__}")
        if not isinstance(config, PlantConfig):
            raise ConfigError(f"ElasticJointPlant config must be a PlantConfig, got {type(config).__name__}")
        self.robot = robot
        self.config = config
        self.n = n = robot.n
        self.m = m = robot.m
        self._model = robot.model
        self._data = robot.model.createData()
        self._edata = robot.model.createData()  # energy / accelerations, off the hot path
        sea = robot.sea
        self._K, self._B, self._Dth, self._Dq = sea.K, sea.B, sea.D_theta, sea.D_q
        self._tau_max = sea.tau_max
        self._substeps = config.substeps
        self._control_dt = config.control_dt_s
        self._saturate = config.saturate_torque
        self._maps: StepMaps = compile_step(config.integrator, config.dt_s, sea.K, sea.B, sea.D_theta, sea.D_q)
        L = self._maps.layout
        self._Z = Z = self._maps.new_work_vector()
        self._y = Z[L.state]
        self._q, self._dq, self._theta, self._dtheta = Z[L.q], Z[L.dq], Z[L.theta], Z[L.dtheta]
        self._tau = Z[L.tau]
        self._tau_e_joint = Z[L.tau_e]
        self._ynew = np.zeros(4 * n)
        # noise-free measurement [q, q', θ, θ', τ_o = K (θ − q)] = meas_map Z, one allocating dot
        meas_map = np.zeros((5 * n, L.size))
        meas_map[: 4 * n, L.state] = np.eye(4 * n)
        meas_map[4 * n :, L.theta] = np.diag(sea.K)
        meas_map[4 * n :, L.q] = -np.diag(sea.K)
        self._meas_dot = meas_map.dot
        self._final = self._maps.final
        # per stage: (P_i, W_i, q_i, v_i, tau_link_i, a_i slot in Z, Pinocchio configuration buffer)
        stages = []
        for i, P in enumerate(self._maps.stage):
            W = np.zeros(3 * n)
            stages.append((P.dot, W, W[:n], W[n : 2 * n], W[2 * n :], Z[L.accel(i)], np.zeros(robot.model.nq)))
        self._stages = tuple(stages)
        self._continuous = robot.has_continuous_joints
        # interaction force
        rows = TASK_KINDS[robot.task.kind]
        self._joint_task = rows is None
        self._rows = None if rows is None else list(rows)
        # the task rows as a slice (every task kind is an arithmetic progression of rows)
        self._rows_slice = (
            None if rows is None else slice(rows[0], rows[-1] + 1, (rows[1] - rows[0]) if len(rows) > 1 else 1)
        )
        self._frame_id = -1 if rows is None else robot.model.getFrameId(robot.task.frame)
        self._f6 = np.zeros(6)  # f_e placed in the linear rows of a spatial force
        self._jt = np.zeros(n)  # J^T f_e buffer
        self._fe_active = False
        self._fe_applied = np.zeros(m)
        # noise
        noise = config.noise
        self._noisy = noise is not None and not noise.is_zero
        if noise is not None:
            self._sigma = np.concatenate(
                [
                    np.full(n, noise.q_rad),
                    np.full(n, noise.dq_rad_s),
                    np.full(n, noise.theta_rad),
                    np.full(n, noise.dtheta_rad_s),
                    np.full(m, noise.force_N),
                ]
            )
        self._rng = np.random.default_rng(0 if noise is None else noise.seed)
        self._t0 = 0.0
        self._k = 0
        self.reset(robot.q0)

    # -- Plant protocol ----------------------------------------------------------------------
    @property
    def t(self) -> float:
        """Simulated time [s] (``t0 + k · control_dt_s``, no accumulated rounding)."""
        return self._t0 + self._k * self._control_dt

    @property
    def control_dt_s(self) -> float:
        """Control period [s]."""
        return self.config.control_dt_s

    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray | None = None,
        theta: np.ndarray | None = None,
        dtheta: np.ndarray | None = None,
        t: float = 0.0,
    ) -> Measurement:
        """Set the state and the clock; return the measurement at ``t`` (with ``f_e`` = 0).

        Args:
            q: Link angles [rad], ``(n,)``.
            dq: Link velocities [rad/s]; default zeros.
            theta: Motor angles [rad]; default the static equilibrium ``q + K⁻¹ g(q)``.
            dtheta: Motor velocities [rad/s]; default zeros.
            t: Time [s].

        Raises:
            ConfigError: a wrong shape or a non-finite value (the message names the argument).
        """
        q = self._state_arg("q", q)
        dq = np.zeros(self.n) if dq is None else self._state_arg("dq", dq)
        theta = self.robot.static_equilibrium_theta(q) if theta is None else self._state_arg("theta", theta)
        dtheta = np.zeros(self.n) if dtheta is None else self._state_arg("dtheta", dtheta)
        if isinstance(t, bool) or not isinstance(t, (int, float, np.floating)) or not math.isfinite(t):
            raise ConfigError(f"reset: t must be a finite time [s], got {t!r}")
        self._Z[:] = 0.0
        self._q[:], self._dq[:], self._theta[:], self._dtheta[:] = q, dq, theta, dtheta
        self._t0, self._k = float(t), 0
        self._fe_active = False
        self._fe_applied[:] = 0.0
        self._f6[:] = 0.0
        if self.config.noise is not None:
            self._rng = np.random.default_rng(self.config.noise.seed)
        return self._measure()

    def step(self, tau: np.ndarray, f_e: np.ndarray | None = None) -> Measurement:
        """Advance one control period under a held motor torque and interaction force.

        Args:
            tau: Motor torque ``τ`` [N·m], ``(n,)`` (clipped to ``±tau_max`` only with
                ``saturate_torque``).
            f_e: Task-space force [N] at the task frame, ``(m,)`` (a joint torque [N·m] for a
                ``joint`` task), or ``None`` for no contact. ``τ_e = J(q)ᵀ f_e`` (5), with
                ``J`` re-evaluated at every integrator stage.

        Returns:
            The measurement at the end of the period: ``t, q, q', θ, θ'``, ``f_e`` (the applied
            force, zeros for ``None``; plus noise) and ``tau_o = K (θ − q)`` (5), of the noisy
            ``θ`` and ``q``.

        Raises:
            MeasurementError: ``tau`` or ``f_e`` of the wrong shape or not finite; the state is
                then left unchanged. (A state that diverges numerically is returned as it is,
                non-finite, for the caller to detect: ``Measurement.validate`` rejects it.)
        """
        self._set_inputs(tau, f_e)
        self._integrate(self._substeps)
        self._k += 1
        return self._measure()

    # -- state --------------------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        """True link angles [rad] (a copy)."""
        return self._q.copy()

    @property
    def dq(self) -> np.ndarray:
        """True link velocities [rad/s] (a copy)."""
        return self._dq.copy()

    @property
    def theta(self) -> np.ndarray:
        """True motor angles [rad] (a copy)."""
        return self._theta.copy()

    @property
    def dtheta(self) -> np.ndarray:
        """True motor velocities [rad/s] (a copy)."""
        return self._dtheta.copy()

    def energy(self) -> float:
        """Total mechanical energy [J], :attr:`EnergyTerms.total` of :meth:`energy_terms`."""
        return self.energy_terms().total

    def energy_terms(self) -> EnergyTerms:
        """The energy terms [J] of the true state (see :class:`EnergyTerms`)."""
        qc = self.robot.configuration(self._q)
        M = pin.crba(self._model, self._edata, qc)
        M = np.triu(M) + np.triu(M, 1).T
        dq, dth, defl = self._dq, self._dtheta, self._theta - self._q
        return EnergyTerms(
            link_kinetic=0.5 * float(dq @ M @ dq),
            rotor_kinetic=0.5 * float(np.sum(self._B * dth * dth)),
            spring=0.5 * float(np.sum(self._K * defl * defl)),
            gravity=float(pin.computePotentialEnergy(self._model, self._edata, qc)),
        )

    def interaction_torque(self, q: np.ndarray, f_e: np.ndarray) -> np.ndarray:
        """``τ_e = J(q)ᵀ f_e`` [N·m] (5) at link angles ``q`` [rad], by the plant's own code path.

        For a ``joint`` task this is ``f_e`` itself.
        """
        q = self._state_arg("q", q)
        f, _ = self._force_arg(f_e)
        if self._joint_task:
            return f.copy()
        J = pin.computeFrameJacobian(
            self._model, self._edata, self.robot.configuration(q), self._frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        return J[self._rows].T @ f

    def accelerations(self, tau: np.ndarray, f_e: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(q'', θ'')`` [rad/s²] of eqs (3)-(4) at the current true state under ``τ``, ``f_e``."""
        tau = self._tau_arg(tau)
        tau_e = np.zeros(self.n) if f_e is None else self.interaction_torque(self._q, f_e)
        tau_link = tau_e - self._Dq * self._dq - self._K * (self._q - self._theta)
        ddq = pin.aba(self._model, self._edata, self.robot.configuration(self._q), self._dq, tau_link).copy()
        ddtheta = (tau - self._Dth * self._dtheta - self._K * (self._theta - self._q)) / self._B
        return ddq, ddtheta

    # -- internals ----------------------------------------------------------------------------
    def _state_arg(self, key: str, value: np.ndarray) -> np.ndarray:
        try:
            x = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{key} must be an array of {self.n} floats: {exc}") from exc
        if x.shape != (self.n,):
            raise ConfigError(f"{key} has shape {x.shape}, expected ({self.n},) (joints {self.robot.joint_names})")
        if not np.all(np.isfinite(x)):
            bad = [self.robot.joint_names[i] for i in np.flatnonzero(~np.isfinite(x))]
            raise ConfigError(f"{key} is not finite at joints {bad}: {x!r}")
        return x

    def _tau_arg(self, tau: np.ndarray) -> np.ndarray:
        if type(tau) is not np.ndarray or tau.dtype != np.float64:
            try:
                tau = np.asarray(tau, dtype=float)
            except (TypeError, ValueError) as exc:
                raise MeasurementError(f"motor torque tau must be an array of {self.n} floats: {exc}") from exc
        if tau.shape != (self.n,):
            raise MeasurementError(f"motor torque tau has shape {tau.shape}, expected ({self.n},)")
        if not math.isfinite(_square_norm(tau)) and not np.all(np.isfinite(tau)):
            bad = [self.robot.joint_names[i] for i in np.flatnonzero(~np.isfinite(tau))]
            raise MeasurementError(f"motor torque tau is not finite at joints {bad}: {tau!r}")
        return tau

    def _force_arg(self, f_e: np.ndarray) -> tuple[np.ndarray, bool]:
        """Validated ``f_e`` and whether it is nonzero (|f_e|² > 0; a force below 1e-154 N counts as 0)."""
        if type(f_e) is not np.ndarray or f_e.dtype != np.float64:
            try:
                f_e = np.asarray(f_e, dtype=float)
            except (TypeError, ValueError) as exc:
                raise MeasurementError(f"interaction force f_e must be an array of {self.m} floats: {exc}") from exc
        if f_e.shape != (self.m,):
            unit = "N·m (joint task)" if self._joint_task else "N"
            raise MeasurementError(
                f"interaction force f_e has shape {f_e.shape}, expected ({self.m},) [{unit}] for task "
                f"{self.robot.task.kind!r}"
            )
        s2 = _square_norm(f_e)
        if not math.isfinite(s2):
            if not np.all(np.isfinite(f_e)):
                raise MeasurementError(f"interaction force f_e is not finite: {f_e!r}")
            return f_e, True
        return f_e, s2 > 0.0

    def _set_inputs(self, tau: np.ndarray, f_e: np.ndarray | None) -> None:
        """Validate both inputs, then hold them (ZOH) for the coming control period."""
        tau = self._tau_arg(tau)
        if f_e is not None:
            f_e, nonzero = self._force_arg(f_e)
        if self._saturate:
            np.clip(tau, -self._tau_max, self._tau_max, out=self._tau)
        else:
            self._tau[:] = tau
        if f_e is None:
            if self._fe_active or self._joint_task:
                self._f6[:] = 0.0
                self._tau_e_joint[:] = 0.0
                self._fe_applied[:] = 0.0
            self._fe_active = False
            return
        self._fe_applied[:] = f_e
        if self._joint_task:
            self._tau_e_joint[:] = f_e  # enters the linear maps directly, no Jacobian
            self._fe_active = False
        else:
            self._f6[self._rows_slice] = f_e
            self._fe_active = nonzero

    def _integrate(self, steps: int) -> None:
        """``steps`` integrator steps of ``dt_s`` (hot path: see :mod:`sea_hri.sim.integrators`).

        Per step and stage: ``W_i = P_i Z``, (``τ_link,i += J(q_i)ᵀ f_e``), ``a_i = ABA(q_i, q'_i,
        τ_link,i)`` into ``Z``; then ``y ← P_final Z``. Bound ``ndarray.dot`` and slice assignment
        are the cheapest numpy calls for these sizes (measured: 0.29 µs and 0.2 µs).
        """
        model, data, Z = self._model, self._data, self._Z
        aba = pin.aba
        final_dot, ynew, y = self._final.dot, self._ynew, self._y
        stages = self._stages
        if not self._fe_active and not self._continuous:
            for _ in range(steps):
                for Pdot, W, q, v, tau_link, a, _qbuf in stages:
                    Pdot(Z, W)
                    a[:] = aba(model, data, q, v, tau_link)
                final_dot(Z, ynew)
                y[:] = ynew
            return
        fe, cont = self._fe_active, self._continuous
        config = self.robot.configuration
        jac, fid, lwa, f6dot, jt = (
            pin.computeFrameJacobian,
            self._frame_id,
            pin.LOCAL_WORLD_ALIGNED,
            self._f6.dot,
            self._jt,
        )
        for _ in range(steps):
            for Pdot, W, q, v, tau_link, a, qbuf in stages:
                Pdot(Z, W)
                if cont:
                    q = config(q, out=qbuf)
                if fe:
                    f6dot(jac(model, data, q, fid, lwa), jt)
                    tau_link += jt
                a[:] = aba(model, data, q, v, tau_link)
            final_dot(Z, ynew)
            y[:] = ynew

    def _measure(self) -> Measurement:
        n = self.n
        if self._noisy:
            r = self._rng.standard_normal(4 * n + self.m)
            r *= self._sigma
            r[: 4 * n] += self._y
            q, dq, th, dth = r[:n], r[n : 2 * n], r[2 * n : 3 * n], r[3 * n : 4 * n]
            f = r[4 * n :]
            f += self._fe_applied
            return new_measurement(self.t, q, dq, th, dth, f, self._K * (th - q))
        s = self._meas_dot(self._Z)
        return new_measurement(
            self._t0 + self._k * self._control_dt,
            s[:n],
            s[n : 2 * n],
            s[2 * n : 3 * n],
            s[3 * n : 4 * n],
            self._fe_applied.copy(),
            s[4 * n :],
        )
