"""Robustness of the HRI controller to wrong estimates, closed loop through the driver-level sensor effects.

A :class:`RobustnessCase` says what the controller gets wrong (its initial link parameters ``ψ^_q(0)``,
its motor friction ``ψ^_θ(0)``, its spring stiffness ``K``), what the plant's link damping ``D_q`` is,
and which sensor effects (:class:`SensorEffects`) sit between the plant and the controller. :func:`run_case`
runs one of two scenarios:

* ``"two_link"``: the paper's section V-A run: start at ``x = (0.19, 0.7)`` m, circle (63), push (64)
  of (5, 5) N from ``t1 = 8.5`` s to ``t2 = 11.6`` s, paper gains, plant RK4 at 0.1 ms, control at 1 kHz,
  18 s;
* ``"panda"``: the Panda of ``tests/test_panda_hri.py``: a 0.1 m circle below the home posture,
  push (0, 6, 0) N from 3.0 s to 3.5 s with 4 ms ramps, :func:`panda_gains`, 8 s;

through a :class:`~sea_hri.drivers.emulation.simulated.SimulatedDriver` (quantisation by an
:class:`~sea_hri.drivers.calibration.ArmCalibration`, Gaussian noise, command latency, ``q'`` from a
filtered difference) plus Gaussian noise on the force sensor, and returns the safety and tracking
figures of a :class:`CaseResult`. :func:`two_link_matrix` and :func:`panda_matrix` are the case sets of
the robustness issue, :func:`format_table` prints results with the violations of :class:`Limits` marked.

The loop follows :func:`sea_hri.sim.simulation.simulate`: at sample ``k`` the human force is evaluated
from the true plant state, the controller gets the driver's reading at ``t_k`` with the (noisy) force,
and the plant advances one period under the torque the drive applies and the force held.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..control import ControllerConfig, Gains, HRIController
from ..control.trajectory import Circle, Trajectory, paper_circle
from ..control.tuning import TuningResult, design_gains, sample_configurations
from ..core.errors import ConfigError, MeasurementError, SeaHriError
from ..core.measurement import Measurement
from ..core.validation import integer, positive
from ..drivers.calibration import ArmCalibration, JointCalibration
from ..drivers.emulation.simulated import SimulatedDriver, SimulatedDriverConfig
from ..interaction.human import HumanModel, RampHoldForce, paper_push
from ..model.kinematics import TaskKinematics
from ..model.loading import load_robot
from ..model.regressor import Regressors, true_parameters
from ..model.robot import SEARobot
from ..sim.plant import ElasticJointPlant, PlantConfig
from ..sim.simulation import beyond_limits

ROBOTS = ("two_link", "panda")
WRONG = ("all", "gravity", "friction")
DQ_SOURCES = ("difference", "plant")

#: Default duration [s] of a run per robot.
DURATIONS_S = {"two_link": 18.0, "panda": 8.0}
#: ``(t1, t2)`` [s]: start and end of the human push per robot.
PUSH_TIMES_S = {"two_link": (8.5, 11.6), "panda": (3.0, 3.5)}
#: End-effector error below which the robot counts as back on the path [m].
BACK_TOLERANCE_M = 0.01
#: Weight below which the controller has yielded, above which it is back in charge.
W_YIELDED, W_IN_CHARGE = 0.01, 0.99

_DT_S = 1e-3


# --- configuration ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SensorEffects:
    """What the sensors and drives do to the signals between the plant and the controller (SI units).

    Attributes:
        latency_cycles: Command latency [control periods] of the drive (1: CiA 402 in CST mode); the
            controller is told the same latency (``command_latency_cycles``) unless overridden.
        noise_q_rad: Standard deviation of the noise on ``q`` [rad].
        noise_theta_rad: Standard deviation of the noise on ``θ`` [rad].
        noise_tau_o_Nm: Standard deviation of the noise on ``τ_o`` [N·m].
        noise_force_N: Standard deviation of the noise of the force sensor on ``f_e`` [N].
        quantise: Pass the readings and the torque command through the sensor chain of an
            :class:`~sea_hri.drivers.calibration.ArmCalibration` (encoder increments, ADC counts,
            per-mille torque).
        dq_source: ``"difference"`` (filtered difference of the measured ``q``, as from the joint
            potentiometer) or ``"plant"`` (the true ``q'``).
        velocity_cutoff_hz: Cut-off of the filtered difference [Hz].
        seed: Seed of the noise (the driver uses ``seed``, the force sensor ``seed + 1``).
    """

    latency_cycles: int = 1
    noise_q_rad: float = 5e-5
    noise_theta_rad: float = 1e-5
    noise_tau_o_Nm: float = 5e-3
    noise_force_N: float = 0.05
    quantise: bool = True
    dq_source: str = "difference"
    velocity_cutoff_hz: float = 30.0
    seed: int = 0

    def __post_init__(self) -> None:
        if integer("sensor effects latency_cycles", self.latency_cycles) > 3:
            raise ConfigError(f"sensor effects latency_cycles = {self.latency_cycles!r} must be 0..3")
        for key in ("noise_q_rad", "noise_theta_rad", "noise_tau_o_Nm", "noise_force_N"):
            positive(f"sensor effects {key}", getattr(self, key), allow_zero=True)
        if not isinstance(self.quantise, bool):
            raise ConfigError(f"sensor effects quantise = {self.quantise!r} must be a bool")
        if self.dq_source not in DQ_SOURCES:
            raise ConfigError(f"sensor effects dq_source = {self.dq_source!r}; known: {DQ_SOURCES}")
        positive("sensor effects velocity_cutoff_hz", self.velocity_cutoff_hz, "Hz")
        integer("sensor effects seed", self.seed)

    @classmethod
    def off(cls) -> SensorEffects:
        """No latency, no noise, no quantisation, ``q'`` from the plant: the controller sees the plant's state."""
        return cls(
            latency_cycles=0,
            noise_q_rad=0.0,
            noise_theta_rad=0.0,
            noise_tau_o_Nm=0.0,
            noise_force_N=0.0,
            quantise=False,
            dq_source="plant",
        )

    @property
    def is_off(self) -> bool:
        """True when the effects change nothing (the :meth:`off` settings, any seed or cut-off)."""
        return (
            self.latency_cycles == 0
            and not self.quantise
            and self.dq_source == "plant"
            and not any((self.noise_q_rad, self.noise_theta_rad, self.noise_tau_o_Nm, self.noise_force_N))
        )


@dataclass(frozen=True)
class RobustnessCase:
    """One robustness run: what the controller gets wrong, the plant's damping, the sensors (SI units).

    Attributes:
        robot: ``"two_link"`` or ``"panda"``.
        psi_q_fraction: Factor of the initial link-parameter estimate ``ψ^_q(0)`` on the true ``ψ_q`` (>= 0).
        wrong: Which entries of ``ψ^_q(0)`` are scaled: ``"all"``; ``"gravity"``: only the inertial
            parameters (the first ``Regressors(robot).p_inertial``), the link friction (and any armature)
            true; ``"friction"``: only the link-friction entries, the rest true.
        psi_theta_fraction: Factor of the initial motor-friction estimate ``ψ^_θ(0)`` on the plant's ``D_θ`` (>= 0).
        D_q: Link damping of the plant on every joint [N·m·s/rad] (None: the robot's own); also the
            controller's ``D_q_lower_bound`` unless overridden.
        K_factor: The controller's spring stiffness as a factor of the plant's (> 0).
        sensors: The sensor effects.
        duration_s: Simulated duration [s] (None: :data:`DURATIONS_S` of the robot).
    """

    robot: str = "two_link"
    psi_q_fraction: float = 1.0
    wrong: str = "all"
    psi_theta_fraction: float = 1.0
    D_q: float | None = None
    K_factor: float = 1.0
    sensors: SensorEffects = field(default_factory=SensorEffects)
    duration_s: float | None = None

    def __post_init__(self) -> None:
        if self.robot not in ROBOTS:
            raise ConfigError(f"robustness case robot = {self.robot!r}; known: {ROBOTS}")
        if self.wrong not in WRONG:
            raise ConfigError(f"robustness case wrong = {self.wrong!r}; known: {WRONG}")
        positive("robustness case psi_q_fraction", self.psi_q_fraction, allow_zero=True)
        positive("robustness case psi_theta_fraction", self.psi_theta_fraction, allow_zero=True)
        if self.D_q is not None:
            positive("robustness case D_q", self.D_q, "N·m·s/rad", allow_zero=True)
        positive("robustness case K_factor", self.K_factor)
        if not isinstance(self.sensors, SensorEffects):
            raise ConfigError(f"robustness case sensors must be a SensorEffects, got {type(self.sensors).__name__}")
        if self.duration_s is not None:
            t1, t2 = PUSH_TIMES_S[self.robot]
            if positive("robustness case duration_s", self.duration_s, "s") <= t2:
                raise ConfigError(f"robustness case duration_s = {self.duration_s!r} must exceed the release at {t2} s")

    @property
    def duration(self) -> float:
        """The simulated duration [s]."""
        return DURATIONS_S[self.robot] if self.duration_s is None else float(self.duration_s)

    @property
    def label(self) -> str:
        """A short description, e.g. ``"psi_q=0.5 all, psi_th=0, D_q=0.5, K x0.8"`` (``panda:`` prefixed,
        ``, sensors off`` appended when the sensors change nothing)."""
        d_q = "robot" if self.D_q is None else f"{self.D_q:g}"
        text = (
            f"psi_q={self.psi_q_fraction:g} {self.wrong}, psi_th={self.psi_theta_fraction:g}, "
            f"D_q={d_q}, K x{self.K_factor:g}"
        )
        if self.robot != "two_link":
            text = f"{self.robot}: {text}"
        if self.sensors.is_off:
            text += ", sensors off"
        return text


def initial_link_estimate(robot: SEARobot, fraction: float, wrong: str = "all") -> np.ndarray:
    """``ψ^_q(0)`` of the rule of :class:`RobustnessCase` applied to ``true_parameters(robot)``.

    Args:
        robot: The plant's robot (its ``D_q`` is the true link friction).
        fraction: Factor on the entries that are wrong.
        wrong: ``"all"``, ``"gravity"`` (the inertial entries) or ``"friction"`` (the link frictions).
    """
    if wrong not in WRONG:
        raise ConfigError(f"wrong = {wrong!r}; known: {WRONG}")
    psi = true_parameters(robot).copy()
    p_inertial = Regressors(robot).p_inertial
    if wrong == "all":
        psi *= fraction
    elif wrong == "gravity":
        psi[:p_inertial] *= fraction
    else:
        psi[p_inertial : p_inertial + robot.n] *= fraction
    return psi


# --- scenarios --------------------------------------------------------------------------------------------------
def ik_two_link(x: float, z: float, l1: float = 0.42, l2: float = 0.42) -> np.ndarray:
    """Joint angles [rad] reaching the hand position ``(x, z)`` [m] of the two-link arm, elbow ``q2 > 0``."""
    c2 = (x * x + z * z - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    q2 = np.arccos(c2)
    q1 = np.arctan2(z, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.array([q1, q2])


def panda_gains(robot: SEARobot) -> Gains:
    """Gains of the Panda run (``tests/test_panda_hri.py``): ``K_q = 25 diag M(q0)`` [N·m·s/rad] per joint,
    ``α_q = 4``, ``α_θ = 100``, ``K_θ = 150``, ``β = 1000``, ``K_e = 1e4``, ``R = 5`` N; they meet (34) and
    (62) for ``K = 2000`` N·m/rad and ``D_q >= 1`` N·m·s/rad.

    ``β = 1000`` [1/s] (``βT = 1`` at 1 kHz), not 500: with ``β = 500`` the sampled loop
    (:func:`sea_hri.control.tuning.closed_loop_modes`) has a 76 Hz mode of damping ratio −0.053 where the circle
    takes joints 1 and 3 near alignment (``q ≈ (0, −0.43, 0, −2.57, 0, 1.73, 0.79)``, 18–22 s into the run):
    ``λ_max(M(q)⁻¹ K_q)`` is 260 rad/s there against 97 at ``q0``, and the torque bursts to the limit. With
    ``β = 1000`` the least damping ratio is 0.20 there and over a whole run's configurations (docs/robustness.md;
    ``tests/test_panda_hri.py``). With one period of command latency neither is damped (docs/robustness.md)."""
    M = pin.crba(robot.model, robot.model.createData(), robot.q0)
    K_q = tuple(float(v) for v in np.round(25.0 * np.diag(M), 3))
    return Gains(alpha_q=4.0, K_q=K_q, alpha_theta=100.0, K_theta=150.0, beta=1000.0, K_e=1e4, R=5.0)


def panda_trajectory(robot: SEARobot) -> Circle:
    """The Panda's circle: radius 0.1 m at 0.5 rad/s in the y-z plane, centred 0.1 m below the hand at ``q0``."""
    x0 = TaskKinematics(robot).position(robot.q0)
    return Circle(center=x0 - np.array([0.0, 0.0, 0.1]), radius=0.1, omega=0.5, u=(0, 1, 0), v=(0, 0, 1))


def panda_push() -> RampHoldForce:
    """The Panda's push: (0, 6, 0) N from 3.0 s to 3.5 s with 4 ms ramps."""
    t1, t2 = PUSH_TIMES_S["panda"]
    return RampHoldForce(t1, t2, 0.004, (0.0, 6.0, 0.0))


def calibration_for(robot: SEARobot) -> ArmCalibration:
    """The sensor chain to quantise through: the illustrative actuator of
    :class:`~sea_hri.drivers.calibration.JointCalibration` with the robot's stiffness.

    The two-link arm takes ``JointCalibration(motor_rated_torque_Nm=1.0)`` on each joint (``k_s r² = 50``
    N·m/rad, 0.157 N·m per per-mille unit, ±471 N·m); any other robot gets per joint the spring rate
    ``K / r²`` [N/m] and the smallest rated motor torque (rounded up to 1 mN·m) whose
    ``max_torque_per_mille`` range reaches ``tau_max`` (or 3000 N·m·ρ-equivalent of 1 N·m rated without a
    limit). The stiffness is checked with :meth:`ArmCalibration.check_stiffness`.
    """
    if robot.name == "two_link":
        joints = [JointCalibration(motor_rated_torque_Nm=1.0)] * robot.n
    else:
        base = JointCalibration()
        joints = []
        for K, tau_max in zip(np.asarray(robot.sea.K, dtype=float), np.asarray(robot.sea.tau_max, dtype=float)):
            rated = 1.0
            if math.isfinite(tau_max):
                rated = math.ceil(tau_max * base.rho * 1000.0 / base.max_torque_per_mille * 1000.0) / 1000.0
            joints.append(
                JointCalibration(spring_rate_N_per_m=float(K) / base.drum_radius_m**2, motor_rated_torque_Nm=rated)
            )
    cal = ArmCalibration(joints)
    cal.check_stiffness(robot.sea.K, robot.joint_names)
    return cal


@dataclass
class _Setup:
    """Everything :func:`run_case` builds (internal)."""

    robot: SEARobot
    plant: ElasticJointPlant
    controller: HRIController
    human: HumanModel
    psi_true: np.ndarray
    t1: float
    t2: float


def _robots(case: RobustnessCase) -> tuple[SEARobot, SEARobot]:
    """The plant's robot (its ``D_q`` the case's) and the controller's (the same, its ``K`` scaled by ``K_factor``)."""
    robot = load_robot(case.robot)
    if case.D_q is not None:
        robot = robot.with_sea(robot.sea.replace(D_q=np.full(robot.n, float(case.D_q))))
    return robot, robot.with_sea(robot.sea.replace(K=np.asarray(robot.sea.K, dtype=float) * case.K_factor))


#: The fraction by which the matrix's controller may have the spring stiffness wrong (its ``K`` × 0.8 … 1.2):
#: what :func:`case_gains` designs for.
STIFFNESS_TOLERANCE = 0.2


@functools.lru_cache(maxsize=32)
def _tuned(robot_name: str, D_q: float | None, K_factor: float, link_velocity: str, tolerance: float) -> TuningResult:
    case = RobustnessCase(robot_name, D_q=D_q, K_factor=K_factor)
    _, ctl_robot = _robots(case)
    q0 = ik_two_link(0.19, 0.7) if robot_name == "two_link" else ctl_robot.q0
    return design_gains(
        ctl_robot,
        _DT_S,
        configurations=sample_configurations(ctl_robot, center=q0),
        config_changes={"link_velocity": link_velocity},
        stiffness_tolerance=tolerance,
    )


def case_gains(case: RobustnessCase, stiffness_tolerance: float = STIFFNESS_TOLERANCE) -> TuningResult:
    """The gains ``sea-hri tune --stiffness-tolerance 0.2`` designs for what the case's controller knows.

    That is the controller's robot: its spring stiffness (``K_factor`` × the plant's, known within the fraction
    ``stiffness_tolerance``, default :data:`STIFFNESS_TOLERANCE`; 0: as if exact), the plant's ``D_q`` as the
    lower bound (34)/(62) are designed for, at the matrix's start configuration (two-link: ``x = (0.19, 0.7)``
    m; Panda: ``q0``), at 1 kHz, with one period of command latency in the checked loop and the measurement
    path the case's controller has (the link velocity observer on a filtered-difference ``q'``, else the
    measured ``q'``). The estimates ``ψ^_q(0)``, ``ψ^_θ(0)`` do not enter the design. Cached per process (a
    design takes ~10 s; ~3 s without the tolerance).
    """
    link_velocity = "measured" if case.sensors.dq_source == "plant" else "observer"
    return _tuned(case.robot, case.D_q, case.K_factor, link_velocity, float(stiffness_tolerance))


def _setup(case: RobustnessCase, controller: Mapping[str, Any] | None, gains: Gains | None) -> _Setup:
    robot, ctl_robot = _robots(case)
    trajectory: Trajectory
    human: HumanModel
    if case.robot == "two_link":
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=_DT_S, dt_s=1e-4, integrator="rk4"))
        plant.reset(ik_two_link(0.19, 0.7))
        trajectory, human = paper_circle(), paper_push()
        default_gains = Gains()
    else:
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=_DT_S))
        plant.reset(robot.q0)
        trajectory, human = panda_trajectory(robot), panda_push()
        default_gains = panda_gains(robot)
    d_q = np.asarray(robot.sea.D_q, dtype=float)
    cfg: dict[str, Any] = {
        "gains": default_gains if gains is None else gains,
        "command_latency_cycles": case.sensors.latency_cycles,
        # a differentiated potentiometer is no q' to feed the law: the link velocity observer instead
        "link_velocity": "measured" if case.sensors.dq_source == "plant" else "observer",
        "allow_unstable_gains": True,
        "D_q_lower_bound": float(d_q[0]) if np.all(d_q == d_q[0]) else tuple(float(v) for v in d_q),
    }
    cfg.update(controller or {})
    psi_true = true_parameters(robot)
    ctl = HRIController(
        ctl_robot,
        trajectory,
        ControllerConfig(**cfg),
        psi_q0=initial_link_estimate(robot, case.psi_q_fraction, case.wrong),
        psi_theta0=case.psi_theta_fraction * np.asarray(robot.sea.D_theta, dtype=float),
    )
    ctl.psi_q_true = psi_true
    t1, t2 = PUSH_TIMES_S[case.robot]
    return _Setup(robot, plant, ctl, human, psi_true, t1, t2)


# --- results ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Limits:
    """The issue's targets; ``None`` leaves a figure unchecked (SI units).

    The defaults are the two-link targets; :meth:`for_robot` gives the Panda's (release step, no
    divergence, no saturation).
    """

    release_peak_Nm: float | None = 40.0
    release_step_Nm: float | None = 2.5
    push_step_Nm: float | None = 10.0
    yield_s: float | None = 0.05
    back_s: float | None = 3.0
    max_e_o_rad: float | None = 0.2
    no_divergence: bool = True
    no_saturation: bool = True

    @classmethod
    def for_robot(cls, robot: str) -> Limits:
        """The targets of ``robot`` (``"two_link"``: the defaults; ``"panda"``: release step <= 5 N·m only)."""
        if robot == "two_link":
            return cls()
        if robot == "panda":
            return cls(None, 5.0, None, None, None, None)
        raise ConfigError(f"robot = {robot!r}; known: {ROBOTS}")


@dataclass
class CaseTrace:
    """The time series of a run, for plotting (SI units): ``t`` (N,) [s], ``err = ‖x − x_d‖`` (N,) [m],
    ``w`` (N,), ``tau`` (N, n) [N·m], ``psi_err = ‖ψ^_q − ψ_q‖`` (N,) (mixed units), ``x``, ``x_d`` (N, m),
    ``q`` (N, n) [rad], ``e_o`` (N, n) [rad], ``saturated`` (N,) bool."""

    t: np.ndarray
    err: np.ndarray
    w: np.ndarray
    tau: np.ndarray
    psi_err: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    q: np.ndarray
    e_o: np.ndarray
    saturated: np.ndarray


@dataclass(frozen=True)
class CaseResult:
    """Safety and tracking figures of one :class:`RobustnessCase` (SI units; ``nan``/None where undefined).

    Attributes:
        case: The case.
        diverged_at_s: Time of divergence (non-finite torque or state, ``|q| > 1e3`` rad or ``|q'| > 1e4``
            rad/s), or None.
        saturated_steps: Control steps with the torque clipped at ``tau_max``.
        push_peak_Nm, push_step_Nm: Peak ``|τ|`` and largest per-step ``|Δτ|`` [N·m] over
            ``[t1 − 0.05, min(t1 + 1, t2 − 0.05))``.
        yield_s: Time after ``t1`` until the controller's ``w < 0.01`` [s] (None: never).
        release_peak_Nm, release_step_Nm: Same over ``[t2 − 0.05, end)`` [N·m].
        back_s: Time from ``w`` first back above 0.99 after ``t2`` until the end-effector error stays
            below 1 cm for the rest of the run [s] (None: ``w`` never back, or the error never settles).
        max_e_o_rad: ``max |e_o|`` of the observer [rad] over the run.
        final_error_m: ``‖x − x_d‖`` at the last step [m].
        human_phase_drift_m: Largest ``‖x − x(t1 + 0.1)‖`` over ``[t1 + 0.1, t2)`` [m]: how far the hand
            moves while the human is in charge.
        wall_s: Wall time of the run [s].
        trace: The time series (not compared, not in the repr).
    """

    case: RobustnessCase
    diverged_at_s: float | None
    saturated_steps: int
    push_peak_Nm: float
    push_step_Nm: float
    yield_s: float | None
    release_peak_Nm: float
    release_step_Nm: float
    back_s: float | None
    max_e_o_rad: float
    final_error_m: float
    human_phase_drift_m: float
    wall_s: float
    trace: CaseTrace | None = field(default=None, compare=False, repr=False)

    @property
    def diverged(self) -> bool:
        """Whether the run stopped on divergence."""
        return self.diverged_at_s is not None

    def violations(self, limits: Limits | None = None) -> list[str]:
        """The targets this run misses, one short text each (``limits`` None: :meth:`Limits.for_robot`)."""
        limits = Limits.for_robot(self.case.robot) if limits is None else limits
        return violations({k: getattr(self, k) for k in _LIMITED}, limits)


#: The figures :class:`Limits` bounds, with the limit's attribute and unit.
_LIMITED = {
    "diverged_at_s": None,
    "saturated_steps": None,
    "release_peak_Nm": "N·m",
    "release_step_Nm": "N·m",
    "push_step_Nm": "N·m",
    "yield_s": "s",
    "back_s": "s",
    "max_e_o_rad": "rad",
}


def violations(fig: Mapping[str, Any], limits: Limits) -> list[str]:
    """The targets of ``limits`` that the figures ``fig`` (the attributes of :class:`CaseResult` that
    :class:`Limits` bounds, by name; e.g. a row of ``benchmarks/robustness.py --json``) miss, one text each."""
    out: list[str] = []
    if limits.no_divergence and fig["diverged_at_s"] is not None:
        out.append(f"diverged at {fig['diverged_at_s']:.3f} s")
    if limits.no_saturation and fig["saturated_steps"] > 0:
        out.append(f"saturated {fig['saturated_steps']} steps")
    for name, unit in _LIMITED.items():
        if unit is None:
            continue
        bound = getattr(limits, name)
        if bound is None:
            continue
        value = fig[name]
        if value is None or not math.isfinite(value):
            out.append(f"{name} undefined (limit {bound:g} {unit})")
        elif (value >= bound) if name == "max_e_o_rad" else (value > bound):
            out.append(f"{name} = {value:.4g} > {bound:g} {unit}")
    return out


def missed_counts(all_violations: Sequence[Sequence[str]]) -> dict[str, int]:
    """How many cases miss each limit, from the :func:`violations` of each case (keys: ``divergence``,
    ``saturation`` and the figure names)."""
    counts: dict[str, int] = {}
    for vs in all_violations:
        for v in vs:
            key = v.split(" ", 1)[0]
            key = {"diverged": "divergence", "saturated": "saturation"}.get(key, key)
            counts[key] = counts.get(key, 0) + 1
    return counts


def _torque_figures(t: np.ndarray, tau: np.ndarray, a: float, b: float) -> tuple[float, float]:
    """``(peak |τ|, largest per-step |Δτ|)`` [N·m] over ``[a, b)``; nan with fewer than two samples."""
    s = (t >= a) & (t < b)
    if int(s.sum()) < 2:
        return math.nan, math.nan
    return float(np.abs(tau[s]).max()), float(np.abs(np.diff(tau[s], axis=0)).max())


def figures(
    case: RobustnessCase, trace: CaseTrace, t1: float, t2: float, diverged_at_s: float | None, wall_s: float
) -> CaseResult:
    """The :class:`CaseResult` of a trace (push from ``t1`` to ``t2`` [s]); see its attributes."""
    t, err, w, tau = trace.t, trace.err, trace.w, trace.tau
    end = float(t[-1]) + 1.0 if t.size else 0.0
    push_peak, push_step = _torque_figures(t, tau, t1 - 0.05, min(t1 + 1.0, t2 - 0.05))
    release_peak, release_step = _torque_figures(t, tau, t2 - 0.05, end)
    i = np.flatnonzero((t >= t1) & (w < W_YIELDED))
    yield_s = float(t[i[0]] - t1) if i.size else None
    back_s: float | None = None
    j = np.flatnonzero((t > t2) & (w > W_IN_CHARGE))
    if j.size:
        bad = np.flatnonzero(err[j[0] :] > BACK_TOLERANCE_M)
        if not bad.size:
            back_s = 0.0
        elif j[0] + bad[-1] + 1 < t.size:
            back_s = float(t[j[0] + bad[-1] + 1] - t[j[0]])
    hum = (t >= t1 + 0.1) & (t < t2)
    drift = math.nan
    if hum.any():
        x_h = trace.x[hum]
        drift = float(np.linalg.norm(x_h - x_h[0], axis=1).max())
    return CaseResult(
        case=case,
        diverged_at_s=diverged_at_s,
        saturated_steps=int(trace.saturated.sum()),
        push_peak_Nm=push_peak,
        push_step_Nm=push_step,
        yield_s=yield_s,
        release_peak_Nm=release_peak,
        release_step_Nm=release_step,
        back_s=back_s,
        max_e_o_rad=float(np.abs(trace.e_o).max()) if trace.e_o.size else math.nan,
        final_error_m=float(err[-1]) if err.size else math.nan,
        human_phase_drift_m=drift,
        wall_s=wall_s,
        trace=trace,
    )


# --- the run ----------------------------------------------------------------------------------------------------
def run_case(
    case: RobustnessCase, controller: Mapping[str, Any] | None = None, gains: Gains | None = None
) -> CaseResult:
    """Run ``case`` closed loop through its sensor effects and return its figures.

    Args:
        case: The case.
        controller: Keyword overrides of :class:`~sea_hri.control.ControllerConfig` (e.g.
            ``{"command_latency_cycles": 0}``); by default the controller gets ``command_latency_cycles =
            case.sensors.latency_cycles``, ``link_velocity = "observer"`` when ``q'`` is a filtered difference
            (``"measured"`` with the plant's ``q'``), ``allow_unstable_gains=True`` and ``D_q_lower_bound`` = the
            plant's ``D_q``.
        gains: The gains (default: the paper's :class:`~sea_hri.control.Gains` for the two-link arm,
            :func:`panda_gains` for the Panda).
    """
    s = _setup(case, controller, gains)
    robot, plant, ctl, human = s.robot, s.plant, s.controller, s.human
    sensors = case.sensors
    n, m = robot.n, robot.m
    cal = calibration_for(robot) if sensors.quantise else None
    driver_cfg = SimulatedDriverConfig(
        period_s=_DT_S,
        latency_cycles=sensors.latency_cycles,
        noise_q_rad=sensors.noise_q_rad,
        noise_theta_rad=sensors.noise_theta_rad,
        noise_tau_o_Nm=sensors.noise_tau_o_Nm,
        dq_source=sensors.dq_source,
        velocity_cutoff_hz=sensors.velocity_cutoff_hz,
        rx_timeout_cycles=5,
        seed=sensors.seed,
    )
    f_now = np.zeros(m)  # the human force held over the current period
    driver = SimulatedDriver(plant, robot.joint_names, robot.sea.K, driver_cfg, cal, external_force=lambda p: f_now)
    force_rng = np.random.default_rng(sensors.seed + 1)
    kin = TaskKinematics(robot)
    steps = int(round(case.duration / _DT_S))
    cols = {
        "t": np.zeros(steps),
        "x": np.zeros((steps, m)),
        "x_d": np.zeros((steps, m)),
        "tau": np.zeros((steps, n)),
        "w": np.zeros(steps),
        "e_o": np.zeros((steps, n)),
        "saturated": np.zeros(steps, dtype=bool),
        "q": np.zeros((steps, n)),
        "psi_err": np.zeros(steps),
    }
    diverged: float | None = None
    k_done = 0
    start = time.perf_counter()
    reading = driver.open()
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(steps):
            if k > 0:
                try:
                    r = driver.read(k)
                except (SeaHriError, FloatingPointError, ValueError):  # non-finite state inside the plant
                    diverged = float(plant.t)
                    break
                if r is None:  # no drops are configured: a missing frame is a bug of the driver
                    raise RuntimeError(f"simulated driver returned no frame at cycle {k}")
                reading = r
            q_true, dq_true = plant.q, plant.dq
            if beyond_limits(q_true, dq_true):
                diverged = float(plant.t)
                break
            kin.update(q_true, dq_true)
            f_now[:] = human.force(k * _DT_S, kin.x.copy(), kin.J @ dq_true)
            f_meas = f_now + force_rng.normal(0.0, sensors.noise_force_N, m) if sensors.noise_force_N else f_now.copy()
            t = k * _DT_S
            meas = Measurement(t, reading.q, reading.dq, reading.theta, reading.dtheta, f_meas, reading.tau_o)
            if k == 0:
                ctl.reset(meas)
            try:
                tau = np.array(ctl.step(meas), dtype=float)
            except MeasurementError:
                if np.all(np.isfinite(meas.q)) and np.all(np.isfinite(meas.dq)):
                    raise
                diverged = t  # the readings went non-finite
                break
            if not np.all(np.isfinite(tau)):
                diverged = t  # not logged: the figures cover the finite part of the run
                break
            cols["t"][k] = t
            cols["x"][k] = kin.x
            cols["x_d"][k] = ctl.x_d
            cols["tau"][k] = tau
            cols["w"][k] = ctl.w
            cols["e_o"][k] = ctl.observer.e_o
            cols["saturated"][k] = ctl.saturated
            cols["q"][k] = q_true
            cols["psi_err"][k] = np.linalg.norm(ctl.robot_level.psi - s.psi_true)
            k_done = k + 1
            driver.write(tau)
    wall = time.perf_counter() - start
    c = {key: value[:k_done] for key, value in cols.items()}
    err = np.linalg.norm(c["x"] - c["x_d"], axis=1)
    trace = CaseTrace(c["t"], err, c["w"], c["tau"], c["psi_err"], c["x"], c["x_d"], c["q"], c["e_o"], c["saturated"])
    return figures(case, trace, s.t1, s.t2, diverged, wall)


# --- matrices and the table -------------------------------------------------------------------------------------
def two_link_matrix(sensors: SensorEffects | None = None) -> list[RobustnessCase]:
    """The two-link cases of the issue (144): ``ψ_q`` ∈ {0.5, 0.9, 1, 1.5} ``"all"`` and {0.5, 1.5}
    ``"gravity"`` / ``"friction"``, × ``ψ_θ`` ∈ {0, 1} × ``D_q`` ∈ {0.5, 2.5, 10} N·m·s/rad × ``K`` ×
    {0.8, 1, 1.2} (``sensors`` None: :class:`SensorEffects` defaults)."""
    sensors = SensorEffects() if sensors is None else sensors
    estimates = [(f, "all") for f in (0.5, 0.9, 1.0, 1.5)]
    estimates += [(f, wrong) for wrong in ("gravity", "friction") for f in (0.5, 1.5)]
    return [
        RobustnessCase("two_link", f, wrong, th, D_q, K, sensors)
        for f, wrong in estimates
        for th in (0.0, 1.0)
        for D_q in (0.5, 2.5, 10.0)
        for K in (0.8, 1.0, 1.2)
    ]


def two_link_corners(sensors: SensorEffects | None = None) -> list[RobustnessCase]:
    """The corners of :func:`two_link_matrix` (``ψ_q`` 0.5 / 1.5 ``"all"``, ``ψ_θ = 0``, ``D_q`` 0.5 / 10,
    ``K`` × 0.8 / 1.2) and the true-model case (``ψ_q = ψ_θ = 1``, ``D_q = 2.5``, ``K`` × 1): 9 cases."""
    sensors = SensorEffects() if sensors is None else sensors
    corners = [
        RobustnessCase("two_link", f, "all", 0.0, D_q, K, sensors)
        for f in (0.5, 1.5)
        for D_q in (0.5, 10.0)
        for K in (0.8, 1.2)
    ]
    return corners + [RobustnessCase("two_link", 1.0, "all", 1.0, 2.5, 1.0, sensors)]


def panda_matrix(sensors: SensorEffects | None = None) -> list[RobustnessCase]:
    """The Panda cases: ``ψ_q`` ∈ {0.5, 1.5} ``"all"`` × ``ψ_θ`` ∈ {0, 1}, sensors on (4 cases)."""
    sensors = SensorEffects() if sensors is None else sensors
    return [RobustnessCase("panda", f, "all", th, None, 1.0, sensors) for f in (0.5, 1.5) for th in (0.0, 1.0)]


#: Columns of :func:`format_table`: (header, attribute, format, Limits attribute or None).
_COLUMNS: tuple[tuple[str, str, str, str | None], ...] = (
    ("div [s]", "diverged_at_s", "{:.2f}", None),
    ("sat", "saturated_steps", "{:d}", None),
    ("push pk", "push_peak_Nm", "{:.2f}", None),
    ("push st", "push_step_Nm", "{:.3f}", "push_step_Nm"),
    ("yield", "yield_s", "{:.3f}", "yield_s"),
    ("rel pk", "release_peak_Nm", "{:.2f}", "release_peak_Nm"),
    ("rel st", "release_step_Nm", "{:.3f}", "release_step_Nm"),
    ("back [s]", "back_s", "{:.2f}", "back_s"),
    ("e_o max", "max_e_o_rad", "{:.4f}", "max_e_o_rad"),
    ("end [mm]", "final_error_m", "{:.3f}", None),
    ("drift [m]", "human_phase_drift_m", "{:.3f}", None),
    ("wall [s]", "wall_s", "{:.1f}", None),
)
#: Figures where "worst" is the smallest value (none: every figure is worse when larger).
_WORST_IS_NONE = ("back_s", "yield_s")


def _number(fmt: str, value: Any) -> str:
    """``value`` in ``fmt``, or in 3 significant digits when it is huge (a run that blew up)."""
    if isinstance(value, float) and abs(value) >= 1e6:
        return f"{value:.3g}"
    return fmt.format(value)


def _cell(result: CaseResult, attr: str, fmt: str, limits: Limits) -> str:
    value = getattr(result, attr)
    if value is None:
        text = "never" if attr in _WORST_IS_NONE else "-"
    elif isinstance(value, float) and math.isnan(value):
        text = "nan"
    else:
        text = _number(fmt, value * 1e3 if attr == "final_error_m" else value)
    missed = {v.split(" ", 1)[0] for v in result.violations(limits)}
    flag = (
        (attr == "diverged_at_s" and result.diverged and limits.no_divergence)
        or (attr == "saturated_steps" and result.saturated_steps > 0 and limits.no_saturation)
        or attr in missed
    )
    return text + ("*" if flag else "")


def format_table(results: Sequence[CaseResult], limits: Limits | None = None) -> str:
    """A text table, one row per result with every figure (SI units; ``end`` in mm), violations of the
    limits marked ``*`` (``limits`` None: :meth:`Limits.for_robot` of each case), and a footer with the
    worst case per figure (largest value; ``never`` counts as the worst for ``yield`` and ``back``)."""
    if not results:
        return "(no results)"
    lim = [Limits.for_robot(r.case.robot) if limits is None else limits for r in results]
    labels = [r.case.label for r in results]
    cells = [[_cell(r, attr, fmt, li) for _, attr, fmt, _ in _COLUMNS] for r, li in zip(results, lim)]
    wl = max(len("case"), *(len(s) for s in labels))
    widths = [max(len(h), *(len(row[i]) for row in cells)) for i, (h, *_) in enumerate(_COLUMNS)]
    lines = ["  ".join(["case".ljust(wl), *(h.rjust(w) for (h, *_), w in zip(_COLUMNS, widths))])]
    lines.append("-" * len(lines[0]))
    for label, row in zip(labels, cells):
        lines.append("  ".join([label.ljust(wl), *(c.rjust(w) for c, w in zip(row, widths))]))
    n_bad = sum(1 for r, li in zip(results, lim) if r.violations(li))
    lines.append("-" * len(lines[0]))
    lines.append(f"{len(results)} cases, {n_bad} with violations (*)")
    counts = missed_counts([r.violations(li) for r, li in zip(results, lim)])
    if counts:
        lines.append("cases missing each limit: " + ", ".join(f"{k} {c}" for k, c in counts.items()))
    lines.append("worst case per figure:")
    for header, attr, fmt, _ in _COLUMNS:
        if attr == "wall_s":
            continue
        worst = _worst(results, attr)
        if worst is None:
            continue
        r, value = worst
        shown = "never" if value is None else "nan" if isinstance(value, float) and math.isnan(value) else None
        if shown is None:
            shown = _number(fmt, value * 1e3 if attr == "final_error_m" else value)
        lines.append(f"  {header:10s} {shown:>10s}  {r.case.label}")
    return "\n".join(lines)


def _worst(results: Sequence[CaseResult], attr: str) -> tuple[CaseResult, Any] | None:
    """The result with the worst value of ``attr`` (None/nan first where it means "never", else the largest)."""
    best: tuple[CaseResult, Any] | None = None
    for r in results:
        value = getattr(r, attr)
        if attr in _WORST_IS_NONE and value is None:
            return r, None
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        if best is None or value > best[1]:
            best = (r, value)
    return best
