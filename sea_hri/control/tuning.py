"""Gains designed for a robot: the sampled closed loop with command latency, its modes, its noise figure, a search.

**Linearisation.** At a configuration ``q*`` at rest (motors at the static equilibrium
``θ* = q* + K⁻¹ g(q*)``, the task reference held at ``x(q*)``, ``w = 1``, adaptation frozen:
``L_q = L_θ = L_o = 0``), the discrete closed loop over one control period ``T`` is

``X_{k+1} = Φ X_k + Γ ν_k``,  ``δτ_k = C X_k + D ν_k``,
``X = (δq, δq', δθ, δθ', δθ^_d, δη, δζ[, δq^, δv^, δd^], δu_1 … δu_L)``,

where the plant part is the exact zero-order-hold discretisation of the elastic model (3)-(4)
linearised at ``q*`` (``M(q*) δq'' = K(δθ − δq) − D_q δq' − G δq``, ``G = ∂g/∂q``;
``B δθ'' = δτ − D_θ δθ' − K(δθ − δq)``), i.e. what the fixed-step plant converges to; the
controller part is the *actual* :class:`~sea_hri.control.controller.HRIController`
(robot level (12)-(15), observer (49) and its forward-Euler update, the filtered ``θ^_d''``,
motor level (51)-(53), and the link velocity observer when ``link_velocity = "observer"``: states
``q^, v^, d^``), finite-differenced once (central, one control step per column) in the measurement
``ν = (q, q', θ, θ', τ_o)``, its own states and the torque its observer integrates
(:func:`controller_jacobian`); ``u_1 … u_L`` are the ``L`` torques sent but not acting yet (command
latency, the controller told it: :func:`loop_matrices`), ``ν_k`` a measurement error.
An eigenvalue ``z`` of ``Φ`` is a mode ``s = ln(z)/T`` of frequency ``|s|/2π`` [Hz] and
damping ratio ``ζ = −Re(s)/|s|``; ``|z| < 1`` for every ``z`` is stability of the sampled loop.
The **noise figure** (:func:`noise_step_rms`) is the stationary rms of ``τ_k − τ_{k−1}`` that white
reading noise of the :class:`SensorNoise` standard deviations produces.

**Gain search** (:func:`design_gains`). The gains follow from three rates [rad/s]: motor level
``K_θ = B ω_θ``; (34) with margin ``μ`` fixes ``α_θ = √(μ max K² / (4 min K_θ D_q))``; the observer
rate ``β``, with ``K_e`` the smallest that meets (62c) with margin ``μ`` ((62b) then holds too, or
the candidate is dropped); robot level ``K_q,i = ω_q min_q M_ii(q)``. Every candidate is checked on
the loop without latency and with :data:`LATENCY_CYCLES` of it at every sampled configuration. A
grid over ``(ω_θ T, β T)`` within the caps :data:`MOTOR_RATE_DT_MAX`, :data:`BETA_DT_MAX` (at a fixed
``ω_q``) keeps the best damped candidate within half the noise bound :data:`NOISE_STEP_MAX_NM`
(else the least noisy that reaches :data:`DAMPING_RATIO_MIN`, else the best damped); then the
largest ``ω_q``, and the largest ``α_q`` of 16, 8 1/s (else ``base``'s), that keep what it reached.
:attr:`TuningResult.ok` says whether (34)/(62) and the damping bound were reached,
:attr:`TuningResult.noise_ok` whether the noise bound was.

**Stiffness tolerance.** With ``stiffness_tolerance = δ > 0`` the spring stiffness ``K^`` the design is
given may be off by ``±δ`` (``K^ ∈ [(1 − δ) K, (1 + δ) K]``): the gains still follow from ``K^``, and
every candidate is also checked on the plants of stiffness ``K^/(1 + δ)`` and ``K^/(1 − δ)``, the
controller then using that stiffness (as its online stiffness fit, item 16 of docs/equations.md §13,
makes it within the first 0.1 s); a candidate is judged by its least-damped mode and its largest noise
figure over the three. (34) and (62) are met with the margin ``μ`` for the stiffest, ``K^/(1 − δ)``: both
only get easier as ``K`` falls ((34)'s right side is ``max K²/4``; (62c)'s grows with ``K²`` and its left
side holds (34)'s slack), so they then hold over the whole range.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.linalg import expm, solve_discrete_lyapunov

from ..core.errors import ConfigError
from ..core.measurement import Measurement
from ..model.kinematics import TaskKinematics
from ..model.robot import SEARobot
from .controller import ControllerConfig, HRIController
from .gains import GainReport, Gains, check_gains
from .trajectory import Constant

__all__ = [
    "BETA_DT_MAX",
    "CONDITION_MARGIN",
    "DAMPING_RATIO_MIN",
    "LATENCY_CYCLES",
    "MOTOR_RATE_DT_MAX",
    "NOISE_STEP_MAX_NM",
    "ControllerJacobian",
    "LoopFigures",
    "Mode",
    "SensorNoise",
    "TuningResult",
    "closed_loop_matrix",
    "closed_loop_modes",
    "controller_jacobian",
    "design_gains",
    "evaluate_gains",
    "loop_matrices",
    "noise_step_rms",
    "sample_configurations",
    "tuned_gains",
]

#: Smallest damping ratio the designed closed loop may have (see docs/tuning.md).
DAMPING_RATIO_MIN = 0.1
#: Margin ``μ`` of (34)/(62): every required condition holds as ``lhs ≥ μ·rhs``.
CONDITION_MARGIN = 2.0
#: Command latency [control periods] of the second loop every design is checked on (a CiA 402 drive in CST mode).
LATENCY_CYCLES = 1
#: Cap on ``β T``: the observer (49) moves by at most this fraction of its error per period (see docs/tuning.md).
BETA_DT_MAX = 1.0
#: Cap on ``(K_θ/B) T``: the motor velocity loop rate times the period (see docs/tuning.md).
MOTOR_RATE_DT_MAX = 0.5
#: Bound on the stationary rms per-step ``|Δτ|`` [N·m] the sensor noise produces (see docs/tuning.md).
NOISE_STEP_MAX_NM = 0.5
#: Fraction of :data:`NOISE_STEP_MAX_NM` the motor level and observer may take in the first stage of the search.
NOISE_BUDGET_MOTOR_LEVEL = 0.5
_ZETA_O = 0.7


@dataclass(frozen=True)
class Mode:
    """One closed-loop mode (one per conjugate pair).

    Attributes:
        frequency_hz: ``|s| / 2π`` [Hz]. damping_ratio: ``−Re(s)/|s|`` (< 0: unstable).
        z: Eigenvalue of the sampled loop ``Φ``. configuration: Index of the configuration.
    """

    frequency_hz: float
    damping_ratio: float
    z: complex
    configuration: int = 0

    @property
    def time_constant_s(self) -> float:
        """``1/(−Re s)`` [s] (``inf`` for a mode on or outside the unit circle)."""
        r = self.frequency_hz * 2.0 * math.pi * self.damping_ratio
        return 1.0 / r if r > 0 else math.inf

    def __str__(self) -> str:
        return (
            f"{self.frequency_hz:9.3f} Hz, damping ratio {self.damping_ratio:+.3f}, "
            f"time constant {self.time_constant_s:.3g} s (configuration {self.configuration})"
        )


def _frozen(gains: Gains) -> Gains:
    return gains.replace(L_q=0.0, L_theta=0.0, L_o=0.0)


def _plant_maps(robot: SEARobot, q: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of the plant linearised at ``q`` at rest, zero-order hold over ``T`` [s]."""
    n = robot.n
    model = robot.model
    data = model.createData()
    qp = robot.configuration(q)
    M = pin.crba(model, data, qp)
    M = np.triu(M) + np.triu(M, 1).T
    G = np.array(pin.computeGeneralizedGravityDerivatives(model, data, qp))
    sea = robot.sea
    K, B, Dq, Dt = np.diag(sea.K), np.diag(sea.B), np.diag(sea.D_q), np.diag(sea.D_theta)
    Mi = np.linalg.inv(M)
    Bi = np.linalg.inv(B)
    Z, eye = np.zeros((n, n)), np.eye(n)
    Ac = np.block(
        [
            [Z, eye, Z, Z],
            [-Mi @ (K + G), -Mi @ Dq, Mi @ K, Z],
            [Z, Z, Z, eye],
            [Bi @ K, Z, -Bi @ K, -Bi @ Dt],
        ]
    )
    Bc = np.vstack([Z, Z, Z, Bi])
    aug = np.zeros((5 * n, 5 * n))
    aug[: 4 * n, : 4 * n] = Ac * T
    aug[: 4 * n, 4 * n :] = Bc * T
    E = expm(aug)
    return E[: 4 * n, : 4 * n], E[: 4 * n, 4 * n :]


@dataclass(frozen=True)
class SensorNoise:
    """White measurement noise the noise figure of the loop is computed for (SI units, standard deviations).

    The defaults are those of the robustness matrix's sensor effects (``docs/robustness.md``): joint
    potentiometer ``q`` 5e-5 rad, motor encoder ``θ`` 1e-5 rad, spring torque ``τ_o`` 5e-3 N·m, the motor
    velocity ``θ'`` of the drive without noise. A measured ``q'`` (``link_velocity = "measured"``) is
    taken as noise-free by default (a link encoder's velocity): the differentiated potentiometer of an
    SEA joint is what ``link_velocity = "observer"`` is for (through it the ``q`` noise is counted).

    Attributes:
        q_rad, theta_rad: [rad]. dq_rad_s, dtheta_rad_s: [rad/s]. tau_o_Nm: [N·m].
    """

    q_rad: float = 5e-5
    dq_rad_s: float = 0.0
    theta_rad: float = 1e-5
    dtheta_rad_s: float = 0.0
    tau_o_Nm: float = 5e-3

    def __post_init__(self) -> None:
        for key in ("q_rad", "dq_rad_s", "theta_rad", "dtheta_rad_s", "tau_o_Nm"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"sensor noise {key} = {v!r} must be a finite number >= 0")

    def stds(self, n: int) -> np.ndarray:
        """The standard deviations of the measurement ``ν = (q, q', θ, θ', τ_o)`` (5n,)."""
        per = (self.q_rad, self.dq_rad_s, self.theta_rad, self.dtheta_rad_s, self.tau_o_Nm)
        return np.repeat(np.array(per, dtype=float), n)


@dataclass(frozen=True)
class ControllerJacobian:
    """One control step of the controller linearised at an equilibrium (central differences).

    Inputs: the measurement ``ν = (q, q', θ, θ', τ_o)`` (5n), the controller's states ``c``
    (``θ^_d, η`` of the observer (49), ``ζ`` of the ``θ^_d''`` filter, and ``q^, v^, d^`` of the link
    velocity observer when ``link_velocity = "observer"``) and the torque ``u`` the observer integrates
    over the coming period (the one that acts: ``τ_{k−L}``). Outputs: ``τ = T_ν ν + T_c c`` and
    ``c⁺ = C_ν ν + C_c c + C_u u`` (``τ`` does not depend on ``u``).

    Attributes:
        T_nu, T_c, C_nu, C_c, C_u: The blocks. S: ``ν = S y`` of the plant state ``y = (q, q', θ, θ')``.
    """

    T_nu: np.ndarray
    T_c: np.ndarray
    C_nu: np.ndarray
    C_c: np.ndarray
    C_u: np.ndarray
    S: np.ndarray


def controller_jacobian(
    robot: SEARobot,
    gains: Gains,
    control_dt_s: float,
    q: np.ndarray,
    config_changes: dict[str, object] | None = None,
    step_rad: float = 1e-6,
) -> ControllerJacobian:
    """:class:`ControllerJacobian` of the actual controller at the rest configuration ``q`` [rad].

    The controller is built with ``command_latency_cycles = 1`` so that the torque its observer
    integrates is an input (any latency is then assembled in :func:`loop_matrices`); ``link_velocity``
    and the other fields come from ``config_changes``.
    """
    n = robot.n
    q = np.asarray(q, dtype=float)
    K = np.asarray(robot.sea.K, dtype=float)
    theta = robot.static_equilibrium_theta(q)
    kin = TaskKinematics(robot)
    kin.update(q, np.zeros(n))
    changes: dict[str, object] = {
        "gains": _frozen(gains),
        "control_dt_s": control_dt_s,
        "allow_unstable_gains": True,
        "validate_measurements": False,
        "saturate": False,
        "q_rest": tuple(q),
        "D_q_lower_bound": tuple(float(d) for d in robot.sea.D_q),
        # the law at K^ = K: the stiffness fit has its own slow state (memory 0.5 s) that the finite
        # differences below do not perturb, and it sits at K on the exact data of the equilibrium
        "stiffness_estimation": False,
    }
    changes.update(config_changes or {})
    changes["command_latency_cycles"] = 1
    ctl = HRIController(robot, Constant(kin.x.copy()), ControllerConfig(**changes))  # type: ignore[arg-type]
    fe = np.zeros(robot.m)
    nu0 = np.concatenate([q, np.zeros(n), theta, np.zeros(n), K * (theta - q)])
    ctl.reset(
        Measurement(t=0.0, q=q, dq=nu0[n : 2 * n], theta=theta, dtheta=nu0[3 * n : 4 * n], f_e=fe, tau_o=nu0[4 * n :])
    )
    obs, filt, vel = ctl.observer, ctl.ddtheta, ctl.velocity_observer
    parts = [obs.theta_hat, obs.eta, filt._zeta]  # ζ: the filter's state (its only one)
    if vel is not None:
        parts += [vel.q, vel.v, vel.d]
    c0 = np.concatenate(parts)
    nc = c0.size
    u0 = ctl._in_flight[0].copy()

    def step(nu: np.ndarray, c: np.ndarray, u: np.ndarray) -> np.ndarray:
        i = 0
        for arr in parts:
            arr[:] = c[i : i + n]
            i += n
        ctl._in_flight[0][:] = u
        meas = Measurement(
            t=0.0,
            q=nu[:n],
            dq=nu[n : 2 * n],
            theta=nu[2 * n : 3 * n],
            dtheta=nu[3 * n : 4 * n],
            f_e=fe,
            tau_o=nu[4 * n :],
        )
        tau = np.array(ctl.step(meas))
        return np.concatenate([tau, *parts])

    sizes = (5 * n, nc, n)
    base = (nu0, c0, u0)
    cols: list[np.ndarray] = []
    for which, size in enumerate(sizes):
        for i in range(size):
            plus = [b.copy() for b in base]
            minus = [b.copy() for b in base]
            plus[which][i] += step_rad
            minus[which][i] -= step_rad
            cols.append((step(*plus) - step(*minus)) / (2.0 * step_rad))
    Jm = np.array(cols).T  # (n + nc) × (5n + nc + n)
    a, b = 5 * n, 5 * n + nc
    S = np.zeros((5 * n, 4 * n))
    S[: 4 * n, : 4 * n] = np.eye(4 * n)
    S[4 * n :, :n] = -np.diag(K)
    S[4 * n :, 2 * n : 3 * n] = np.diag(K)
    return ControllerJacobian(T_nu=Jm[:n, :a], T_c=Jm[:n, a:b], C_nu=Jm[n:, :a], C_c=Jm[n:, a:b], C_u=Jm[n:, b:], S=S)


def loop_matrices(
    jac: ControllerJacobian, Ad: np.ndarray, Bd: np.ndarray, latency_cycles: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(Φ, Γ, C, D)`` of the sampled loop with ``latency_cycles`` ``L`` periods of command latency.

    State ``X = (δy, δc, δu_1 … δu_L)``: the plant (4n), the controller (see
    :class:`ControllerJacobian`) and the ``L`` torques sent but not acting yet, oldest first (the
    drive applies ``u_1 = τ_{k−L}``; the controller is told the same ``L``). ``X⁺ = Φ X + Γ ν_n``,
    ``δτ = C X + D ν_n`` with ``ν_n`` a measurement error (5n). ``L = 0``: the torque just computed
    acts at once (the simulator).
    """
    if latency_cycles < 0:
        raise ConfigError(f"latency_cycles = {latency_cycles!r} must be >= 0")
    n = Bd.shape[1]
    ny, nc = Ad.shape[0], jac.C_c.shape[0]
    L = int(latency_cycles)
    size = ny + nc + L * n
    Tx = jac.T_nu @ jac.S  # δτ from the plant state
    Phi = np.zeros((size, size))
    Gam = np.zeros((size, 5 * n))
    C = np.zeros((n, size))
    C[:, :ny], C[:, ny : ny + nc] = Tx, jac.T_c
    D = jac.T_nu.copy()
    yc, cc = slice(0, ny), slice(ny, ny + nc)
    Phi[yc, yc] = Ad
    Phi[cc, yc] = jac.C_nu @ jac.S
    Phi[cc, cc] = jac.C_c
    Gam[cc] = jac.C_nu
    if L == 0:  # u = τ: into the plant and the observer
        Phi[yc] += Bd @ C
        Gam[yc] = Bd @ D
        Phi[cc] += jac.C_u @ C
        Gam[cc] += jac.C_u @ D
    else:
        u1 = slice(ny + nc, ny + nc + n)
        Phi[yc, u1] = Bd
        Phi[cc, u1] = jac.C_u
        for i in range(L - 1):  # u_i⁺ = u_{i+1}
            Phi[ny + nc + i * n : ny + nc + (i + 1) * n, ny + nc + (i + 1) * n : ny + nc + (i + 2) * n] = np.eye(n)
        last = slice(ny + nc + (L - 1) * n, size)
        Phi[last] = C
        Gam[last] = D
    return Phi, Gam, C, D


def noise_step_rms(Phi: np.ndarray, Gam: np.ndarray, C: np.ndarray, D: np.ndarray, stds: np.ndarray) -> np.ndarray:
    """Stationary rms of the per-step torque change ``τ_k − τ_{k−1}`` [N·m] per joint from white measurement
    noise of standard deviations ``stds`` (5n) through the loop ``(Φ, Γ, C, D)`` (``inf`` if unstable).

    With ``W = diag(σ²)``, ``P = Φ P Φᵀ + Γ W Γᵀ`` (discrete Lyapunov), ``R_0 = C P Cᵀ + D W Dᵀ``,
    ``R_1 = E[τ_k τ_{k−1}ᵀ] = C (Φ P Cᵀ + Γ W Dᵀ)``: ``E[Δτ Δτᵀ] = 2 R_0 − R_1 − R_1ᵀ``.
    """
    if np.max(np.abs(np.linalg.eigvals(Phi))) >= 1.0:
        return np.full(C.shape[0], math.inf)
    W = np.diag(np.asarray(stds, dtype=float) ** 2)
    with warnings.catch_warnings():
        # a mode at z ≈ 1 (e.g. a task-null direction at a singular pose) makes the solver perturb Φ; it
        # moves the state by ~nothing per step, so its part of Δτ is ~0 and the figure stays meaningful
        warnings.simplefilter("ignore", RuntimeWarning)
        P = solve_discrete_lyapunov(Phi, Gam @ W @ Gam.T)
    R0 = C @ P @ C.T + D @ W @ D.T
    R1 = C @ (Phi @ P @ C.T + Gam @ W @ D.T)
    cov = 2.0 * R0 - R1 - R1.T
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


def closed_loop_matrix(
    robot: SEARobot,
    gains: Gains,
    control_dt_s: float,
    q: np.ndarray,
    config_changes: dict[str, object] | None = None,
    step_rad: float = 1e-6,
    latency_cycles: int | None = None,
) -> np.ndarray:
    """``Φ`` of the sampled closed loop at configuration ``q`` (see the module docstring).

    Args:
        robot: The robot (its SEA parameters are the plant's; the controller reads ``K``, ``B``).
        gains: The gains (adaptation gains are set to 0: adaptation frozen).
        control_dt_s: Control period ``T`` [s].
        q: Configuration [rad] (n,).
        config_changes: Extra :class:`~sea_hri.control.controller.ControllerConfig` fields
            (e.g. ``link_velocity = "observer"``).
        step_rad: Central-difference step [rad, rad/s].
        latency_cycles: Command latency ``L`` of the drive (the controller is told the same);
            default ``config_changes["command_latency_cycles"]`` or 0. The state is
            ``(δq, δq', δθ, δθ', δθ^_d, δη, δζ[, δq^, δv^, δd^], δu_1 … δu_L)``.
    """
    if latency_cycles is None:
        latency_cycles = int((config_changes or {}).get("command_latency_cycles", 0))  # type: ignore[call-overload]
    q = np.asarray(q, dtype=float)
    Ad, Bd = _plant_maps(robot, q, control_dt_s)
    jac = controller_jacobian(robot, gains, control_dt_s, q, config_changes, step_rad)
    return loop_matrices(jac, Ad, Bd, latency_cycles)[0]


def modes_of(Phi: np.ndarray, control_dt_s: float, configuration: int = 0) -> list[Mode]:
    """The modes of a sampled loop ``Φ`` (one per conjugate pair), least damped first."""
    out = []
    for z in np.linalg.eigvals(Phi):
        if z.imag < -1e-12:
            continue
        z = complex(z)
        if abs(z) < 1e-12:  # dead-beat: infinitely fast
            continue
        s = np.log(z) / control_dt_s
        wn = abs(s)
        zeta = -s.real / wn if wn > 0 else 1.0
        out.append(Mode(wn / (2.0 * math.pi), float(zeta), z, configuration))
    return sorted(out, key=lambda m: m.damping_ratio)


def sample_configurations(
    robot: SEARobot, count: int = 6, seed: int = 0, center: np.ndarray | None = None
) -> list[np.ndarray]:
    """``center`` (default ``q0``) and ``count − 1`` configurations spread over the joint range [rad].

    Halfway between ``center`` and a uniform draw within the joint limits (±π for unlimited
    joints; seeded): a spread over the workspace that stays away from the limits.
    """
    rng = np.random.default_rng(seed)
    lo, hi = robot.lower_limits, robot.upper_limits
    lo = np.where(np.isfinite(lo), lo, -np.pi)
    hi = np.where(np.isfinite(hi), hi, np.pi)
    q0 = np.clip(np.asarray(robot.q0 if center is None else center, dtype=float), lo, hi)
    out = [q0]
    for _ in range(count - 1):
        out.append(0.5 * (q0 + rng.uniform(lo, hi)))
    return out


def closed_loop_modes(
    robot: SEARobot,
    gains: Gains,
    control_dt_s: float,
    configurations: Sequence[np.ndarray] | None = None,
    config_changes: dict[str, object] | None = None,
    latency_cycles: int | None = None,
) -> list[Mode]:
    """Every mode of the sampled loop (with ``latency_cycles`` periods of command latency, default the
    config's or 0) at each configuration, least damped first."""
    qs = sample_configurations(robot) if configurations is None else list(configurations)
    out: list[Mode] = []
    for i, q in enumerate(qs):
        Phi = closed_loop_matrix(robot, gains, control_dt_s, q, config_changes, latency_cycles=latency_cycles)
        out += modes_of(Phi, control_dt_s, i)
    return sorted(out, key=lambda m: m.damping_ratio)


@dataclass(frozen=True)
class LoopFigures:
    """What :func:`evaluate_gains` finds for one gain set over the configurations.

    Attributes:
        modes: Every mode of every loop checked (no latency and ``latency_cycles``), least damped first.
        modes_latency: The modes of the loop with the latency only, least damped first.
        noise_step_Nm: Largest stationary rms per-step ``|Δτ|`` [N·m] over joints and configurations
            that the sensor noise produces in the loop with the latency (``inf``: unstable).
    """

    modes: tuple[Mode, ...]
    modes_latency: tuple[Mode, ...]
    noise_step_Nm: float


def evaluate_gains(
    robot: SEARobot,
    gains: Gains,
    control_dt_s: float,
    configurations: Sequence[np.ndarray],
    *,
    latency_cycles: int = LATENCY_CYCLES,
    config_changes: dict[str, object] | None = None,
    noise: SensorNoise | None = None,
) -> LoopFigures:
    """The modes of the loop without and with ``latency_cycles`` of command latency, and its noise figure.

    One :func:`controller_jacobian` per configuration serves both loops (:func:`loop_matrices`).
    """
    noise = SensorNoise() if noise is None else noise
    stds = noise.stds(robot.n)
    every: list[Mode] = []
    late: list[Mode] = []
    worst = 0.0
    for i, q in enumerate(configurations):
        Ad, Bd = _plant_maps(robot, np.asarray(q, dtype=float), control_dt_s)
        jac = controller_jacobian(robot, gains, control_dt_s, q, config_changes)
        for L in sorted({0, int(latency_cycles)}):
            Phi, Gam, C, D = loop_matrices(jac, Ad, Bd, L)
            ms = modes_of(Phi, control_dt_s, i)
            every += ms
            if L == latency_cycles:
                late += ms
                worst = max(worst, float(np.max(noise_step_rms(Phi, Gam, C, D, stds))))
    key = lambda m: m.damping_ratio  # noqa: E731
    return LoopFigures(tuple(sorted(every, key=key)), tuple(sorted(late, key=key)), worst)


@dataclass(frozen=True)
class TuningResult:
    """Result of :func:`design_gains`.

    Attributes:
        gains: The gains found. report: (34)/(39)/(62) for them (with a stiffness tolerance ``δ``: for the
            stiffest plant, ``K/(1 − δ)``).
        modes: Every mode over the sampled configurations of both loops checked (no latency and
            ``latency_cycles``), least damped first.
        bandwidths_rad_s: ``(ω_θ, β, ω_q)`` of the gains found [rad/s].
        damping_ratio_min: The bound that was asked for.
        margin: The condition margin ``μ``.
        evaluated: Number of candidates evaluated.
        configurations: The sampled configurations [rad].
        latency_cycles: Command latency of the loop checked with the no-latency one [control periods].
        noise_step_Nm: Rms per-step ``|Δτ|`` from :class:`SensorNoise` in the latency loop [N·m].
        noise_step_max_Nm: The bound on it that was asked for [N·m].
        rate_caps: ``(β T, (K_θ/B) T)`` caps of the search. period_s: The control period ``T`` [s].
        stiffness_tolerance: The fraction ``δ`` by which ``K`` could be off; ``modes`` and ``noise_step_Nm``
            are then those of the three plants ``K``, ``K/(1 ± δ)``.
    """

    gains: Gains
    report: GainReport
    modes: tuple[Mode, ...]
    bandwidths_rad_s: tuple[float, float, float]
    damping_ratio_min: float
    margin: float
    evaluated: int = 0
    configurations: tuple[tuple[float, ...], ...] = field(default=())
    latency_cycles: int = LATENCY_CYCLES
    noise_step_Nm: float = 0.0
    noise_step_max_Nm: float = math.inf
    rate_caps: tuple[float, float] = (BETA_DT_MAX, MOTOR_RATE_DT_MAX)
    period_s: float = 1e-3
    stiffness_tolerance: float = 0.0

    @property
    def least_damped(self) -> Mode:
        """The least damped mode."""
        return self.modes[0]

    @property
    def slowest(self) -> Mode:
        """The mode of the longest time constant."""
        return max(self.modes, key=lambda m: m.time_constant_s)

    @property
    def ok(self) -> bool:
        """(34)/(62) hold and the least-damped mode of both loops reaches the bound (the noise: :attr:`noise_ok`)."""
        return self.report.ok and self.least_damped.damping_ratio >= self.damping_ratio_min

    @property
    def noise_ok(self) -> bool:
        """The noise figure is within its bound (on stiff SEAs (62) may not allow it: see docs/tuning.md)."""
        return self.noise_step_Nm <= self.noise_step_max_Nm


def _per_joint(values: np.ndarray) -> float | tuple[float, ...]:
    return float(values[0]) if np.allclose(values, values[0]) else tuple(float(v) for v in values)


def gains_from_bandwidths(
    robot: SEARobot,
    omega_theta: float,
    beta: float,
    omega_q: float,
    link_inertia: np.ndarray,
    margin: float = CONDITION_MARGIN,
    base: Gains | None = None,
) -> Gains:
    """The gains of the bandwidths ``ω_θ``, ``β`` and ``ω_q`` [rad/s] (module docstring).

    ``K_θ = B ω_θ``; ``α_θ`` meets (34) with ``margin``; ``K_e`` is the smallest (on a 2 % grid)
    that meets (62c) with ``margin``; ``K_q,i = ω_q · link_inertia_i``; ``α_q`` is ``base``'s.

    Args:
        link_inertia: ``min_q M_ii(q)`` per joint [kg·m²] (n,).
        base: Gains for everything not designed here (``L_*``, ``γ_p``, ``R``, ``κ``; default V-A).

    Raises:
        ConfigError: (62b) cannot hold with ``margin`` at that ``β`` (``β K_θ`` too small).
    """
    base = Gains() if base is None else base
    sea = robot.sea
    K, B = np.asarray(sea.K), np.asarray(sea.B)
    Dq = np.maximum(np.asarray(sea.D_q), 1e-9)
    K_theta = B * omega_theta
    b1 = 0.25 * float(np.max(K**2))
    alpha_theta = math.sqrt(margin * (1.0 + 1e-9) * b1 / float(np.min(K_theta * Dq)))
    a1 = alpha_theta**2 * float(np.min(K_theta * Dq))
    rhs3 = 0.25 * alpha_theta**2 * float(np.max(K_theta**2 * K**2))
    a2 = beta * float(np.min(K_theta))
    K_e = 1e-3
    # (62c) K_e (a2 − K_e/4)(a1 − b1) grows with K_e up to K_e = 2 a2; (62b) needs K_e ≤ 4 a2 / margin
    while K_e * (a2 - 0.25 * K_e) * (a1 - b1) < margin * rhs3:
        K_e *= 1.02
        if K_e > 4.0 * a2 / margin:
            raise ConfigError(f"(62) cannot hold with margin {margin} at beta {beta:.4g} 1/s, K_theta {K_theta}")
    K_q = np.maximum(omega_q * link_inertia, 1e-3)
    return base.replace(
        K_q=_per_joint(K_q),
        alpha_theta=alpha_theta,
        K_theta=_per_joint(K_theta),
        beta=beta,
        K_e=K_e,
    )


def link_inertias(robot: SEARobot, configurations: Sequence[np.ndarray]) -> np.ndarray:
    """``min over q of M_ii(q)`` per joint [kg·m²]."""
    data = robot.model.createData()
    diag = [np.diag(pin.crba(robot.model, data, robot.configuration(q))).copy() for q in configurations]
    return np.min(np.array(diag), axis=0)


#: The stiffness tolerance must be below this fraction (``K/(1 − δ)`` stays finite and within a factor 2 of ``K``).
STIFFNESS_TOLERANCE_MAX = 0.5


def check_stiffness_tolerance(value: float, key: str = "stiffness_tolerance") -> float:
    """``value`` as a float if it is a stiffness tolerance in [0, :data:`STIFFNESS_TOLERANCE_MAX`) (a fraction
    of ``K``), else a :class:`ConfigError` naming ``key`` (the argument, option or scenario key the user gave)."""
    if not 0.0 <= value < STIFFNESS_TOLERANCE_MAX:
        raise ConfigError(
            f"{key} = {value!r} must be in [0, {STIFFNESS_TOLERANCE_MAX:g}) (a fraction of the stiffness K)", key=key
        )
    return float(value)


def design_gains(
    robot: SEARobot,
    control_dt_s: float = 1e-3,
    *,
    damping_ratio_min: float = DAMPING_RATIO_MIN,
    margin: float = CONDITION_MARGIN,
    configurations: Sequence[np.ndarray] | None = None,
    base: Gains | None = None,
    latency_cycles: int = LATENCY_CYCLES,
    config_changes: dict[str, object] | None = None,
    noise: SensorNoise | None = None,
    noise_step_max_Nm: float = NOISE_STEP_MAX_NM,
    stiffness_tolerance: float = 0.0,
) -> TuningResult:
    """Search gains for ``robot`` at the control period ``control_dt_s`` [s] (module docstring).

    Every candidate is checked on two sampled loops per configuration, without command latency and with
    ``latency_cycles`` (the controller told it), with the measurement path of ``config_changes`` (e.g.
    ``{"link_velocity": "observer"}``). The motor level and observer are chosen first: the best damped
    (least-damped mode over both loops and the configurations) of those whose noise figure
    (:func:`noise_step_rms`, the stationary rms per-step ``|Δτ|`` from ``noise`` in the latency loop) is
    within :data:`NOISE_BUDGET_MOTOR_LEVEL` of ``noise_step_max_Nm``; if none is, the least noisy of those
    that reach ``damping_ratio_min``; else the best damped. Then the largest ``K_q`` and ``α_q`` that keep
    what that candidate reached. ``stiffness_tolerance`` ``δ`` ∈ [0, 0.5): the fraction by which ``robot.sea.K``
    may be off; every candidate is then also checked on the plants of stiffness ``K/(1 ± δ)`` (module
    docstring), which triples the cost of the search.

    Raises:
        ConfigError: a non-positive period, margin ≤ 1, a negative latency, a non-positive noise bound or a
            stiffness tolerance outside [0, 0.5).
    """
    if not (control_dt_s > 0 and math.isfinite(control_dt_s)):
        raise ConfigError(f"control_dt_s = {control_dt_s!r} must be > 0")
    if not margin > 1.0:
        raise ConfigError(f"margin = {margin!r} must be > 1")
    if not (isinstance(latency_cycles, int) and latency_cycles >= 0):
        raise ConfigError(f"latency_cycles = {latency_cycles!r} must be an integer >= 0")
    if not noise_step_max_Nm > 0.0:
        raise ConfigError(f"noise_step_max_Nm = {noise_step_max_Nm!r} must be > 0 N·m")
    check_stiffness_tolerance(stiffness_tolerance)
    qs = sample_configurations(robot) if configurations is None else list(configurations)
    inertia = link_inertias(robot, qs)
    T = control_dt_s
    K_hat = np.asarray(robot.sea.K, dtype=float)
    plants = [robot] + [
        robot.with_sea(robot.sea.replace(K=K_hat / (1.0 + d)))
        for d in ((stiffness_tolerance, -stiffness_tolerance) if stiffness_tolerance > 0.0 else ())
    ]
    stiffest = plants[-1]  # the conditions are met for it, and so for every stiffness of the range
    evaluated = 0
    Candidate = tuple[tuple[int, float], tuple[float, float, float], Gains, LoopFigures | None]

    # the motor level and observer get half the noise budget: the robot level gains take the rest
    budget = NOISE_BUDGET_MOTOR_LEVEL * noise_step_max_Nm

    def rank(fig: LoopFigures) -> tuple[int, float]:
        damping = fig.modes[0].damping_ratio
        if fig.noise_step_Nm <= budget:
            return 2, damping  # within the budget: the best damped
        if damping >= damping_ratio_min:
            return 1, -fig.noise_step_Nm  # over it but damped enough: the least noisy
        return 0, damping

    def judge(g: Gains, omegas: tuple[float, float, float]) -> Candidate:
        nonlocal evaluated
        evaluated += 1
        figs = [
            evaluate_gains(plant, g, T, qs, latency_cycles=latency_cycles, config_changes=config_changes, noise=noise)
            for plant in plants
        ]
        fig = figs[0] if len(figs) == 1 else _worst(figs)
        return rank(fig), omegas, g, fig

    def score(x_theta: float, x_beta: float, x_q: float) -> Candidate:
        omegas = (x_theta / T, x_beta / T, x_q / T)
        try:
            g = gains_from_bandwidths(stiffest, *omegas, inertia, margin, base)
        except ConfigError:
            return (-1, 0.0), omegas, Gains(), None
        return judge(g, omegas)

    # motor level and observer first, on a grid of ω T within the caps (ω_θ = K_θ/B)
    grid = [
        (x_t, x_b * BETA_DT_MAX)
        for x_t in (0.01, 0.02, 0.04, 0.08, 0.16, 0.3, MOTOR_RATE_DT_MAX)
        for x_b in (0.0625, 0.125, 0.25, 0.5, 0.75, 1.0)
    ]
    scored = [score(x_t, x_b, 0.005) for x_t, x_b in grid]
    best = max(scored, key=lambda c: c[0])
    if best[3] is None:
        raise ConfigError(f"no gains of the search grid meet (34)/(62) with margin {margin} for {robot.name}")
    x_t, x_b = best[1][0] * T, best[1][1] * T

    # then the robot level and last the task position gain α_q: the largest that keep what the motor
    # level and observer reached (both bounds if met; else 90 % of the damping and 110 % of the noise figure)
    def meets(fig: LoopFigures) -> bool:
        return fig.modes[0].damping_ratio >= damping_ratio_min and fig.noise_step_Nm <= noise_step_max_Nm

    def keeps(cand: Candidate, ref: Candidate) -> bool:
        c, r = cand[3], ref[3]
        if c is None or r is None:
            return False
        if meets(r):
            return meets(c)
        d_r = r.modes[0].damping_ratio
        return c.modes[0].damping_ratio >= min(damping_ratio_min, 0.9 * d_r) and c.noise_step_Nm <= max(
            noise_step_max_Nm, 1.1 * r.noise_step_Nm
        )

    first = best
    for x_q in (0.03, 0.015):
        cand = score(x_t, x_b, x_q)
        if keeps(cand, first):
            best = cand
            break
    else:
        if first[3] is not None and not meets(first[3]):
            cand = score(x_t, x_b, 0.002)
            if cand[3] is not None and meets(cand[3]):
                best = cand
    ref = best
    for alpha_q in (16.0, 8.0):
        if alpha_q <= best[2].alpha_q:
            break
        cand = judge(best[2].replace(alpha_q=alpha_q), best[1])
        if keeps(cand, ref):
            best = cand
            break
    _, omegas, g, fig = best
    assert fig is not None
    report = check_gains(g, stiffest.sea.K, robot.sea.D_q)
    return TuningResult(
        gains=g,
        report=report,
        modes=fig.modes,
        bandwidths_rad_s=omegas,
        damping_ratio_min=damping_ratio_min,
        margin=margin,
        evaluated=evaluated,
        configurations=tuple(tuple(float(x) for x in q) for q in qs),
        latency_cycles=latency_cycles,
        noise_step_Nm=fig.noise_step_Nm,
        noise_step_max_Nm=noise_step_max_Nm,
        rate_caps=(BETA_DT_MAX, MOTOR_RATE_DT_MAX),
        period_s=T,
        stiffness_tolerance=float(stiffness_tolerance),
    )


def _worst(figs: Sequence[LoopFigures]) -> LoopFigures:
    """One :class:`LoopFigures` of several plants: all their modes (least damped first), the largest noise figure."""
    key = lambda m: m.damping_ratio  # noqa: E731
    return LoopFigures(
        tuple(sorted((m for f in figs for m in f.modes), key=key)),
        tuple(sorted((m for f in figs for m in f.modes_latency), key=key)),
        max(f.noise_step_Nm for f in figs),
    )


_CACHE: dict[tuple[object, ...], TuningResult] = {}


def tuned_gains(
    robot: SEARobot,
    control_dt_s: float = 1e-3,
    *,
    base: Gains | None = None,
    center: np.ndarray | None = None,
    latency_cycles: int = LATENCY_CYCLES,
    link_velocity: str = "measured",
    stiffness_tolerance: float = 0.0,
) -> TuningResult:
    """:func:`design_gains` at :func:`sample_configurations` around ``center`` (default ``q0``) [rad],
    with ``latency_cycles`` of command latency checked, the ``link_velocity`` the controller will use and the
    ``stiffness_tolerance`` (fraction of ``K``), cached in memory per robot (model, task, ``center``), SEA, rate,
    latency, link velocity and tolerance."""
    sea = robot.sea
    base = Gains() if base is None else base
    center = np.asarray(robot.q0 if center is None else center, dtype=float)
    key = (
        robot.name,
        str(robot.urdf_path),
        robot.model.nq,
        tuple(robot.joint_names),
        robot.task,
        center.tobytes(),
        *(np.asarray(getattr(sea, f)).tobytes() for f in ("K", "B", "D_theta", "D_q", "tau_max")),
        float(control_dt_s),
        base,
        int(latency_cycles),
        str(link_velocity),
        float(stiffness_tolerance),
    )
    if key not in _CACHE:
        qs = sample_configurations(robot, center=center)
        _CACHE[key] = design_gains(
            robot,
            control_dt_s,
            base=base,
            configurations=qs,
            latency_cycles=latency_cycles,
            config_changes={"link_velocity": link_velocity},
            stiffness_tolerance=stiffness_tolerance,
        )
    return _CACHE[key]
