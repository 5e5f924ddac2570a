"""Baselines the paper compares against, as :class:`Controller` implementations.

Both switch *hard* between a robot-in-charge law and a human-in-charge law on the same intent
measure as the proposed controller, with the region of (9)/(65):

``h = ‖ζ‖² − R²``,  mode ``w = 1`` (robot in charge) if ``h ≤ 0``, else ``w = 0``,

``ζ = f_e`` (intent ``"force"``) or ``ζ = τ_o = K (θ − q)`` (intent ``"tau_o"``). There is no
smooth band: that is the point of the comparison.

* :class:`ImpedanceSwitchController` (Fig. 9, the online adjustment of the desired impedance of
  adaptive impedance control): a task-space impedance
  ``f = −K_d Δx − D_d Δx'``, ``Δx = x − x_d``, ``Δx' = J q' − x_d'``,
  with ``(K_d, D_d)`` high for ``w = 1`` and low for ``w = 0``.
* :class:`HardSwitchController` (Fig. 14, after Kikuuwe et al., T-RO 2010): a proxy-based
  sliding-mode controller (PSMC) for ``w = 1``, a pure damping controller ``f = −D_c x'``
  for ``w = 0``.

Both turn the task-space force into a link torque with gravity compensation,
``τ_l = Jᵀ f + ĝ(q)``, ``ĝ = c_g g(q)`` (``c_g`` the fraction of the true inertial parameters
the controller believes in: the gravity is linear in them), then into the desired motor position
of a series elastic actuator, ``θ_d = q + K⁻¹ τ_l`` (so that ``K(θ_d − q) = τ_l``), tracked by
the motor level of (26) without the adaptive and inertial feed-forward:

``τ = K (θ − q) − K_θ [(θ' − θ_d'^f) + α_θ (θ − θ_d)]``, clipped at ``±tau_max`` (``saturate``),

with ``θ_d'^f`` the derivative of ``θ_d`` through the filter ``N s / (s + N)``. For a joint task
(``x = q``, ``J = I``) every "task" quantity is a joint quantity: read N·m/rad, N·m·s/rad, N·m in
place of N/m, N·s/m, N. The baselines have no observer: ``e_o`` is logged as zeros.

Proxy-based sliding-mode control, per task coordinate, discretized implicitly (backward Euler)
with the control period ``T``: a massless proxy ``p`` is coupled to ``x`` by a PID,
``f = K_p (p − x) + K_i ∫(p − x) + K_d (p' − x')``, and driven by
``f ∈ F·SGN(σ)``, ``σ = (x_d − p) + H (x_d' − p')``. With ``a`` the integral,
``f_k = α p_k + c_k``, ``α = K_p + K_i T + K_d / T``,
``c_k = −(K_p + K_i T) x_k + K_i a_{k−1} − (K_d/T) p_{k−1} − K_d x_k'``;
the proxy on the sliding surface, ``p* = (x_d + H x_d' + (H/T) p_{k−1}) / (1 + H/T)``, is taken
when ``|α p* + c_k| ≤ F``; otherwise ``f_k = F sgn(α p* + c_k)`` and ``p_k = (f_k − c_k)/α``.
When control returns to the PSMC (w: 0 → 1) the proxy restarts at ``p = x``, ``a = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..core.errors import ConfigError
from ..core.measurement import Measurement
from ..core.validation import positive
from ..model.kinematics import TaskKinematics
from ..model.robot import SEARobot
from .trajectory import Trajectory

INTENT_MEASURES = ("force", "tau_o")


@dataclass(frozen=True)
class SwitchCommon:
    """What both baselines share (SI units).

    Attributes:
        intent: ``"force"`` (``ζ = f_e`` [N]) or ``"tau_o"`` (``ζ = τ_o`` [N·m]).
        R: Radius of the region (9)/(65) [N or N·m], ≥ 0.
        alpha_theta_per_s: Motor-level ``α_θ`` [1/s], > 0.
        K_theta_Nms_per_rad: Motor-level ``K_θ`` [N·m·s/rad], > 0.
        gravity_scale: ``c_g``: ``ĝ = c_g g(q)`` (1: exact gravity compensation), ≥ 0.
        derivative_filter_rad_s: Bandwidth ``N`` of the filtered derivative of ``θ_d`` [rad/s], > 0.
        control_dt_s: Control period ``T`` [s], > 0.
        saturate: Clip ``τ`` at the robot's motor torque limits ``tau_max`` (as the proposed
            controller does by default), so that both face the same motor.
        key: Dotted key prefix for error messages.
    """

    intent: str = "force"
    R: float = 2.0
    alpha_theta_per_s: float = 4.0
    K_theta_Nms_per_rad: float = 20.0
    gravity_scale: float = 1.0
    derivative_filter_rad_s: float = 50.0
    control_dt_s: float = 1e-3
    saturate: bool = True
    key: str = field(default="controller", compare=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.saturate, bool):
            raise ConfigError(f"{self.key}.saturate must be true or false, got {self.saturate!r}")
        if self.intent not in INTENT_MEASURES:
            raise ConfigError(f"{self.key}.intent must be one of {INTENT_MEASURES}, got {self.intent!r}")
        positive(f"{self.key}.R", self.R, allow_zero=True)
        positive(f"{self.key}.alpha_theta_per_s", self.alpha_theta_per_s)
        positive(f"{self.key}.K_theta_Nms_per_rad", self.K_theta_Nms_per_rad)
        positive(f"{self.key}.gravity_scale", self.gravity_scale, allow_zero=True)
        positive(f"{self.key}.derivative_filter_rad_s", self.derivative_filter_rad_s)
        positive(f"{self.key}.control_dt_s", self.control_dt_s)


@dataclass(frozen=True)
class ImpedanceSwitchConfig:
    """Fig. 9: desired impedance, high for ``w = 1``, low for ``w = 0`` (task units, see module doc).

    Attributes:
        stiffness_high_N_per_m: ``K_d`` when the robot is in charge [N/m], ≥ 0.
        damping_high_Ns_per_m: ``D_d`` when the robot is in charge [N·s/m], ≥ 0.
        stiffness_low_N_per_m: ``K_d`` when the human is in charge [N/m], ≥ 0.
        damping_low_Ns_per_m: ``D_d`` when the human is in charge [N·s/m], ≥ 0.
    """

    stiffness_high_N_per_m: float = 200.0
    damping_high_Ns_per_m: float = 30.0
    stiffness_low_N_per_m: float = 0.0
    damping_low_Ns_per_m: float = 3.0
    key: str = field(default="controller.impedance_switch", compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in (
            "stiffness_high_N_per_m",
            "damping_high_Ns_per_m",
            "stiffness_low_N_per_m",
            "damping_low_Ns_per_m",
        ):
            positive(f"{self.key}.{name}", getattr(self, name), allow_zero=True)


@dataclass(frozen=True)
class HardSwitchConfig:
    """Fig. 14: PSMC for ``w = 1``, damping for ``w = 0`` (task units, see module doc).

    Attributes:
        proxy_stiffness_N_per_m: Coupling ``K_p`` [N/m], > 0.
        proxy_integral_N_per_ms: Coupling ``K_i`` [N/(m·s)], ≥ 0.
        proxy_damping_Ns_per_m: Coupling ``K_d`` [N·s/m], ≥ 0.
        proxy_time_constant_s: Sliding-surface time constant ``H`` [s], > 0.
        proxy_force_limit_N: Proxy force bound ``F`` [N], > 0.
        damping_Ns_per_m: Damping ``D_c`` of the human-in-charge controller [N·s/m], ≥ 0.
    """

    proxy_stiffness_N_per_m: float = 400.0
    proxy_integral_N_per_ms: float = 100.0
    proxy_damping_Ns_per_m: float = 20.0
    proxy_time_constant_s: float = 0.1
    proxy_force_limit_N: float = 20.0
    damping_Ns_per_m: float = 3.0
    key: str = field(default="controller.hard_switch", compare=False, repr=False)

    def __post_init__(self) -> None:
        positive(f"{self.key}.proxy_stiffness_N_per_m", self.proxy_stiffness_N_per_m)
        positive(f"{self.key}.proxy_integral_N_per_ms", self.proxy_integral_N_per_ms, allow_zero=True)
        positive(f"{self.key}.proxy_damping_Ns_per_m", self.proxy_damping_Ns_per_m, allow_zero=True)
        positive(f"{self.key}.proxy_time_constant_s", self.proxy_time_constant_s)
        positive(f"{self.key}.proxy_force_limit_N", self.proxy_force_limit_N)
        positive(f"{self.key}.damping_Ns_per_m", self.damping_Ns_per_m, allow_zero=True)


class _SwitchedSEAController:
    """Shared machinery: intent switch, ``τ_l → θ_d`` and the motor level."""

    def __init__(self, robot: SEARobot, trajectory: Trajectory, common: SwitchCommon) -> None:
        if trajectory.m != robot.m:
            raise ConfigError(f"trajectory has dimension {trajectory.m}, the task of {robot.name!r} has {robot.m}")
        self.robot = robot
        self.trajectory = trajectory
        self.common = common
        self.kin = TaskKinematics(robot)
        self._data = robot.model.createData()
        n, m = robot.n, robot.m
        self.K = np.array(robot.sea.K)
        self._tau_max = np.array(robot.sea.tau_max)
        self._K_inv = 1.0 / self.K
        self._theta_d = np.zeros(n)
        self._theta_d_f = np.zeros(n)  # filter state: low-passed θ_d
        self._dtheta_d = np.zeros(n)
        self._previous = np.zeros(n)
        #: exact discretization of the low-pass state of N s/(s+N) over one control period
        self._filter_a = 1.0 - math.exp(-common.derivative_filter_rad_s * common.control_dt_s)
        self._signals: dict[str, np.ndarray | float] = {
            "w": 1.0,
            "x": np.zeros(m),
            "x_d": np.zeros(m),
            "theta_d": np.zeros(n),
            "theta_d_hat": np.zeros(n),
            "e_o": np.zeros(n),
            "s_q": np.zeros(n),
            "tau_link": np.zeros(n),
            "h": 0.0,
        }
        self._w = 1

    # -- Controller protocol -------------------------------------------------------------------
    @property
    def signals(self) -> Mapping[str, np.ndarray | float]:
        """Last step's signals: ``w`` (0/1), ``x``, ``x_d``, ``theta_d``, ``theta_d_hat`` (= θ_d),
        ``e_o`` (zeros: no observer), ``s_q`` (the joint velocity ``q'``: the baselines have no
        reference velocity), ``tau_link`` (``τ_l``) and ``h`` (the region function)."""
        return self._signals

    def reset(self, measurement: Measurement) -> None:
        """Start from ``measurement``: ``θ_d`` filter at its current value, mode from the intent."""
        measurement.validate(self.robot.n)
        self._w = self._mode(measurement)
        self._reset_law(measurement)
        tau_l = self._link_torque(measurement, self._w)
        self._theta_d[:] = measurement.q + self._K_inv * tau_l
        self._theta_d_f[:] = self._theta_d
        self._dtheta_d[:] = 0.0

    def step(self, measurement: Measurement) -> np.ndarray:
        """Motor torque ``τ`` [N·m], shape ``(n,)``, for one control period."""
        c = self.common
        w = self._mode(measurement)
        if w == 1 and self._w == 0:
            self._reset_law(measurement)
        self._w = w
        tau_l = self._link_torque(measurement, w)
        q, theta, dtheta = measurement.q, measurement.theta, measurement.dtheta
        np.multiply(self._K_inv, tau_l, out=self._theta_d)
        self._theta_d += q
        # filtered derivative N s/(s+N): low-pass state θ_f, derivative (θ_f,k − θ_f,k−1)/T
        self._previous[:] = self._theta_d_f
        self._theta_d_f += self._filter_a * (self._theta_d - self._theta_d_f)
        np.subtract(self._theta_d_f, self._previous, out=self._dtheta_d)
        self._dtheta_d /= c.control_dt_s
        tau = self.K * (theta - q) - c.K_theta_Nms_per_rad * (
            (dtheta - self._dtheta_d) + c.alpha_theta_per_s * (theta - self._theta_d)
        )
        if c.saturate:
            np.clip(tau, -self._tau_max, self._tau_max, out=tau)
        s = self._signals
        s["w"] = float(w)
        s["theta_d"] = self._theta_d.copy()
        s["theta_d_hat"] = self._theta_d.copy()
        s["tau_link"] = tau_l.copy()
        s["s_q"] = np.array(measurement.dq, dtype=float)
        return tau

    # -- pieces --------------------------------------------------------------------------------
    def _mode(self, measurement: Measurement) -> int:
        """``1`` if ``h(ζ) = ‖ζ‖² − R² ≤ 0`` else ``0``."""
        if self.common.intent == "force":
            zeta = measurement.f_e
            if zeta is None:
                raise ConfigError(f"{self.common.key}.intent = 'force' needs a force measurement (f_e is None)")
        else:
            zeta = measurement.tau_o if measurement.tau_o is not None else self.K * (measurement.theta - measurement.q)
        h = float(np.dot(zeta, zeta)) - self.common.R**2
        self._signals["h"] = h
        return 1 if h <= 0.0 else 0

    def _gravity(self, q: np.ndarray) -> np.ndarray:
        if self.common.gravity_scale == 0.0:
            return np.zeros(self.robot.n)
        g = pin.computeGeneralizedGravity(self.robot.model, self._data, self.robot.configuration(q))
        return self.common.gravity_scale * g

    def _task_errors(self, measurement: Measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``x, x', x_d, x_d'`` (task units), updating ``self.kin``."""
        self.kin.update(measurement.q, measurement.dq)
        x_d, dx_d, _ = self.trajectory.evaluate(measurement.t)
        dx = self.kin.J @ measurement.dq
        self._signals["x"] = self.kin.x.copy()
        self._signals["x_d"] = np.array(x_d, dtype=float)
        return self.kin.x, dx, np.asarray(x_d, dtype=float), np.asarray(dx_d, dtype=float)

    def _reset_law(self, measurement: Measurement) -> None:  # pragma: no cover - overridden
        pass

    def _link_torque(self, measurement: Measurement, w: int) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError


class ImpedanceSwitchController(_SwitchedSEAController):
    """Fig. 9 baseline: task-space impedance whose (stiffness, damping) switch online with the mode.

    Args:
        robot: The SEA robot.
        trajectory: Desired task trajectory ``x_d(t)``.
        common: Intent switch, motor level, gravity estimate, control period.
        config: The two impedances.
    """

    def __init__(
        self,
        robot: SEARobot,
        trajectory: Trajectory,
        common: SwitchCommon,
        config: ImpedanceSwitchConfig = ImpedanceSwitchConfig(),
    ) -> None:
        super().__init__(robot, trajectory, common)
        self.config = config

    def _link_torque(self, measurement: Measurement, w: int) -> np.ndarray:
        cfg = self.config
        x, dx, x_d, dx_d = self._task_errors(measurement)
        if w == 1:
            k, d = cfg.stiffness_high_N_per_m, cfg.damping_high_Ns_per_m
        else:
            k, d = cfg.stiffness_low_N_per_m, cfg.damping_low_Ns_per_m
        f = -k * (x - x_d) - d * (dx - dx_d)
        return self.kin.J.T @ f + self._gravity(measurement.q)


class HardSwitchController(_SwitchedSEAController):
    """Fig. 14 baseline: proxy-based sliding-mode control (``w = 1``) hard-switched with damping (``w = 0``).

    Args:
        robot: The SEA robot.
        trajectory: Desired task trajectory ``x_d(t)``.
        common: Intent switch, motor level, gravity estimate, control period.
        config: PSMC and damping gains.

    Attributes:
        proxy: Proxy position ``p`` (task units), shape ``(m,)``.
    """

    def __init__(
        self,
        robot: SEARobot,
        trajectory: Trajectory,
        common: SwitchCommon,
        config: HardSwitchConfig = HardSwitchConfig(),
    ) -> None:
        super().__init__(robot, trajectory, common)
        self.config = config
        m = robot.m
        self.proxy = np.zeros(m)
        self._integral = np.zeros(m)

    def _reset_law(self, measurement: Measurement) -> None:
        self.kin.update(measurement.q, measurement.dq)
        self.proxy[:] = self.kin.x
        self._integral[:] = 0.0

    def psmc_force(self, x: np.ndarray, dx: np.ndarray, x_d: np.ndarray, dx_d: np.ndarray) -> np.ndarray:
        """One implicit PSMC step (module doc); updates the proxy and the integral; returns ``f`` (m,)."""
        cfg, T = self.config, self.common.control_dt_s
        Kp, Ki, Kd = cfg.proxy_stiffness_N_per_m, cfg.proxy_integral_N_per_ms, cfg.proxy_damping_Ns_per_m
        H, F = cfg.proxy_time_constant_s, cfg.proxy_force_limit_N
        alpha = Kp + Ki * T + Kd / T
        p_prev = self.proxy
        c = -(Kp + Ki * T) * x + Ki * self._integral - (Kd / T) * p_prev - Kd * dx
        p_star = (x_d + H * dx_d + (H / T) * p_prev) / (1.0 + H / T)
        f_star = alpha * p_star + c
        f = np.clip(f_star, -F, F)
        p = np.where(np.abs(f_star) <= F, p_star, (f - c) / alpha)
        self._integral += T * (p - x)
        self.proxy[:] = p
        return f

    def _link_torque(self, measurement: Measurement, w: int) -> np.ndarray:
        x, dx, x_d, dx_d = self._task_errors(measurement)
        if w == 1:
            f = self.psmc_force(x, dx, x_d, dx_d)
        else:
            f = -self.config.damping_Ns_per_m * dx
        return self.kin.J.T @ f + self._gravity(measurement.q)
