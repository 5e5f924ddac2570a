"""The adaptive human-robot interaction controller: Measurement in, motor torque out.

One control step (:meth:`HRIController.step`), for ``n`` joints and ``m`` task coordinates:

1. task kinematics ``x, J, J'`` at the measured ``q, q'``;
2. intent and weight (9)-(10) from ``f_e`` (intent ``"force"``), ``τ_o = K(θ − q)``
   (intent ``"tau_o"``, (65)) or the external torque ``τ^_ext`` estimated from ``τ_o`` by the
   momentum observer (intent ``"tau_ext"``, :mod:`sea_hri.control.momentum_observer`); then
   time shaping into the feedback weight ``w`` (of ``w K_q s_q``) and the reference weight
   ``w_ref`` (of ``q'_r``), with exact derivatives, and the re-planned reference
   ``x_ref = x_d + o`` (:mod:`sea_hri.control.engagement`); the spring stiffness ``K^`` fitted
   to the measured ``τ_o`` (:mod:`sea_hri.control.stiffness`);
3. robot level (11)-(15): ``q'_r, q''_r, s_q, θ_d`` (:mod:`sea_hri.control.robot_level`);
4. observer (49): ``θ^_d, θ^_d'``, and a well-posed ``θ^_d''`` (:mod:`sea_hri.control.observer`);
5. motor level (51)-(53): ``τ`` (:mod:`sea_hri.control.motor_level`), saturated at the
   torque limit ``τ_max`` of the robot's SEAs;
6. adaptation (16), (54) (skipped while saturated), observer integration (49)-(50) with the
   applied torque.

The controller owns all its state, never imports the simulator, and is reset from a
measurement. It knows the robot's kinematics, nominal inertial parameters (the URDF), and
the SEA's ``K`` and ``B``; ``D_q`` and ``D_θ`` are not used (only a lower bound of ``D_q``
given in the config, for the gain conditions).

Example (the paper's two-link scenario, section V-A)::

    import numpy as np
    from sea_hri import load_robot
    from sea_hri.control import ControllerConfig, HRIController
    from sea_hri.interaction.human import paper_push
    from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
    from sea_hri.sim.simulation import simulate
    from sea_hri.control.trajectory import paper_circle

    robot = load_robot("two_link")                  # D_q = 2.5 meets (62) with the paper gains
    plant = ElasticJointPlant(robot, PlantConfig())  # RK4 at 0.1 ms, control at 1 kHz
    m0 = plant.reset(np.array([0.777096, 1.057314]))  # x = (0.19, 0.7) m, elbow q2 > 0
    ctl = HRIController(robot, paper_circle(), ControllerConfig())  # paper gains, safe re-engagement
    log = simulate(plant, ctl, paper_push(), 18.0, measurement=m0)
    print(np.abs(log.tau).max(), np.linalg.norm(log.x[-1] - log.x_d[-1]))
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import ConfigError, GainConditionError, MeasurementError
from ..core.measurement import Measurement
from ..core.validation import integer, positive
from ..model.kinematics import TaskKinematics
from ..model.regressor import Regressors, parameter_scales, true_parameters
from ..model.robot import SEARobot
from .engagement import EngagementConfig, ReferenceOffset, WeightShaper
from .gains import GainReport, Gains, check_gains
from .memory import RegressorMemory
from .momentum_observer import MomentumObserver
from .motor_level import MotorLevel
from .observer import DERIVATIVE_MODES, DesiredInputObserver, FilteredDerivative
from .robot_level import RobotLevel
from .stiffness import StiffnessEstimator
from .trajectory import Trajectory
from .velocity_observer import LinkVelocityObserver, estimated_model
from .weight import WeightFactor

INTENTS = ("force", "tau_o", "tau_ext")
W_FILTERS = ("second_order", "none")
ADAPTATION_METRICS = ("relative", "uniform")
LINK_VELOCITIES = ("measured", "observer")
E_P_SIGNS = ("corrected", "printed")


_OFFSET_MODES = {"capture": 0.0, "return": 1.0, "engaged": 2.0}  # the "offset_mode" signal


@dataclass(frozen=True)
class ControllerConfig:
    """Configuration of :class:`HRIController` (SI units). Defaults: the paper's V-A setup.

    Attributes:
        gains: :class:`Gains` (default: paper V-A gains).
        control_dt_s: Control period [s] (1 kHz in the paper's simulation).
        intent: ``"force"`` (``f_e`` from a force sensor), ``"tau_o"`` (the raw ``τ_o = K(θ−q)``
            of (65): it carries gravity and dynamics, fit for the paper's one-joint V-B only) or
            ``"tau_ext"`` (``τ^_ext`` of the momentum observer driven by ``τ_o``: no force
            sensor, any arm; estimated with ``ψ^_q``, one control period late).
        momentum_observer_bandwidth_rad_s: ``K_O`` of that observer [rad/s] (time constant
            ``1/K_O``; intent ``"tau_ext"`` only).
        safe_reengagement: Re-planned reference and slow weight rise (see
            :mod:`~sea_hri.control.engagement`); False runs the printed law's reference.
        engagement: :class:`EngagementConfig`.
        w_filter: ``"second_order"`` (shaped ``w``, exact ``w'``) or ``"none"`` (printed law:
            ``w`` raw, ``w'`` a backward difference).
        theta_d_ddot: ``"filtered"`` | ``"none"`` | ``"backward_difference"`` (printed, diverges).
        theta_d_ddot_bandwidth_rad_s: ``N`` of the filtered derivative [rad/s].
        pinv_damping: ``λ`` of the damped pseudoinverse [task unit].
        pinv_singular_threshold: ``ε`` [task unit]: below a smallest singular value of about
            ``ε`` the pseudoinverse gains damping, up to ``pinv_singular_damping`` at the
            singularity (:func:`~sea_hri.control.robot_level.singular_damping`; 0: off).
        pinv_singular_damping: ``λ_s,max`` [task unit].
        null_space_gain_per_s: ``k_n`` of the posture term [1/s] (redundant arms only).
        q_rest: Posture of the null-space term [rad] (default: ``q`` at reset).
        regressor_filter_rad_s: ``λ`` of the filtered regressor (7) [rad/s].
        composite_adaptation: Use the prediction-error term of (16).
        adaptation_metric: ``"relative"``: the gain of parameter ``j`` is ``L_q σ_j²`` with
            ``σ_j`` its class scale from ``ψ^_q(0)`` (:func:`sea_hri.model.regressor.parameter_scales`),
            so ``L_q`` is dimensionless and every parameter moves by the same fraction of its
            size; ``"uniform"``: ``L_q`` as given, in each parameter's own units (the paper).
        composite_memory_s: ``T`` [s] of the composite-learning memory
            (:class:`~sea_hri.control.memory.RegressorMemory`: the prediction errors of every sample
            of the last ``~T`` seconds, at the current estimate, drive (16)); 0: off (the paper's term only).
        composite_memory_rate_per_s: ``γ_m`` [1/s], the rate of that term in well-excited directions.
        composite_memory_every: Solve that term every this many control steps.
        composite_every: Evaluate the filtered regressor ``W_q`` and the prediction-error term
            every this many control steps (1: every step; 4 cuts the cost of the composite term
            by 4 on average, the term weighted ×4 and the filter sampled at 4 dt).
        robust_adaptation: Scale the tracking term of (16) by ``w`` (see robot_level).
        leakage_per_s: ``σ`` of the leakage of ``ψ^_q`` towards ``ψ^_q(0)`` [1/s].
        saturate: Clip ``τ`` at the robot's ``tau_max`` and freeze adaptation meanwhile.
        e_p_sign: ``"corrected"``: ``e_p = W_q ψ^_q − F[τ]`` (predicted minus measured, the sign
            that gives (23)); ``"printed"``: the paper's ``F[τ] − W_q ψ^_q``, which destabilizes.
        projection: Clip the friction estimates of ``ψ^_q``, ``ψ^_θ``, ``ψ^_o`` at ``≥ 0``.
        psi_theta_max_Nms_per_rad: Upper bound of the motor-friction estimate ``ψ^_θ`` [N·m·s/rad]
            (scalar or (n,); None: none), applied with ``projection``.
        friction_columns: Adapt ``D_q`` through the friction columns of ``Y_q`` (False: no
            friction in the link model, as the paper's 5-parameter ``ψ_q``: those entries of
            ``ψ^_q`` are 0 and not adapted).
        freeze_when_saturated: Freeze (16) and (54) while ``τ`` is clipped at ``τ_max``.
        link_velocity: ``"measured"``: ``q'`` of the measurement; ``"observer"``: ``q'`` from
            :class:`~sea_hri.control.velocity_observer.LinkVelocityObserver` (the joint angle
            and the spring torque, with the inertia of ``ψ^_q(0)``), for sensors whose ``q'``
            is a differentiated potentiometer.
        link_velocity_bandwidth_rad_s: ``ω_o`` of that observer [rad/s].
        command_latency_cycles: Control periods between the command and the torque acting
            (0: the simulator; 1: a CiA 402 drive in CST mode, see
            :mod:`sea_hri.core.protocols`). The observer (49) integrates the motor model with
            the torque that acts over the coming period, ``τ_{k−L}``, not the one just sent.
        D_q_lower_bound: Lower bound of the link friction [N·m·s/rad] (scalar or (n,)), used
            by the gain conditions; the controller does not read the robot's ``D_q``.
            Default 2.5, the shipped two_link value: set it for another robot.
        stiffness_estimation: Estimate each spring's ``K`` online from the measured ``τ_o`` and
            ``θ − q`` (:class:`~sea_hri.control.stiffness.StiffnessEstimator`) and use it in (15);
            only from measurements that carry ``τ_o``. False: the robot's configured ``K`` throughout.
        stiffness_time_constant_s: ``T``, the memory of that fit [s].
        stiffness_floor_deflection_rad: ``δ_f`` [rad]: below it the fit returns to the configured ``K``.
        stiffness_ratio: ``r``: the estimate stays within ``[K/r, r K]`` of the configured ``K``.
        allow_unstable_gains: Build even if (34)/(62) fail.
        validate_measurements: Check shapes and finiteness of every measurement.
    """

    gains: Gains = field(default_factory=Gains)
    control_dt_s: float = 1e-3
    intent: str = "force"
    momentum_observer_bandwidth_rad_s: float = 50.0
    safe_reengagement: bool = True
    engagement: EngagementConfig = field(default_factory=EngagementConfig)
    w_filter: str = "second_order"
    theta_d_ddot: str = "filtered"
    theta_d_ddot_bandwidth_rad_s: float = 5.0
    pinv_damping: float = 1e-3
    pinv_singular_threshold: float = 0.15
    pinv_singular_damping: float = 0.15
    null_space_gain_per_s: float = 1.0
    q_rest: tuple[float, ...] | None = None
    regressor_filter_rad_s: float = 10.0
    composite_adaptation: bool = True
    adaptation_metric: str = "relative"
    composite_every: int = 1
    composite_memory_s: float = 0.0
    composite_memory_rate_per_s: float = 2.0
    composite_memory_every: int = 10
    robust_adaptation: bool = True
    leakage_per_s: float = 0.0
    saturate: bool = True
    command_latency_cycles: int = 0
    link_velocity: str = "measured"
    e_p_sign: str = "corrected"
    projection: bool = True
    psi_theta_max_Nms_per_rad: float | tuple[float, ...] | None = None
    friction_columns: bool = True
    freeze_when_saturated: bool = True
    link_velocity_bandwidth_rad_s: float = 50.0
    D_q_lower_bound: float | tuple[float, ...] = 2.5
    stiffness_estimation: bool = True
    stiffness_time_constant_s: float = 0.5
    stiffness_floor_deflection_rad: float = 1e-3
    stiffness_ratio: float = 2.0
    allow_unstable_gains: bool = False
    validate_measurements: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.gains, Gains):
            raise ConfigError(f"controller gains must be a Gains, got {type(self.gains).__name__}")
        if not isinstance(self.engagement, EngagementConfig):
            raise ConfigError("controller engagement must be an EngagementConfig")
        positive("controller control_dt_s", self.control_dt_s)
        if self.intent not in INTENTS:
            raise ConfigError(f"controller intent = {self.intent!r}; known: {INTENTS}")
        if self.w_filter not in W_FILTERS:
            raise ConfigError(f"controller w_filter = {self.w_filter!r}; known: {W_FILTERS}")
        if self.adaptation_metric not in ADAPTATION_METRICS:
            raise ConfigError(f"controller adaptation_metric = {self.adaptation_metric!r}; known: {ADAPTATION_METRICS}")
        if self.theta_d_ddot not in DERIVATIVE_MODES:
            raise ConfigError(f"controller theta_d_ddot = {self.theta_d_ddot!r}; known: {DERIVATIVE_MODES}")
        positive("controller theta_d_ddot_bandwidth_rad_s", self.theta_d_ddot_bandwidth_rad_s)
        positive("controller momentum_observer_bandwidth_rad_s", self.momentum_observer_bandwidth_rad_s)
        positive("controller pinv_damping", self.pinv_damping, allow_zero=True)
        positive("controller pinv_singular_threshold", self.pinv_singular_threshold, allow_zero=True)
        positive("controller pinv_singular_damping", self.pinv_singular_damping, allow_zero=True)
        positive("controller null_space_gain_per_s", self.null_space_gain_per_s, allow_zero=True)
        positive("controller regressor_filter_rad_s", self.regressor_filter_rad_s)
        positive("controller leakage_per_s", self.leakage_per_s, allow_zero=True)
        if (
            isinstance(self.composite_every, bool)
            or not isinstance(self.composite_every, int)
            or self.composite_every < 1
        ):
            raise ConfigError(f"controller composite_every = {self.composite_every!r} must be an integer >= 1")
        for name in (
            "safe_reengagement",
            "composite_adaptation",
            "robust_adaptation",
            "saturate",
            "projection",
            "friction_columns",
            "freeze_when_saturated",
            "stiffness_estimation",
            "allow_unstable_gains",
            "validate_measurements",
        ):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"controller {name} = {getattr(self, name)!r} must be True or False")
        if self.link_velocity not in LINK_VELOCITIES:
            raise ConfigError(f"controller link_velocity = {self.link_velocity!r}; known: {LINK_VELOCITIES}")
        if self.e_p_sign not in E_P_SIGNS:
            raise ConfigError(f"controller e_p_sign = {self.e_p_sign!r}; known: {E_P_SIGNS}")
        positive("controller link_velocity_bandwidth_rad_s", self.link_velocity_bandwidth_rad_s)
        positive("controller composite_memory_s", self.composite_memory_s, "s", allow_zero=True)
        if self.composite_memory_s > 0.0 and (not self.composite_adaptation or self.composite_every != 1):
            raise ConfigError(
                "controller composite_memory_s > 0 needs composite_adaptation = true and composite_every = 1"
            )
        positive("controller stiffness_time_constant_s", self.stiffness_time_constant_s, "s")
        positive("controller stiffness_floor_deflection_rad", self.stiffness_floor_deflection_rad, "rad")
        if not (isinstance(self.stiffness_ratio, (int, float)) and 1.0 < float(self.stiffness_ratio) < np.inf):
            raise ConfigError(f"controller stiffness_ratio = {self.stiffness_ratio!r} must be a number > 1")
        integer("controller command_latency_cycles", self.command_latency_cycles, 0)
        if self.psi_theta_max_Nms_per_rad is not None:
            b = np.asarray(self.psi_theta_max_Nms_per_rad, dtype=float).reshape(-1)
            if b.size == 0 or np.any(np.isnan(b)) or np.any(b <= 0):
                raise ConfigError(
                    f"controller psi_theta_max_Nms_per_rad = {self.psi_theta_max_Nms_per_rad!r} must be > 0"
                )
            if b.size > 1:
                object.__setattr__(self, "psi_theta_max_Nms_per_rad", tuple(float(x) for x in b))
        d = np.asarray(self.D_q_lower_bound, dtype=float).reshape(-1)
        if d.size == 0 or not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ConfigError(f"controller D_q_lower_bound = {self.D_q_lower_bound!r} must be >= 0")
        if self.q_rest is not None:
            qr = np.asarray(self.q_rest, dtype=float).reshape(-1)
            if not np.all(np.isfinite(qr)):
                raise ConfigError(f"controller q_rest = {self.q_rest!r} is not finite")
            object.__setattr__(self, "q_rest", tuple(float(x) for x in qr))

    @classmethod
    def printed(cls, **changes: object) -> ControllerConfig:
        """The paper's law as printed, as closely as it can be computed (``changes`` on top).

        Item by item (``docs/equations.md`` §13): raw ``w`` with ``w'`` a backward difference
        (``w_filter="none"``); no re-planned reference and ``w`` rising as fast as it falls
        (``safe_reengagement=False``); ``θ^_d''`` dropped (``theta_d_ddot="none"``: the printed
        derivative of ``θ^_d'`` is an algebraic loop, and its backward difference diverges within
        0.1 s); the printed ``e_p`` sign; ``c_s = 1`` (``robust_adaptation=False``); the
        unnormalised composite term (``gains.gamma_p = 0``) with ``L_q`` in
        each parameter's units (``adaptation_metric="uniform"``); no projection; no friction
        columns in ``Y_q`` (the paper's ``ψ_q`` has no ``D_q``); adaptation not frozen at the torque
        limit (the clip itself stays: it is the actuator's); no null-space term; the undamped
        pseudoinverse; ``q'`` as measured and no latency compensation; the configured ``K``
        (``stiffness_estimation=False``).
        """
        values: dict[str, object] = {
            "w_filter": "none",
            "safe_reengagement": False,
            "theta_d_ddot": "none",
            "e_p_sign": "printed",
            "robust_adaptation": False,
            "adaptation_metric": "uniform",
            "projection": False,
            "friction_columns": False,
            "freeze_when_saturated": False,
            "null_space_gain_per_s": 0.0,
            "pinv_damping": 0.0,
            "pinv_singular_threshold": 0.0,
            "link_velocity": "measured",
            "command_latency_cycles": 0,
            "stiffness_estimation": False,
        }
        values.update(changes)
        gains = values.get("gains", Gains())
        if not isinstance(gains, Gains):
            raise ConfigError(f"controller gains must be a Gains, got {type(gains).__name__}")
        values["gains"] = gains.replace(gamma_p=0.0)
        return cls(**values)  # type: ignore[arg-type]


class HRIController:
    """Adaptive HRI controller for SEA-driven robots (paper (9)-(16), (49)-(54), plus fixes).

    Args:
        robot: The robot (kinematics, nominal inertial parameters, SEA ``K``, ``B``, ``τ_max``).
        trajectory: Desired task trajectory ``x_d(t)`` (dimension ``robot.m``).
        config: :class:`ControllerConfig`.
        psi_q0: Initial ``ψ^_q`` (p,) (default: the URDF's inertial parameters, zero friction).
        psi_theta0: Initial ``ψ^_θ`` (n,) (default 0).

    Raises:
        GainConditionError: (34) or (62) fail for ``config.D_q_lower_bound`` and not
            ``allow_unstable_gains``.
        ConfigError: sizes that do not match the robot.
    """

    def __init__(
        self,
        robot: SEARobot,
        trajectory: Trajectory,
        config: ControllerConfig | None = None,
        psi_q0: np.ndarray | Sequence[float] | None = None,
        psi_theta0: np.ndarray | Sequence[float] | None = None,
    ) -> None:
        config = ControllerConfig() if config is None else config
        self.robot = robot
        self.trajectory = trajectory
        self.config = config
        n, m = robot.n, robot.m
        self.n, self.m = n, m
        if getattr(trajectory, "m", None) != m:
            raise ConfigError(f"trajectory has m = {getattr(trajectory, 'm', None)!r}, the robot's task has m = {m}")
        g = config.gains
        sea = robot.sea
        self.K = np.array(sea.K, dtype=float)
        self.B = np.array(sea.B, dtype=float)
        self.tau_max = np.array(sea.tau_max, dtype=float)
        self._limited = config.saturate and bool(np.any(np.isfinite(self.tau_max)))
        self._abs_tau = np.zeros(n)
        self._tau_max_min = float(np.min(self.tau_max))
        self._minus_tau_max = -self.tau_max
        self._tau_max_uniform = bool(np.all(self.tau_max == self.tau_max[0]))
        self.gain_report: GainReport = check_gains(g, self.K, config.D_q_lower_bound)
        if not self.gain_report.ok and not config.allow_unstable_gains:
            raise GainConditionError(
                "gains violate the stability conditions for D_q >= "
                f"{config.D_q_lower_bound} N·m·s/rad (set allow_unstable_gains=True to run anyway):\n"
                + "\n".join(str(c) for c in self.gain_report.failed)
            )
        dt = config.control_dt_s
        self.dt = dt
        self.kin = TaskKinematics(robot)
        self.regressors = Regressors(robot)
        p = self.regressors.p
        self.p = p
        self.psi_q0 = self._vector("psi_q0", psi_q0, p, self._nominal_parameters())
        self.psi_theta0 = self._vector("psi_theta0", psi_theta0, n, np.zeros(n))
        L_q = g.vector("L_q", p)
        friction = slice(self.regressors.p_inertial, self.regressors.p_inertial + n)
        if not config.friction_columns:
            self.psi_q0[friction] = 0.0
            L_q[friction] = 0.0
        if config.adaptation_metric == "relative":
            floor = np.asarray(config.D_q_lower_bound, dtype=float)
            L_q = L_q * parameter_scales(self.regressors, self.psi_q0, floor) ** 2
        #: Adaptation gain of each parameter of ψ^_q as used by (16).
        self.L_q = L_q
        self.robot_level = RobotLevel(
            self.regressors,
            self.K,
            g.alpha_q,
            g.vector("K_q", n),
            L_q,
            dt,
            config.pinv_damping,
            config.null_space_gain_per_s,
            config.regressor_filter_rad_s,
            composite=config.composite_adaptation,
            leakage=config.leakage_per_s,
            composite_every=config.composite_every,
            gamma_p=g.gamma_p,
            singular_threshold=config.pinv_singular_threshold,
            singular_damping=config.pinv_singular_damping,
            printed_e_p_sign=config.e_p_sign == "printed",
            project=config.projection,
        )
        self.memory = (
            RegressorMemory(
                L_q, config.composite_memory_s, config.composite_memory_rate_per_s, dt, config.composite_memory_every
            )
            if config.composite_memory_s > 0.0 and self.robot_level.composite
            else None
        )
        self.stiffness = (
            StiffnessEstimator(
                self.K,
                config.stiffness_time_constant_s,
                config.stiffness_floor_deflection_rad,
                config.stiffness_ratio,
                dt,
            )
            if config.stiffness_estimation
            else None
        )
        if self.stiffness is not None:  # (15) reads K^⁻¹ from the estimator's array, updated in place
            self.robot_level.K_inv = self.stiffness.K_inv
        self._deflection = np.zeros(n)
        self.velocity_observer = (
            LinkVelocityObserver(
                robot,
                estimated_model(robot, self.psi_q0),
                config.link_velocity_bandwidth_rad_s,
                dt,
                self.psi_q0[friction],
            )
            if config.link_velocity == "observer"
            else None
        )
        self.observer = DesiredInputObserver(
            self.B, g.beta, g.vector("K_e", n), g.vector("L_o", n), dt, project=config.projection
        )
        # θ^_d'' lands in the observer's stack [θ^_d'', θ^_d', θ^_d], which the motor level reads whole
        self.ddtheta = FilteredDerivative(
            n, config.theta_d_ddot, config.theta_d_ddot_bandwidth_rad_s, dt, out=self.observer.hats[0]
        )
        bound = config.psi_theta_max_Nms_per_rad
        if bound is not None and np.size(bound) not in (1, n):
            raise ConfigError(f"controller psi_theta_max_Nms_per_rad has {np.size(bound)} values, the robot {n} joints")
        self.motor = MotorLevel(
            self.B,
            g.alpha_theta,
            g.vector("K_theta", n),
            g.vector("L_theta", n),
            dt,
            project=config.projection,
            psi_theta_max=None if bound is None else np.broadcast_to(np.asarray(bound, dtype=float), (n,)).copy(),
        )
        self.weight = WeightFactor(g.R, g.kappa)
        self.momentum = (
            MomentumObserver(n, config.momentum_observer_bandwidth_rad_s, dt) if config.intent == "tau_ext" else None
        )
        # Y_p, Y_n of this sample come from the filtered regressor when it runs every step
        self._momentum_shared = self.robot_level.composite and self.robot_level.every == 1
        ec = config.engagement
        omega_up = ec.omega_up_rad_s if config.safe_reengagement else ec.omega_down_rad_s
        self.shaper = WeightShaper(ec.omega_down_rad_s, omega_up, dt)
        omega_ref_down = ec.omega_reference_down_rad_s if config.safe_reengagement else ec.omega_down_rad_s
        self.shaper_ref = WeightShaper(omega_ref_down, omega_up, dt)
        self.offset = ReferenceOffset(m, ec, dt)
        self.q_rest = None if config.q_rest is None else self._vector("q_rest", config.q_rest, n, None)
        # state / signals
        self.t = 0.0
        self.w_raw = 1.0
        self.w = 1.0
        self.dw = 0.0
        self.w_r = 1.0
        self.dw_r = 0.0
        self._w_prev = 1.0
        self.saturated = False
        self.tau = self.motor.tau  # the motor level's torque array, clipped in place when saturated
        self.tau_o = np.zeros(n)
        self.tau_e = np.zeros(n)
        self.tau_meas = np.zeros(n)
        self.x_d = np.zeros(m)
        self.dx_d = np.zeros(m)
        # x_ref, x_ref', x_ref'' and x' live in the robot level's stacked buffers (no copies)
        self.x_ref, self.dx_ref, self.ddx_ref = self.robot_level.reference_rows
        self.e = np.zeros(m)
        self.de = np.zeros(m)
        self.dx = self.robot_level.task_rows[1]
        self._zero_m = np.zeros(m)
        self.theta_hat_used = np.zeros(n)
        self.dtheta_hat_used = np.zeros(n)
        self.ddtheta_hat_used = np.zeros(n)
        #: True parameters, for logging only ("psi_q_error_norm"); never used by the law.
        self.psi_q_true: np.ndarray | None = None
        self._reset_done = False
        # torques sent but not acting yet (command latency), oldest first
        self._in_flight = [np.zeros(n) for _ in range(config.command_latency_cycles)]
        # config flags read once (the config is frozen)
        self._validate = config.validate_measurements
        self._force = config.intent == "force"
        self._m_validate = m if self._force else None
        self._second_order = config.w_filter == "second_order"
        self._safe = config.safe_reengagement
        self._robust = config.robust_adaptation
        self._freeze = config.freeze_when_saturated
        self._capture_w = config.engagement.capture_below_w
        self._joint_task = robot.task.kind == "joint"
        self._pose_task = robot.task.kind == "pose"
        # TaskKinematics.update(q, q') runs computeJointJacobiansTimeVariation on its own data
        # (not for the joint task): the filtered regressor reads joint velocity derivatives there
        self._kin_data = None if self.kin.rows is None else self.kin.data

    # -- helpers -----------------------------------------------------------------------------
    def _nominal_parameters(self) -> np.ndarray:
        psi = true_parameters(self.robot).copy()
        rl = self.regressors.p_inertial
        psi[rl : rl + self.n] = 0.0  # friction unknown to the controller
        return psi

    @staticmethod
    def _vector(name: str, value: object, size: int, default: np.ndarray | None) -> np.ndarray:
        if value is None and default is not None:
            return np.array(default, dtype=float)
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.shape != (size,) or not np.all(np.isfinite(arr)):
            raise ConfigError(f"{name} must be {size} finite values, got shape {arr.shape}")
        return arr

    def _intent(self, meas: Measurement) -> float:
        """Raw weight (10) from the intent measure; fills ``tau_o`` and ``tau_e``."""
        tau_o = self.tau_o
        if meas.tau_o is not None:
            tau_o[...] = meas.tau_o
            if self.stiffness is not None:
                self.stiffness.update(np.subtract(meas.theta, meas.q, self._deflection), tau_o)
        else:
            np.subtract(meas.theta, meas.q, tau_o)
            tau_o *= self.K
        if self._force:
            f = meas.f_e
            if f is None:
                raise MeasurementError("intent 'force' needs the measurement field 'f_e' (task force sensor)")
            if self._joint_task:
                self.tau_e[...] = f
            else:
                (f if type(f) is np.ndarray else np.asarray(f, dtype=float)).dot(
                    self.kin.J_wrench, self.tau_e
                )  # Jᵀ f_e (pose: f_e a wrench, J the twist Jacobian)
            return self.weight(f[:3] if self._pose_task else f)  # pose: R bounds the force part [N]
        self.tau_e[:] = 0.0  # not measured
        if self.momentum is not None:  # τ^_ext of the last sample (updated after adaptation)
            return self.weight(self.momentum.tau_ext)
        return self.weight(tau_o)

    def _momentum_regressors(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Y_p, Y_n)`` at this sample: the filtered regressor's inputs, or computed here."""
        if self._momentum_shared:
            return self.robot_level.filtered.inputs
        return self.regressors.momentum_and_rest(q, dq, None, self._kin_data)

    # -- Controller protocol -----------------------------------------------------------------
    def reset(self, measurement: Measurement) -> None:
        """Reset every state from a measurement (estimates back to ``psi_q0``, ``psi_theta0``)."""
        meas = measurement.validate(self.n, self.m if self.config.intent == "force" else None)
        q, dq = meas.q, meas.dq
        self.t = float(meas.t)
        self.kin.update(q, dq)
        if self.momentum is not None:
            self.momentum.tau_ext[:] = 0.0
        if self.stiffness is not None:
            self.stiffness.reset()
        w_raw = self._intent(meas)
        self.w_raw = w_raw
        self.shaper.reset(w_raw)
        self.shaper_ref.reset(w_raw)
        self._w_prev = w_raw
        x_d, dx_d, ddx_d = self.trajectory.evaluate(self.t)
        np.dot(self.kin.J, dq, out=self.dx)
        if self.config.safe_reengagement:
            self.offset.reset(self.t, self.kin.x - x_d, self.dx - dx_d, w_raw < self._capture_w, (x_d, dx_d, ddx_d))
        else:
            self.offset.reset(self.t, self._zero_m, self._zero_m, human_present=False)
        np.add(self.tau_e, self.tau_o, out=self.tau_meas)
        if self.velocity_observer is not None:
            self.velocity_observer.reset(q, dq, self.tau_meas)
        self.robot_level.reset(q, dq, self.tau_meas, self.psi_q0, self.q_rest)
        if self.memory is not None:
            self.memory.reset()
        self.motor.reset(self.psi_theta0)
        if self.momentum is not None:
            Yp, Yn = self._momentum_regressors(q, dq)
            self.momentum.reset(Yp, Yn, self.robot_level.psi, self.tau_o)
        # θ^_d(0) = θ_d(0) from (15)
        theta_d = self._theta_d(meas, w_raw, 0.0)
        self.observer.reset(theta_d, meas.dtheta)
        self.ddtheta.reset(self.observer.dtheta_hat)
        for old in self._in_flight:  # the drive holds what acts at the start: τ = K(θ − q)
            old[...] = self.tau_o
        self._reset_done = True

    def _theta_d(self, meas: Measurement, w: float, dw: float) -> np.ndarray:
        x_d, dx_d, ddx_d = self.trajectory.evaluate(meas.t)
        o, do, ddo = self.offset.o, self.offset.do, self.offset.ddo
        np.add(x_d, o, out=self.x_ref)
        np.add(dx_d, do, out=self.dx_ref)
        np.add(ddx_d, ddo, out=self.ddx_ref)
        kin = self.kin
        self.robot_level.reference(meas.q, meas.dq, kin.x, kin.J, kin.dJ, self.x_ref, self.dx_ref, self.ddx_ref, w, dw)
        return self.robot_level.desired_input(meas.q, meas.dq, w)

    def step(self, measurement: Measurement) -> np.ndarray:
        """One control step: the motor torque ``τ`` [N·m] (n,) to hold until the next sample."""
        if not self._reset_done:
            raise MeasurementError("HRIController.step() before reset(): call reset(measurement) first")
        meas = measurement
        if self._validate:
            meas.validate(self.n, self._m_validate)
        q, dq, theta, dtheta = meas.q, meas.dq, meas.theta, meas.dtheta
        vel_obs = self.velocity_observer
        if vel_obs is not None:
            dq = vel_obs.correct(q)
        t = float(meas.t)
        self.t = t
        kin = self.kin
        kin.update(q, dq)
        x, J = kin.x, kin.J
        dx = J.dot(dq, self.dx)
        # intent and weight
        w_raw = self._intent(meas)
        self.w_raw = w_raw
        if self._second_order:
            w, dw = self.shaper.update(w_raw)
            w_r, dw_r = self.shaper_ref.update(w_raw)
        else:
            w, dw = w_raw, (w_raw - self._w_prev) / self.dt
            w_r, dw_r = w, dw
        self._w_prev = w_raw
        self.w, self.dw = w, dw
        self.w_r, self.dw_r = w_r, dw_r
        # reference
        x_d, dx_d, ddx_d = self.trajectory.evaluate(t)
        self.x_d[...] = x_d
        self.dx_d[...] = dx_d
        offset = self.offset
        human = w_raw < self._capture_w
        if self._safe and (offset.mode != "engaged" or human):
            np.subtract(x, x_d, self.e)
            np.subtract(dx, dx_d, self.de)
            o, do, ddo = offset.update(t, self.e, self.de, human, min(w, w_r), (x_d, dx_d, ddx_d), (w_r, dw_r))
            np.add(x_d, o, self.x_ref)
            np.add(dx_d, do, self.dx_ref)
            np.add(ddx_d, ddo, self.ddx_ref)
        else:  # printed law, or engaged with no human: o = 0
            self.x_ref[...] = x_d
            self.dx_ref[...] = dx_d
            self.ddx_ref[...] = ddx_d
        # robot level (11)-(15)
        rl = self.robot_level
        rl.reference(q, dq, x, J, kin.dJ, self.x_ref, self.dx_ref, self.ddx_ref, w_r, dw_r, dx)
        theta_d = rl.desired_input(q, dq, w)
        # observer (49) and θ^_d''
        obs = self.observer
        theta_hat, dtheta_hat, _ = obs.output(theta_d)
        ddtheta_hat = self.ddtheta.update(dtheta_hat)
        # motor level (53)
        tau = self.motor.torque_stacked(theta, dtheta, self.tau_o, obs.hats)  # = torque(…, θ^_d, θ^_d', θ^_d'')
        saturated = False
        if self._limited:
            # cheap test on Python floats first (faster than numpy for n ≤ ~10)
            if max(map(abs, tau.tolist())) > self._tau_max_min:
                if self._tau_max_uniform:  # then the test above is exact
                    saturated = True
                else:
                    np.abs(tau, out=self._abs_tau)
                    saturated = bool((self._abs_tau > self.tau_max).any())
                if saturated:  # np.clip(tau, −τ_max, τ_max), without its Python wrapper
                    np.maximum(tau, self._minus_tau_max, out=tau)
                    np.minimum(tau, self.tau_max, out=tau)
        self.saturated = saturated
        # adaptation (16), (54); observer integration (49)-(50)
        tau_meas = np.add(self.tau_e, self.tau_o, self.tau_meas)
        frozen = saturated and self._freeze
        rl.adapt(
            q,
            dq,
            tau_meas,
            w if self._robust else 1.0,
            1.0 if self._force else w,
            enabled=not frozen,
            same_sample=True,
            kinematics=self._kin_data,
        )
        memory = self.memory
        if memory is not None:
            c_p = 1.0 if self._force else w
            memory.record(rl.W, rl.F_tau, c_p)
            if not frozen:
                memory.step(rl.psi, c_p)
                if rl.project:
                    rl.project_friction()
        if not frozen:
            self.motor.adapt()
        if self.momentum is not None:
            Yp, Yn = self._momentum_regressors(q, dq)
            self.momentum.update(Yp, Yn, rl.psi, self.tau_o)
        self.theta_hat_used[...] = theta_hat
        self.dtheta_hat_used[...] = dtheta_hat
        self.ddtheta_hat_used[...] = ddtheta_hat
        if vel_obs is not None:
            vel_obs.predict(q, tau_meas)
        if self._in_flight:  # the torque acting over the coming period was sent L periods ago
            acting = self._in_flight.pop(0)
            obs.advance(acting, self.tau_o, dtheta)
            acting[...] = tau
            self._in_flight.append(acting)
        else:
            obs.advance(tau, self.tau_o, dtheta)
        return tau

    @property
    def psi_q(self) -> np.ndarray:
        """Current ``ψ^_q`` (a copy)."""
        return self.robot_level.psi.copy()

    #: Every value of :attr:`signals` is a new float64 array or a Python float, shared with nothing:
    #: a logger may keep them as they are (:func:`sea_hri.sim.simulation.simulate` then copies nothing).
    signals_fresh = True

    @property
    def signals(self) -> Mapping[str, np.ndarray | float]:
        """Signals of the last step (copies), SI: see the keys."""
        rl, obs = self.robot_level, self.observer
        out = {
            "t": self.t,
            "w": self.w,
            "w_dot": self.dw,
            "w_raw": self.w_raw,
            "w_ref": self.w_r,
            "w_ref_dot": self.dw_r,
            "x": self.kin.x.copy(),
            "x_d": self.x_d.copy(),
            "x_ref": self.x_ref.copy(),
            "dx_ref": self.dx_ref.copy(),
            "offset_mode": _OFFSET_MODES[self.offset.mode],
            "dq_r": rl.dq_r.copy(),
            "ddq_r": rl.ddq_r.copy(),
            "s_q": rl.s_q.copy(),
            "theta_d": rl.theta_d.copy(),
            "theta_d_hat": self.theta_hat_used.copy(),
            "dtheta_d_hat": self.dtheta_hat_used.copy(),
            "ddtheta_d_hat": self.ddtheta_hat_used.copy(),
            "e_o": obs.e_o.copy(),
            "s_theta": self.motor.s_theta.copy(),
            "e_p": rl.e_p.copy(),
            "psi_q": rl.psi.copy(),
            "psi_theta": self.motor.psi_theta.copy(),
            "psi_o": obs.psi_o.copy(),
            "eta": obs.eta.copy(),
            "tau": self.tau.copy(),
            "tau_e": self.tau_e.copy(),
            "saturated": float(self.saturated),
        }
        if self.stiffness is not None:
            out["K_hat"] = self.stiffness.K.copy()
        if self.momentum is not None:
            out["tau_ext_hat"] = self.momentum.tau_ext.copy()
        if self.psi_q_true is not None:
            out["psi_q_error_norm"] = float(np.linalg.norm(rl.psi - self.psi_q_true))
        return out
