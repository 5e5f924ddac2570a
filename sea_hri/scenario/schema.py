"""Scenarios: one closed-loop run described in a TOML file, validated, and built into objects.

A scenario names the robot, its task, the desired trajectory, the controller and its gains, the
human (a force profile or a virtual hand), obstacles, the rates and duration, measurement noise,
the controller's initial parameter estimates and the initial configuration. :func:`load_scenario`
parses and validates a file into a frozen :class:`Scenario` (every unknown key and bad value is a
:class:`~sea_hri.core.errors.ConfigError` naming the full dotted key, e.g. ``human.t1_s``);
:func:`build` turns it into a robot, plant, controller, human and trajectory.

Units are in the key names. Keys of *task quantities* take the unit of the robot's task: for a
Cartesian task (``position``, ``xy``, ``xz``, ``yz``, ``pose``) lengths end in ``_m``, forces in ``_N``,
stiffnesses in ``_N_per_m``, dampings in ``_Ns_per_m``; for a ``joint`` task (``x = q``) in
``_rad``, ``_Nm``, ``_Nm_per_rad``, ``_Nms_per_rad``. Using the other unit is an error.
On a ``pose`` task (position and orientation, 6 coordinates) the trajectory's keys are those of its
position path (3 entries, m) and ``trajectory.orientation_rpy_rad`` the orientation it holds; a
force vector (``magnitude_N``, ...) has 6 entries, a wrench ``[f; μ]`` (N for the first three, N·m
for the last three, world axes), and ``controller.intent.R_N`` bounds its force part ``‖f‖``.

Schema (``[table]``: keys; *italic* = optional, default in parentheses)::

    name = "paper_fig6"            # optional, default: the file name
    description = "..."            # optional

    [robot]
    source = "two_link"            # shipped name | example-robot-data name | URDF or robot .toml path
    sea_file = "x.sea.toml"        # optional SEA sidecar (paths relative to the scenario file)
    task = "xz"                    # optional: position | xy | xz | yz | pose | joint
    task_frame = "end_effector"    # optional
    locked_joints = ["..."]        # optional; held at 0, or {name = value_rad, ...} to hold each at a value
    task_offset_m = [0, 0, 0.1]    # optional: the task point in the task frame's axes [m]
    [robot.sea.defaults]           # optional SEA overrides, keys of sea_hri.model.robot (with units)
    link_damping_Nms_per_rad = 2.5
    [robot.sea.joints.joint1]      # optional, per joint
    stiffness_Nm_per_rad = 50.0

    [initial]                      # optional; give q0_rad OR x0_m / x0_rad (then solved by IK)
    q0_rad = [0.0, 1.0]
    x0_m = [0.19, 0.7]             # task-space start
    ik_seed_q_rad = [0.5, 1.5]     # IK seed (default: the robot's q0)

    [trajectory]
    kind = "circle"                # circle: center_m, radius_m, omega_rad_s, u, v, phase_rad
                                   # sinusoid: offset_m, amplitude_m, omega_rad_s, phase_rad
                                   # constant: x_m   (x_rad, offset_rad, ... for a joint task)
    orientation_rpy_rad = [3.14159, 0, 0]  # pose task only: the held orientation (roll, pitch, yaw
                                   # about world x, y, z: R = Rz Ry Rx); default: the task frame's
                                   # orientation at the initial configuration

    [controller]
    kind = "proposed"              # proposed | printed (the paper's law as printed) | impedance_switch | hard_switch
    saturate = true                # clip τ at the robot's torque limits (every controller)
    derivative_filter_rad_s = 50   # baselines only: filter of dθ_d/dt
    gains = "auto"                 # optional, instead of [controller.gains]: designed for the robot,
                                   # its SEAs and the control rate (sea_hri.control.tuning, as `sea-hri tune`)
    gains_stiffness_tolerance = 0  # with gains = "auto": the stiffness may be off by this fraction, in [0, 0.5)
                                   # (`sea-hri tune --stiffness-tolerance`)
    [controller.gains]             # the paper's symbols (defaults: section V-A)
    alpha_q_per_s, K_q_Nms_per_rad, L_q, alpha_theta_per_s, K_theta_Nms_per_rad, L_theta,
    beta_per_s, K_e_Nm_per_rad, L_o
    [controller.intent]
    measure = "force"              # force (R_N; R_Nm on a joint task) | tau_o (R_Nm, raw SEA torque, eq. 65)
                                   # | tau_ext (R_Nm, external torque from a momentum observer on tau_o)
    R_N = 2.0                      # radius of the region (9); inf: always robot-in-charge
                                   # (pose task: it bounds the force part |f| of the wrench)
    kappa = 0.7                    # (10)
    [controller.config]            # optional: other fields of ControllerConfig, by name (nested
                                   # tables for nested configs, e.g. [controller.config.engagement]);
                                   # D_q_lower_bound defaults to the robot's link damping D_q
    [controller.impedance_switch]  # kind = impedance_switch (Fig. 9)
    stiffness_high_N_per_m, damping_high_Ns_per_m, stiffness_low_N_per_m, damping_low_Ns_per_m
    [controller.hard_switch]       # kind = hard_switch (Fig. 14)
    proxy_stiffness_N_per_m, proxy_integral_N_per_ms, proxy_damping_Ns_per_m,
    proxy_time_constant_s, proxy_force_limit_N, damping_Ns_per_m
    # joint task: ..._Nm_per_rad, ..._Nm_per_rads, ..._Nms_per_rad, ..._Nm (same for the impedances)

    [human]
    kind = "ramp_hold"             # none | ramp_hold | sinusoid | pushes | virtual_hand
    # pose task: a force vector (magnitude_N, amplitude_N) is a wrench of 6 entries,
    # [f (N); moment (N·m)] at the task point in world axes
    # ramp_hold (64): t1_s, t2_s, ramp_s, magnitude_N
    # sinusoid:       amplitude_N, omega_rad_s, phase_rad
    # pushes:         [[human.pushes]] t1_s, t2_s, ramp_s, magnitude_N
    # hand_pushes:    stiffness_N_per_m, damping_Ns_per_m, max_force_N,
    #                 [[human.pushes]] t1_s, t2_s, ramp_s, offset_m  (a hand pushing the arm off its
    #                 path: sea_hri.interaction.virtual_hand.HandPushes)
    # virtual_hand:   obstacle (name), stiffness_N_per_m, damping_Ns_per_m, max_force_N,
    #                 reaction_time_s, grip_ramp_s, margin_m, zone_factor, release_hold_s,
    #                 detour_direction

    [[obstacles]]                  # optional, any number
    name = "box"; shape = "sphere" # sphere | box | cylinder | capsule
    position_m = [0.5, 0.0, 0.4]; radius_m = 0.05; size_m = [..]; length_m = ..; rpy_rad = [..]
    appears_at_s = 2.0; disappears_at_s = inf

    [simulation]
    duration_s = 20.0
    control_rate_hz = 1000.0       # the controller's rate (plant's zero-order-hold period)
    plant_dt_s = 1e-4              # optional integration step (1/control_rate_hz must be a multiple);
                                   # default: from the stiffest mode (sea_hri.sim.plant.stable_plant_step)
    integrator = "rk4"             # rk4 | heun | symplectic_euler
    saturate_torque = false        # clip τ at the SEA torque limits
    allow_start_in_collision = false  # run even if the arm starts inside an obstacle (else an error)

    [noise]                        # optional, standard deviations
    q_rad, dq_rad_s, theta_rad, dtheta_rad_s, force_N, seed

    [estimates]                    # optional, initial estimates as fractions of the truth
    psi_q_fraction = 1.0           # ψ̂_q(0) = fraction · ψ_q (inertial parameters, D_q)
    psi_theta_fraction = 1.0       # ψ̂_θ(0) = fraction · D_θ
    psi_q_wrong = "all"            # which entries of ψ̂_q(0) the fraction scales: all | gravity
                                   # (the inertial ones, link friction true) | friction (only D_q)
    K_fraction = 1.0               # the controller's SEA stiffness K as a fraction of the plant's

    [report]                       # optional
    path_tolerance_m = 0.01        # "on the path" / converged threshold (_rad for joint tasks)
    clearance_stride = 10          # clearance series every k-th step (the minimum is exact over all)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..control.baselines import HardSwitchConfig, ImpedanceSwitchConfig
from ..control.trajectory import Circle, Constant, HeldOrientation, Sinusoid, Trajectory
from ..control.tuning import check_stiffness_tolerance
from ..core.errors import ConfigError
from ..core.validation import positive
from ..interaction.obstacles import Obstacle
from ..interaction.virtual_hand import HandPush, VirtualHandConfig
from ..model.robot import SEA_KEYS, TASK_KINDS
from ..sim.integrators import METHODS as INTEGRATORS
from ..sim.noise import NoiseConfig
from ..sim.plant import integer_substeps

CONTROLLER_KINDS = ("proposed", "printed", "impedance_switch", "hard_switch")
HUMAN_KINDS = ("none", "ramp_hold", "sinusoid", "pushes", "hand_pushes", "virtual_hand")
TRAJECTORY_KINDS = ("circle", "sinusoid", "constant")
#: ``estimates.psi_q_wrong``: which entries of ``ψ̂_q(0)`` ``estimates.psi_q_fraction`` scales.
PSI_Q_WRONG = ("all", "gravity", "friction")

#: ``[controller.gains]`` keys -> :class:`sea_hri.control.gains.Gains` fields.
GAIN_KEYS: dict[str, str] = {
    "alpha_q_per_s": "alpha_q",
    "K_q_Nms_per_rad": "K_q",
    "L_q": "L_q",
    "gamma_p_per_s": "gamma_p",
    "alpha_theta_per_s": "alpha_theta",
    "K_theta_Nms_per_rad": "K_theta",
    "L_theta": "L_theta",
    "beta_per_s": "beta",
    "K_e_Nm_per_rad": "K_e",
    "L_o": "L_o",
}
VECTOR_GAINS = {"K_q", "L_q", "K_theta", "L_theta", "K_e", "L_o"}


def freeze(value: Any) -> Any:
    """A TOML value made hashable: tables as sorted ``((key, value), ...)``, arrays as tuples."""
    if isinstance(value, Mapping):
        return tuple(sorted((k, freeze(v)) for k, v in value.items()))
    if isinstance(value, list):
        return tuple(freeze(v) for v in value)
    return value


def thaw(value: Any) -> Any:
    """The inverse of :func:`freeze` for tables: ``((key, value), ...)`` back to a dict (arrays stay tuples)."""
    if (
        isinstance(value, tuple)
        and value
        and all(isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str) for v in value)
    ):
        return {k: thaw(v) for k, v in value}
    return value


# ---------------------------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RobotSection:
    """``[robot]``: which robot and task.

    Attributes:
        source: Shipped name, example-robot-data name, or a URDF / robot ``.toml`` path (resolved
            against the scenario's directory).
        sea_file: Optional SEA sidecar path.
        sea_defaults: ``[robot.sea.defaults]`` overrides as ``((key, value), ...)`` (SI keys of
            :mod:`sea_hri.model.robot`).
        sea_joints: ``[robot.sea.joints.NAME]`` overrides as ``((joint, ((key, value), ...)), ...)``.
        task: Task kind override (``None``: the robot description's).
        task_frame: Task frame override.
        locked_joints: Joints to lock as ``((name, value or None), ...)`` [rad or m] (``None``:
            the description's; a value ``None``: held at 0, or its nearest limit).
        task_offset_m: Task point in the task frame's axes [m] (``None``: the description's).
        task_kind: The task kind in effect (resolved without loading the robot).
    """

    source: str
    sea_file: str | None = None
    sea_defaults: tuple[tuple[str, float], ...] = ()
    sea_joints: tuple[tuple[str, tuple[tuple[str, float], ...]], ...] = ()
    task: str | None = None
    task_frame: str | None = None
    locked_joints: tuple[tuple[str, float | None], ...] | None = None
    task_offset_m: tuple[float, float, float] | None = None
    task_kind: str = "position"

    def __post_init__(self) -> None:
        if not self.source:
            raise ConfigError("robot.source must name a robot", key="robot.source")
        if self.task is not None and self.task not in TASK_KINDS:
            raise ConfigError(f"robot.task = {self.task!r} is unknown; known: {sorted(TASK_KINDS)}", key="robot.task")
        if self.task_kind not in TASK_KINDS:
            raise ConfigError(
                f"robot.task: task kind {self.task_kind!r} is unknown; known: {sorted(TASK_KINDS)}", key="robot.task"
            )
        for key, _ in self.sea_defaults:
            if key not in SEA_KEYS:
                raise ConfigError(
                    f"robot.sea.defaults.{key} is unknown; known: {sorted(SEA_KEYS)}", key=f"robot.sea.defaults.{key}"
                )
        for joint, values in self.sea_joints:
            for key, _ in values:
                if key not in SEA_KEYS:
                    where = f"robot.sea.joints.{joint}.{key}"
                    raise ConfigError(f"{where} is unknown; known: {sorted(SEA_KEYS)}", key=where)

    @property
    def m_cartesian(self) -> int | None:
        """Task dimension for a Cartesian task (``None`` for a joint task: it is ``n``)."""
        rows = TASK_KINDS[self.task_kind]
        return None if rows is None else len(rows)

    def sea_overrides(self) -> dict[str, dict[str, float]] | None:
        """Overrides in the form :func:`sea_hri.model.robot.load_robot` takes."""
        if not self.sea_defaults and not self.sea_joints:
            return None
        out: dict[str, dict[str, float]] = {"defaults": dict(self.sea_defaults)}
        for joint, values in self.sea_joints:
            out[joint] = dict(values)
        return out


@dataclass(frozen=True)
class InitialSection:
    """``[initial]``: initial configuration (at rest, motors at static equilibrium).

    Attributes:
        q0_rad: Joint coordinates [rad] (``None``: the robot's ``q0`` or the IK solution).
        x0: Task-space start (task units), solved by IK from ``ik_seed_q_rad``.
        ik_seed_q_rad: IK seed [rad] (``None``: the robot's ``q0``).
    """

    q0_rad: tuple[float, ...] | None = None
    x0: tuple[float, ...] | None = None
    ik_seed_q_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.q0_rad is not None and self.x0 is not None:
            raise ConfigError(
                "initial: give either initial.q0_rad or a task-space start initial.x0_m, not both", key="initial"
            )


@dataclass(frozen=True)
class TrajectorySection:
    """``[trajectory]``: the desired path (task units; see :mod:`sea_hri.control.trajectory`).

    Attributes:
        kind: ``circle`` | ``sinusoid`` | ``constant``.
        center, radius, omega_rad_s, u, v, phase_rad: circle ``x_d = c + r(sin(ωt+φ)u + cos(ωt+φ)v)``.
        offset, amplitude: sinusoid ``x_d = offset + amplitude sin(ωt + φ)``.
        x: constant point.
        orientation_rpy_rad: ``pose`` task only: the orientation held along the path, roll, pitch,
            yaw [rad] about the world axes x, y, z (``R = R_z(yaw) R_y(pitch) R_x(roll)``,
            ``pinocchio.rpy.rpyToMatrix``); ``None``: the task frame's orientation at the initial
            configuration.
    """

    kind: str
    center: tuple[float, ...] | None = None
    radius: float | None = None
    omega_rad_s: float = 0.0
    u: tuple[float, ...] | None = None
    v: tuple[float, ...] | None = None
    phase_rad: float = 0.0
    offset: tuple[float, ...] | None = None
    amplitude: tuple[float, ...] | None = None
    x: tuple[float, ...] | None = None
    orientation_rpy_rad: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.orientation_rpy_rad is not None and len(self.orientation_rpy_rad) != 3:
            raise ConfigError(
                f"trajectory.orientation_rpy_rad must be 3 angles [rad], got {self.orientation_rpy_rad!r}",
                key="trajectory.orientation_rpy_rad",
            )
        if self.kind not in TRAJECTORY_KINDS:
            raise ConfigError(
                f"trajectory.kind = {self.kind!r} is unknown; known: {list(TRAJECTORY_KINDS)}", key="trajectory.kind"
            )
        if self.kind == "circle" and (self.center is None or self.radius is None or self.radius <= 0):
            raise ConfigError(
                "trajectory: a circle needs trajectory.center_m and trajectory.radius_m > 0", key="trajectory"
            )
        if self.kind == "sinusoid" and (self.offset is None or self.amplitude is None):
            raise ConfigError(
                "trajectory: a sinusoid needs trajectory.offset_m and trajectory.amplitude_m", key="trajectory"
            )
        if self.kind == "constant" and self.x is None:
            raise ConfigError("trajectory: a constant needs trajectory.x_m", key="trajectory")

    def build(self, pose: bool = False) -> Trajectory:
        """The :mod:`sea_hri.control.trajectory` object (task units, time in s); ``pose``: the
        position path with the orientation held (:class:`~sea_hri.control.trajectory.HeldOrientation`)."""
        if pose:
            return HeldOrientation(self.build())
        if self.kind == "circle":
            assert self.center is not None and self.radius is not None  # checked in __post_init__
            return Circle(
                center=self.center, radius=self.radius, omega=self.omega_rad_s, u=self.u, v=self.v, phase=self.phase_rad
            )
        if self.kind == "sinusoid":
            assert self.offset is not None and self.amplitude is not None  # checked in __post_init__
            return Sinusoid(offset=self.offset, amplitude=self.amplitude, omega=self.omega_rad_s, phase=self.phase_rad)
        assert self.x is not None  # checked in __post_init__
        return Constant(self.x)


@dataclass(frozen=True)
class ControllerSection:
    """``[controller]``: controller kind, gains, intent and baseline parameters.

    Attributes:
        kind: ``proposed`` | ``printed`` (``ControllerConfig.printed()``: the paper's law as printed,
            ``[controller.config]`` on top) | ``impedance_switch`` | ``hard_switch``.
        gains: ``Gains`` fields given in the file, as ``((field, value), ...)`` (others: defaults).
        auto_gains: ``gains = "auto"``: the gains are designed for the robot
            (:func:`sea_hri.control.tuning.design_gains`) when the scenario is built.
        gains_stiffness_tolerance: With ``auto_gains``: the fraction by which the SEA stiffness may be off,
            in [0, 0.5) (``sea-hri tune --stiffness-tolerance``; 0: as if exact).
        intent: ``force`` | ``tau_o`` | ``tau_ext``.
        R: Region radius (9)/(65) [N or N·m], ≥ 0 (``inf`` allowed).
        R_key: The file key of ``R`` (``R_N`` or ``R_Nm``, from the measure and the task kind;
            empty: from the measure alone).
        kappa: ``κ`` of (10), in (0, 1).
        config: Other ``ControllerConfig`` fields, ``((field, value), ...)``.
        impedance: Fig. 9 baseline parameters (``impedance_switch`` only).
        hard: Fig. 14 baseline parameters (``hard_switch`` only).
        derivative_filter_rad_s: Baselines: bandwidth of the filtered ``θ_d'`` [rad/s].
        saturate: Clip ``τ`` at the robot's ``tau_max`` (``ControllerConfig.saturate`` of the
            proposed controller, ``SwitchCommon.saturate`` of the baselines).
    """

    kind: str = "proposed"
    gains: tuple[tuple[str, Any], ...] = ()
    auto_gains: bool = False
    gains_stiffness_tolerance: float = 0.0
    intent: str = "force"
    R: float = 2.0
    kappa: float = 0.7
    R_key: str = ""
    config: tuple[tuple[str, Any], ...] = ()
    impedance: ImpedanceSwitchConfig | None = None
    hard: HardSwitchConfig | None = None
    derivative_filter_rad_s: float = 50.0
    saturate: bool = True

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise ConfigError(
                f"controller.kind = {self.kind!r} is unknown; known: {list(CONTROLLER_KINDS)}", key="controller.kind"
            )
        check_stiffness_tolerance(self.gains_stiffness_tolerance, "controller.gains_stiffness_tolerance")
        if self.intent not in ("force", "tau_o", "tau_ext"):
            raise ConfigError(
                f"controller.intent.measure = {self.intent!r} is unknown; known: ['force', 'tau_o', 'tau_ext']",
                key="controller.intent.measure",
            )
        name = self.R_key or ("R_N" if self.intent == "force" else "R_Nm")
        key = f"controller.intent.{name}"
        positive(key, self.R, name[2:], allow_zero=True, allow_inf=True, key=key)
        if not (0.0 < self.kappa < 1.0):
            raise ConfigError(
                f"controller.intent.kappa must satisfy 0 < kappa < 1, got {self.kappa!r}", key="controller.intent.kappa"
            )
        key = "controller.derivative_filter_rad_s"
        positive(key, self.derivative_filter_rad_s, "rad/s", key=key)
        fields_ = set(GAIN_KEYS.values())
        for name, _ in self.gains:
            if name not in fields_:
                raise ConfigError(f"controller.gains: unknown gain {name!r}", key="controller.gains")

    def gain_values(self) -> dict[str, Any]:
        """``Gains`` keyword arguments (file values plus ``R``, ``kappa``)."""
        values = {k: (tuple(v) if isinstance(v, tuple) else v) for k, v in self.gains}
        values["R"] = self.R
        values["kappa"] = self.kappa
        return values


@dataclass(frozen=True)
class Push:
    """One ramp-hold push of ``[[human.pushes]]`` or the ``ramp_hold`` human (paper (64)).

    Attributes:
        t1_s: Start of the push [s]. t2_s: End of the release ramp [s]. ramp_s: Ramp duration [s].
        magnitude: Held force (task units: N, or N·m for a joint task).
    """

    t1_s: float
    t2_s: float
    ramp_s: float
    magnitude: tuple[float, ...]
    key: str = field(default="human", compare=False, repr=False)

    def __post_init__(self) -> None:
        if not self.ramp_s > 0:
            raise ConfigError(f"{self.key}.ramp_s must be > 0, got {self.ramp_s!r}", key=f"{self.key}.ramp_s")
        if self.t1_s < 0:
            raise ConfigError(f"{self.key}.t1_s must be >= 0, got {self.t1_s!r}", key=f"{self.key}.t1_s")
        if self.t2_s < self.t1_s + 2 * self.ramp_s:
            raise ConfigError(
                f"{self.key}.t2_s = {self.t2_s!r} must be >= t1_s + 2 ramp_s = {self.t1_s + 2 * self.ramp_s!r}",
                key=f"{self.key}.t2_s",
            )


@dataclass(frozen=True)
class HumanSection:
    """``[human]``: the human model.

    Attributes:
        kind: ``none`` | ``ramp_hold`` | ``sinusoid`` | ``pushes`` | ``hand_pushes`` | ``virtual_hand``.
        pushes: The pushes (``ramp_hold``: one; ``pushes``: one or more).
        hand_pushes: The :class:`~sea_hri.interaction.virtual_hand.HandPush` es of ``hand_pushes``.
        hand_stiffness, hand_damping, hand_max_force: ``K_h``, ``D_h``, ``F_max`` of ``hand_pushes``
            (task units: N/m, N·s/m, N; N·m/rad, N·m·s/rad, N·m for a joint task).
        amplitude: Sinusoid amplitude (task units: N or N·m).
        omega_rad_s, phase_rad: Sinusoid ``ω`` [rad/s] and ``φ`` [rad].
        hand: Virtual hand parameters (``virtual_hand``).
        obstacle: Name of the obstacle the hand guides around (``None``: the first one).
    """

    kind: str = "none"
    pushes: tuple[Push, ...] = ()
    amplitude: tuple[float, ...] | None = None
    omega_rad_s: float = 0.0
    phase_rad: float = 0.0
    hand: VirtualHandConfig | None = None
    obstacle: str | None = None
    hand_pushes: tuple[HandPush, ...] = ()
    hand_stiffness: float = 0.0
    hand_damping: float = 0.0
    hand_max_force: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in HUMAN_KINDS:
            raise ConfigError(f"human.kind = {self.kind!r} is unknown; known: {list(HUMAN_KINDS)}", key="human.kind")
        if self.kind in ("ramp_hold", "pushes") and not self.pushes:
            raise ConfigError(f"human: kind {self.kind!r} needs at least one push", key="human")
        if self.kind == "sinusoid" and self.amplitude is None:
            raise ConfigError("human.amplitude_N is required for a sinusoid", key="human.amplitude_N")
        if self.kind == "virtual_hand" and self.hand is None:
            raise ConfigError("human: kind 'virtual_hand' needs the hand parameters", key="human")
        if self.kind == "hand_pushes" and not self.hand_pushes:
            raise ConfigError("human: kind 'hand_pushes' needs at least one [[human.pushes]]", key="human")

    @property
    def force_dim(self) -> int | None:
        """Dimension of the force vectors given (``None`` for none / virtual hand)."""
        if self.pushes:
            return len(self.pushes[0].magnitude)
        if self.hand_pushes:
            return len(self.hand_pushes[0].offset)
        if self.amplitude is not None:
            return len(self.amplitude)
        return None


@dataclass(frozen=True)
class SimulationSection:
    """``[simulation]``: duration, rates, integrator.

    Attributes:
        duration_s: Simulated time [s], > 0.
        control_rate_hz: Control rate [Hz], > 0 (period ``1/control_rate_hz``).
        plant_dt_s: Plant integration step [s], > 0, dividing the control period; ``None``: the
            largest stable one (:func:`sea_hri.sim.plant.stable_plant_step`, chosen at build time).
        integrator: ``rk4`` | ``heun`` | ``symplectic_euler``.
        saturate_torque: Clip ``τ`` at the SEA torque limits in the plant.
        allow_start_in_collision: Run even if the arm starts inside an obstacle present at
            ``t = 0`` (without it ``sea-hri run`` refuses, naming the link and the obstacle).
    """

    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    plant_dt_s: float | None = None
    integrator: str = "rk4"
    saturate_torque: bool = False
    allow_start_in_collision: bool = False

    def __post_init__(self) -> None:
        for key, unit in (("duration_s", "s"), ("control_rate_hz", "Hz"), ("plant_dt_s", "s")):
            if getattr(self, key) is not None:
                positive(f"simulation.{key}", getattr(self, key), unit, key=f"simulation.{key}")
        if self.plant_dt_s is not None and integer_substeps(self.control_dt_s, self.plant_dt_s) is None:
            raise ConfigError(
                f"simulation.plant_dt_s = {self.plant_dt_s!r} s must divide the control period "
                f"1/simulation.control_rate_hz = {self.control_dt_s!r} s "
                f"(ratio {self.control_dt_s / self.plant_dt_s:.6g})",
                key="simulation.plant_dt_s",
            )
        if self.integrator not in INTEGRATORS:
            raise ConfigError(
                f"simulation.integrator = {self.integrator!r} is unknown; known: {list(INTEGRATORS)}",
                key="simulation.integrator",
            )

    @property
    def control_dt_s(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz


@dataclass(frozen=True)
class EstimatesSection:
    """``[estimates]``: initial parameter estimates as fractions of the truth.

    Attributes:
        psi_q_fraction: ``ψ̂_q(0) = fraction · ψ_q`` on the entries :attr:`psi_q_wrong` names, ≥ 0.
        psi_theta_fraction: ``ψ̂_θ(0) = fraction · D_θ``, ≥ 0.
        psi_q_wrong: Which entries of ``ψ̂_q(0)`` are scaled: ``"all"``; ``"gravity"``: the inertial
            parameters only (the link friction and any armature true); ``"friction"``: the link-friction
            entries ``D_q`` only.
        K_fraction: The SEA stiffness the controller is given, as a fraction of the plant's ``K``, > 0
            (the plant keeps the robot's ``K``).
    """

    psi_q_fraction: float = 1.0
    psi_theta_fraction: float = 1.0
    psi_q_wrong: str = "all"
    K_fraction: float = 1.0

    def __post_init__(self) -> None:
        for key in ("psi_q_fraction", "psi_theta_fraction"):
            positive(f"estimates.{key}", getattr(self, key), allow_zero=True, key=f"estimates.{key}")
        if self.psi_q_wrong not in PSI_Q_WRONG:
            raise ConfigError(
                f"estimates.psi_q_wrong = {self.psi_q_wrong!r} is unknown; known: {list(PSI_Q_WRONG)}",
                key="estimates.psi_q_wrong",
            )
        positive("estimates.K_fraction", self.K_fraction, key="estimates.K_fraction")


@dataclass(frozen=True)
class ReportSection:
    """``[report]``: how the run is summarized.

    Attributes:
        path_tolerance: Tracking-error norm below which the arm is "on the path" (task units:
            m, or rad for a joint task), > 0.
        clearance_stride: The clearance series (``clearance.npz``, plot) is evaluated every
            ``k``-th control step, ≥ 1; the smallest clearance is exact over every step anyway
            (:meth:`sea_hri.interaction.obstacles.ClearanceMonitor.over_log`).
    """

    path_tolerance: float = 0.01
    clearance_stride: int = 10

    def __post_init__(self) -> None:
        positive("report.path_tolerance", self.path_tolerance, key="report.path_tolerance")
        if (
            isinstance(self.clearance_stride, bool)
            or not isinstance(self.clearance_stride, int)
            or self.clearance_stride < 1
        ):
            raise ConfigError(
                f"report.clearance_stride must be >= 1, got {self.clearance_stride!r}", key="report.clearance_stride"
            )


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module doc for the file format).

    Attributes:
        name: Scenario name (default: file stem).
        description: Free text.
        robot, initial, trajectory, controller, human, simulation, noise, estimates, report: Sections.
        obstacles: The obstacles.
        path: The file it was read from (``None`` if built in code).
    """

    name: str
    robot: RobotSection
    trajectory: TrajectorySection
    description: str = ""
    initial: InitialSection = InitialSection()
    controller: ControllerSection = ControllerSection()
    human: HumanSection = HumanSection()
    obstacles: tuple[Obstacle, ...] = ()
    simulation: SimulationSection = SimulationSection()
    noise: NoiseConfig = NoiseConfig()
    estimates: EstimatesSection = EstimatesSection()
    report: ReportSection = ReportSection()
    path: Path | None = None

    def __post_init__(self) -> None:
        if not self.name:
            raise ConfigError("name must be a non-empty string", key="name")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ConfigError(f"obstacles: names must be unique, got {names}", key="obstacles")
        kind = self.robot.task_kind
        if kind == "joint" and self.obstacles:
            raise ConfigError(
                "obstacles: a joint-space task (robot.task = 'joint') cannot have Cartesian obstacles", key="obstacles"
            )
        if self.human.kind == "virtual_hand":
            if kind == "joint":
                raise ConfigError(
                    "human.kind = 'virtual_hand' needs a Cartesian task, the robot's task is 'joint'", key="human.kind"
                )
            if not self.obstacles:
                raise ConfigError(
                    "human.kind = 'virtual_hand' guides around an obstacle: add an [[obstacles]] table",
                    key="human.kind",
                )
            if self.human.obstacle is not None and self.human.obstacle not in names:
                raise ConfigError(
                    f"human.obstacle = {self.human.obstacle!r} is not an obstacle; obstacles: {names}",
                    key="human.obstacle",
                )
        m = self.robot.m_cartesian
        if kind != "pose" and self.trajectory.orientation_rpy_rad is not None:
            raise ConfigError(
                f"trajectory.orientation_rpy_rad is for a 'pose' task; the robot's task is {kind!r}",
                key="trajectory.orientation_rpy_rad",
            )
        if kind == "pose" and self.controller.kind in ("impedance_switch", "hard_switch"):
            raise ConfigError(
                f"controller.kind = {self.controller.kind!r}: the baselines' task impedances (N/m, N·s/m) would act "
                "on the orientation [rad] of a 'pose' task; use kind = 'proposed' or 'printed'",
                key="controller.kind",
            )
        if kind == "pose" and self.human.kind in ("virtual_hand", "hand_pushes"):
            raise ConfigError(
                f"human.kind = {self.human.kind!r} is a spring on the task coordinates, which on a 'pose' task "
                "include the orientation [rad]: use ramp_hold, pushes or sinusoid with a 6-entry wrench",
                key="human.kind",
            )
        if kind == "pose" and self.initial.x0 is not None:
            raise ConfigError(
                "initial.x0_m: a 'pose' task starts from initial.q0_rad (or the robot's q0), not a task-space start",
                key="initial.x0_m",
            )
        if m is not None:
            self._check_dim("trajectory", self.trajectory, 3 if kind == "pose" else m)
            dim = self.human.force_dim
            if dim is not None and dim not in (1, m):
                key = {"sinusoid": "human.amplitude_N", "hand_pushes": "human.pushes[0].offset_m"}.get(
                    self.human.kind,
                    "human.magnitude_N" if self.human.kind == "ramp_hold" else "human.pushes[0].magnitude_N",
                )
                raise ConfigError(f"{key} has {dim} entries; the task {kind!r} has {m} coordinates", key=key)
            if self.initial.x0 is not None and len(self.initial.x0) != m:
                raise ConfigError(
                    f"initial.x0_m has {len(self.initial.x0)} entries; the task {kind!r} has {m}", key="initial.x0_m"
                )

    @staticmethod
    def _check_dim(section: str, obj: Any, m: int) -> None:
        for name in ("center", "u", "v", "offset", "amplitude", "x"):
            value = getattr(obj, name, None)
            if (
                value is not None
                and len(value) not in (m,)
                and not (name in ("offset", "amplitude") and len(value) == 1)
            ):
                unit = "_m" if name in ("center", "offset", "amplitude", "x") else ""
                raise ConfigError(
                    f"{section}.{name}{unit} has {len(value)} entries; the task has {m} coordinates",
                    key=f"{section}.{name}{unit}",
                )

    @property
    def control_dt_s(self) -> float:
        """Control period [s]."""
        return self.simulation.control_dt_s

    def with_duration(self, duration_s: float) -> Scenario:
        """A copy with another duration (e.g. truncated for a test)."""
        return dataclasses.replace(self, simulation=dataclasses.replace(self.simulation, duration_s=duration_s))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level sections replaced (validated again)."""
        return dataclasses.replace(self, **changes)
