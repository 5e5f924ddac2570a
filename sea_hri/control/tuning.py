"""Gains designed for a robot: the sampled closed loop, its modes, and a gain search.

**Linearisation.** At a configuration ``q*`` at rest (motors at the static equilibrium
``θ* = q* + K⁻¹ g(q*)``, the task reference held at ``x(q*)``, ``w = 1``, adaptation frozen:
``L_q = L_θ = L_o = 0``), the discrete closed loop over one control period ``T`` is

``X_{k+1} = Φ X_k``,  ``X = (δq, δq', δθ, δθ', δθ^_d, δη, δζ)`` (7n),

where the plant part is the exact zero-order-hold discretisation of the elastic model (3)-(4)
linearised at ``q*`` (``M(q*) δq'' = K(δθ − δq) − D_q δq' − G δq``, ``G = ∂g/∂q``;
``B δθ'' = δτ − D_θ δθ' − K(δθ − δq)``), i.e. what the fixed-step plant converges to, and
the controller part is the *actual* :class:`~sea_hri.control.controller.HRIController`
(robot level (12)-(15), observer (49) and its forward-Euler update, the filtered ``θ^_d''``,
motor level (51)-(53)), finite-differenced (central, one control step per column) in its
measured plant state and in its own states ``θ^_d, η`` (observer) and ``ζ`` (filter).
An eigenvalue ``z`` of ``Φ`` is a mode ``s = ln(z)/T`` of frequency ``|s|/2π`` [Hz] and
damping ratio ``ζ = −Re(s)/|s|``; ``|z| < 1`` for every ``z`` is stability of the sampled loop.

**Gain search** (:func:`design_gains`). The gains follow from three rates [rad/s]: motor level
``K_θ = B ω_θ``; (34) with margin ``μ`` fixes ``α_θ = √(μ max K² / (4 min K_θ D_q))``; the observer
rate ``β``, with ``K_e`` the smallest that meets (62c) with margin ``μ`` ((62b) then holds too, or
the candidate is dropped); robot level ``K_q,i = ω_q min_q M_ii(q)``. A coarse grid over
``(ω_θ, β)`` in fractions of the Nyquist rate ``π/T`` (at a fixed ``ω_q``) keeps the candidate
whose least-damped mode over the sampled configurations is best damped; then the largest ``ω_q``,
and the largest ``α_q`` of 16, 8 1/s (else ``base``'s), that keep the damping bound
:data:`DAMPING_RATIO_MIN`. :attr:`TuningResult.ok` says whether the bound was reached.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.linalg import expm

from ..core.errors import ConfigError
from ..core.measurement import Measurement
from ..model.kinematics import TaskKinematics
from ..model.robot import SEARobot
from .controller import ControllerConfig, HRIController
from .gains import GainReport, Gains, check_gains
from .trajectory import Constant

__all__ = [
    "DAMPING_RATIO_MIN",
    "CONDITION_MARGIN",
    "Mode",
    "TuningResult",
    "closed_loop_matrix",
    "closed_loop_modes",
    "design_gains",
    "sample_configurations",
    "tuned_gains",
]

#: Smallest damping ratio the designed closed loop may have (see docs/tuning.md).
DAMPING_RATIO_MIN = 0.1
#: Margin ``μ`` of (34)/(62): every required condition holds as ``lhs ≥ μ·rhs``.
CONDITION_MARGIN = 2.0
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


def closed_loop_matrix(
    robot: SEARobot,
    gains: Gains,
    control_dt_s: float,
    q: np.ndarray,
    config_changes: dict[str, object] | None = None,
    step_rad: float = 1e-6,
) -> np.ndarray:
    """``Φ`` (7n×7n) of the sampled closed loop at configuration ``q`` (see the module docstring).

    Args:
        robot: The robot (its SEA parameters are the plant's; the controller reads ``K``, ``B``).
        gains: The gains (adaptation gains are set to 0: adaptation frozen).
        control_dt_s: Control period ``T`` [s].
        q: Configuration [rad] (n,).
        config_changes: Extra :class:`~sea_hri.control.controller.ControllerConfig` fields.
        step_rad: Central-difference step [rad, rad/s].
    """
    n = robot.n
    q = np.asarray(q, dtype=float)
    K = np.asarray(robot.sea.K)
    theta = robot.static_equilibrium_theta(q)
    Ad, Bd = _plant_maps(robot, q, control_dt_s)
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
    }
    changes.update(config_changes or {})
    if changes.get("link_velocity", "measured") != "measured" or changes.get("command_latency_cycles", 0):
        raise ConfigError("closed_loop_matrix covers link_velocity = 'measured' and no command latency only")
    ctl = HRIController(robot, Constant(kin.x.copy()), ControllerConfig(**changes))  # type: ignore[arg-type]
    zeros = np.zeros(n)
    fe = np.zeros(robot.m)

    def meas(y: np.ndarray) -> Measurement:
        qq, dq, th, dth = y[:n], y[n : 2 * n], y[2 * n : 3 * n], y[3 * n :]
        return Measurement(t=0.0, q=qq, dq=dq, theta=th, dtheta=dth, f_e=fe, tau_o=K * (th - qq))

    y0 = np.concatenate([q, zeros, theta, zeros])
    ctl.reset(meas(y0))
    obs, filt = ctl.observer, ctl.ddtheta
    c0 = np.concatenate([obs.theta_hat, obs.eta, filt._zeta])  # ζ: the filter's state (its only one)

    def step(X: np.ndarray) -> np.ndarray:
        y = y0 + X[: 4 * n]
        c = c0 + X[4 * n :]
        obs.theta_hat[:] = c[:n]
        obs.eta[:] = c[n : 2 * n]
        filt._zeta[:] = c[2 * n :]
        tau = np.array(ctl.step(meas(y)))
        out = np.empty(7 * n)
        out[: 4 * n] = Ad @ X[: 4 * n] + Bd @ tau
        out[4 * n : 5 * n] = obs.theta_hat - c0[:n]
        out[5 * n : 6 * n] = obs.eta - c0[n : 2 * n]
        out[6 * n :] = filt._zeta - c0[2 * n :]
        return out

    size = 7 * n
    Phi = np.zeros((size, size))
    for i in range(size):
        e = np.zeros(size)
        e[i] = step_rad
        Phi[:, i] = (step(e) - step(-e)) / (2.0 * step_rad)  # the equilibrium torque Bd τ* cancels
    return Phi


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
) -> list[Mode]:
    """Every mode of the sampled loop at each configuration, least damped first."""
    qs = sample_configurations(robot) if configurations is None else list(configurations)
    out: list[Mode] = []
    for i, q in enumerate(qs):
        out += modes_of(closed_loop_matrix(robot, gains, control_dt_s, q, config_changes), control_dt_s, i)
    return sorted(out, key=lambda m: m.damping_ratio)


@dataclass(frozen=True)
class TuningResult:
    """Result of :func:`design_gains`.

    Attributes:
        gains: The gains found. report: (34)/(39)/(62) for them.
        modes: Every mode over the sampled configurations, least damped first.
        bandwidths_rad_s: ``(ω_θ, ω_o, ω_q)`` of the gains found [rad/s].
        damping_ratio_min: The bound that was asked for.
        margin: The condition margin ``μ``.
        evaluated: Number of candidates evaluated.
    """

    gains: Gains
    report: GainReport
    modes: tuple[Mode, ...]
    bandwidths_rad_s: tuple[float, float, float]
    damping_ratio_min: float
    margin: float
    evaluated: int = 0
    configurations: tuple[tuple[float, ...], ...] = field(default=())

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
        """(34)/(62) hold and the least-damped mode reaches the bound."""
        return self.report.ok and self.least_damped.damping_ratio >= self.damping_ratio_min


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


def design_gains(
    robot: SEARobot,
    control_dt_s: float = 1e-3,
    *,
    damping_ratio_min: float = DAMPING_RATIO_MIN,
    margin: float = CONDITION_MARGIN,
    configurations: Sequence[np.ndarray] | None = None,
    base: Gains | None = None,
) -> TuningResult:
    """Search gains for ``robot`` at the control period ``control_dt_s`` [s] (module docstring).

    Raises:
        ConfigError: a non-positive period or margin ≤ 1.
    """
    if not (control_dt_s > 0 and math.isfinite(control_dt_s)):
        raise ConfigError(f"control_dt_s = {control_dt_s!r} must be > 0")
    if not margin > 1.0:
        raise ConfigError(f"margin = {margin!r} must be > 1")
    qs = sample_configurations(robot) if configurations is None else list(configurations)
    inertia = link_inertias(robot, qs)
    nyquist = math.pi / control_dt_s
    evaluated = 0

    def score(f_theta: float, f_beta: float, f_q: float) -> tuple[float, tuple[float, float, float], Gains, list[Mode]]:
        nonlocal evaluated
        omegas = (f_theta * nyquist, f_beta * nyquist, f_q * nyquist)
        try:
            g = gains_from_bandwidths(robot, *omegas, inertia, margin, base)
        except ConfigError:
            return -math.inf, omegas, Gains(), []
        evaluated += 1
        ms = closed_loop_modes(robot, g, control_dt_s, qs)
        return ms[0].damping_ratio, omegas, g, ms

    # motor level and observer first, on a grid of fractions of the Nyquist rate π/T
    grid = [(f_t, f_b) for f_t in (0.0125, 0.025, 0.05, 0.1) for f_b in (0.25, 0.3, 0.35, 0.4, 0.45, 0.5)]
    scored = [(score(f_t, f_b, 0.0016), f_t, f_b) for f_t, f_b in grid]
    best, f_t, f_b = max(scored, key=lambda c: c[0][0])
    if not best[3]:
        raise ConfigError(f"no gains of the search grid meet (34)/(62) with margin {margin} for {robot.name}")
    # then the robot level: the largest K_q that keeps the bound (else the best damped)
    for f_q in (0.01, 0.005, 0.0006):
        cand = score(f_t, f_b, f_q)
        faster = cand[0] >= damping_ratio_min and cand[1][2] > best[1][2]
        if faster or (best[0] < damping_ratio_min and cand[0] > best[0]):
            best = cand
    # last the task position gain α_q: the largest of 16, 8 1/s that keeps the bound (else base's)
    if best[0] >= damping_ratio_min:
        for alpha_q in (16.0, 8.0):
            if alpha_q <= best[2].alpha_q:
                break
            evaluated += 1
            g = best[2].replace(alpha_q=alpha_q)
            ms = closed_loop_modes(robot, g, control_dt_s, qs)
            if ms[0].damping_ratio >= damping_ratio_min:
                best = (ms[0].damping_ratio, best[1], g, ms)
                break
    _, omegas, g, ms = best
    report = check_gains(g, robot.sea.K, robot.sea.D_q)
    return TuningResult(
        gains=g,
        report=report,
        modes=tuple(ms),
        bandwidths_rad_s=omegas,
        damping_ratio_min=damping_ratio_min,
        margin=margin,
        evaluated=evaluated,
        configurations=tuple(tuple(float(x) for x in q) for q in qs),
    )


_CACHE: dict[tuple[object, ...], TuningResult] = {}


def tuned_gains(
    robot: SEARobot, control_dt_s: float = 1e-3, *, base: Gains | None = None, center: np.ndarray | None = None
) -> TuningResult:
    """:func:`design_gains` at :func:`sample_configurations` around ``center`` (default ``q0``) [rad],
    cached in memory per robot (model, task, ``center``), SEA and rate."""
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
    )
    if key not in _CACHE:
        qs = sample_configurations(robot, center=center)
        _CACHE[key] = design_gains(robot, control_dt_s, base=base, configurations=qs)
    return _CACHE[key]
