"""Scenarios: one closed-loop run described in a TOML file, validated, and built into objects.

A scenario names the robot, its task, the desired trajectory, the controller and its gains, the
human (a force profile or a virtual hand), obstacles, the rates and duration, measurement noise,
the controller's initial parameter estimates and the initial configuration. :func:`load_scenario`
parses and validates a file into a frozen :class:`Scenario` (every unknown key and bad value is a
:class:`~sea_hri.errors.ConfigError` naming the full dotted key, e.g. ``human.t1_s``);
:func:`build` turns it into a robot, plant, controller, human and trajectory.

Units are in the key names. Keys of *task quantities* take the unit of the robot's task: for a
Cartesian task (``position``, ``xy``, ``xz``, ``yz``) lengths end in ``_m``, forces in ``_N``,
stiffnesses in ``_N_per_m``, dampings in ``_Ns_per_m``; for a ``joint`` task (``x = q``) in
``_rad``, ``_Nm``, ``_Nm_per_rad``, ``_Nms_per_rad``. Using the other unit is an error.

Schema (``[table]``: keys; *italic* = optional, default in parentheses)::

    name = "paper_fig6"            # optional, default: the file name
    description = "..."            # optional

    [robot]
    source = "two_link"            # shipped name | example-robot-data name | URDF or robot .toml path
    sea_file = "x.sea.toml"        # optional SEA sidecar (paths relative to the scenario file)
    task = "xz"                    # optional: position | xy | xz | yz | joint
    task_frame = "end_effector"    # optional
    locked_joints = ["..."]        # optional
    [robot.sea.defaults]           # optional SEA overrides, keys of sea_hri.robot (with units)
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

    [controller]
    kind = "proposed"              # proposed | impedance_switch | hard_switch
    saturate = true                # clip τ at the robot's torque limits (every controller)
    derivative_filter_rad_s = 50   # baselines only: filter of dθ_d/dt
    [controller.gains]             # the paper's symbols (defaults: section V-A)
    alpha_q_per_s, K_q_Nms_per_rad, L_q, alpha_theta_per_s, K_theta_Nms_per_rad, L_theta,
    beta_per_s, K_e_Nm_per_rad, L_o
    [controller.intent]
    measure = "force"              # force (R_N) | tau_o (R_Nm, SEA output torque, eq. 65)
    R_N = 2.0                      # radius of the region (9); inf: always robot-in-charge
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
    # ramp_hold (64): t1_s, t2_s, ramp_s, magnitude_N
    # sinusoid:       amplitude_N, omega_rad_s, phase_rad
    # pushes:         [[human.pushes]] t1_s, t2_s, ramp_s, magnitude_N
    # hand_pushes:    stiffness_N_per_m, damping_Ns_per_m, max_force_N,
    #                 [[human.pushes]] t1_s, t2_s, ramp_s, offset_m  (a hand pushing the arm off its
    #                 path: sea_hri.virtual_hand.HandPushes)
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
    plant_dt_s = 1e-4              # integration step (1/control_rate_hz must be a multiple)
    integrator = "rk4"             # rk4 | heun | symplectic_euler
    saturate_torque = false        # clip τ at the SEA torque limits

    [noise]                        # optional, standard deviations
    q_rad, dq_rad_s, theta_rad, dtheta_rad_s, force_N, seed

    [estimates]                    # optional, initial estimates as fractions of the truth
    psi_q_fraction = 1.0           # ψ̂_q(0) = fraction · ψ_q (inertial parameters, D_q)
    psi_theta_fraction = 1.0       # ψ̂_θ(0) = fraction · D_θ

    [report]                       # optional
    path_tolerance_m = 0.01        # "on the path" / converged threshold (_rad for joint tasks)
    clearance_stride = 10          # clearance series every k-th step (the minimum is exact over all)
"""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .errors import ConfigError, SeaHriError
from .obstacles import SHAPES, Obstacle
from .integrators import METHODS as INTEGRATORS
from .plant import NoiseConfig, integer_substeps
from .robot import TASK_KINDS, SEA_KEYS, SEARobot, list_shipped_robots, shipped_robots_dir

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

CONTROLLER_KINDS = ("proposed", "impedance_switch", "hard_switch")
HUMAN_KINDS = ("none", "ramp_hold", "sinusoid", "pushes", "hand_pushes", "virtual_hand")
TRAJECTORY_KINDS = ("circle", "sinusoid", "constant")

#: Unit suffixes of task quantities: (Cartesian task, joint task).
TASK_UNITS: dict[str, tuple[str, str]] = {
    "length": ("m", "rad"),
    "force": ("N", "Nm"),
    "stiffness": ("N_per_m", "Nm_per_rad"),
    "damping": ("Ns_per_m", "Nms_per_rad"),
}

#: ``[controller.gains]`` keys -> :class:`sea_hri.control.gains.Gains` fields.
GAIN_KEYS: dict[str, str] = {
    "alpha_q_per_s": "alpha_q",
    "K_q_Nms_per_rad": "K_q",
    "L_q": "L_q",
    "alpha_theta_per_s": "alpha_theta",
    "K_theta_Nms_per_rad": "K_theta",
    "L_theta": "L_theta",
    "beta_per_s": "beta",
    "K_e_Nm_per_rad": "K_e",
    "L_o": "L_o",
}
_VECTOR_GAINS = {"K_q", "L_q", "K_theta", "L_theta", "K_e", "L_o"}


# ---------------------------------------------------------------------------------------------
# reading tables
# ---------------------------------------------------------------------------------------------
class _Table:
    """A TOML table being read: typed getters that name the dotted key; unknown keys are errors."""

    def __init__(self, doc: Any, path: str) -> None:
        if not isinstance(doc, Mapping):
            raise ConfigError(f"{path or 'scenario'} must be a table, got {type(doc).__name__}")
        self.doc = dict(doc)
        self.path = path
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def has(self, name: str) -> bool:
        return name in self.doc

    def raw(self, name: str, default: Any = None) -> Any:
        self.used.add(name)
        return self.doc.get(name, default)

    def number(self, name: str, default: float | None = None, *, required: bool = False, minimum: float | None = None,
               strict_min: bool = False, allow_inf: bool = False) -> float | None:
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise ConfigError(f"{self.key(name)} is required")
            return default
        value = self.doc[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
            raise ConfigError(f"{self.key(name)} must be a number, got {value!r}")
        value = float(value)
        if math.isinf(value) and not allow_inf:
            raise ConfigError(f"{self.key(name)} must be finite, got {value!r}")
        if minimum is not None and (value <= minimum if strict_min else value < minimum):
            raise ConfigError(f"{self.key(name)} must be {'>' if strict_min else '>='} {minimum:g}, got {value!r}")
        return value

    def integer(self, name: str, default: int, *, minimum: int = 0) -> int:
        self.used.add(name)
        value = self.doc.get(name, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise ConfigError(f"{self.key(name)} must be an integer >= {minimum}, got {value!r}")
        return value

    def string(self, name: str, default: str | None = None, *, required: bool = False,
               choices: Sequence[str] | None = None) -> str | None:
        self.used.add(name)
        if name not in self.doc:
            if required:
                hint = f" (one of {list(choices)})" if choices else ""
                raise ConfigError(f"{self.key(name)} is required{hint}")
            return default
        value = self.doc[name]
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{self.key(name)} must be a non-empty string, got {value!r}")
        if choices is not None and value not in choices:
            raise ConfigError(f"{self.key(name)} = {value!r} is unknown; known: {list(choices)}")
        return value

    def boolean(self, name: str, default: bool) -> bool:
        self.used.add(name)
        value = self.doc.get(name, default)
        if not isinstance(value, bool):
            raise ConfigError(f"{self.key(name)} must be true or false, got {value!r}")
        return value

    def vector(self, name: str, default: Sequence[float] | None = None, *, required: bool = False,
               size: int | None = None, allow_scalar: bool = False) -> tuple[float, ...] | None:
        self.used.add(name)
        if name not in self.doc:
            if required:
                raise ConfigError(f"{self.key(name)} is required")
            return None if default is None else tuple(default)
        value = self.doc[name]
        if allow_scalar and isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value]
        if not isinstance(value, (list, tuple)) or not value or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value):
            raise ConfigError(f"{self.key(name)} must be a list of finite numbers, got {value!r}")
        if size is not None and len(value) != size and not (allow_scalar and len(value) == 1):
            raise ConfigError(f"{self.key(name)} must have {size} entries, got {len(value)}")
        return tuple(float(v) for v in value)

    def table(self, name: str) -> "_Table":
        self.used.add(name)
        return _Table(self.doc.get(name, {}), self.key(name))

    def task_key(self, base: str, quantity: str, task_kind: str) -> str:
        """The key ``base_<unit>`` for the task's unit; the other unit's key is an error."""
        cart, joint = TASK_UNITS[quantity]
        right, wrong = (joint, cart) if task_kind == "joint" else (cart, joint)
        if f"{base}_{wrong}" in self.doc:
            raise ConfigError(
                f"{self.key(f'{base}_{wrong}')}: the robot's task is {task_kind!r}, whose {quantity} unit is "
                f"{right!r}: use {self.key(f'{base}_{right}')}"
            )
        return f"{base}_{right}"

    def finish(self) -> None:
        unknown = sorted(set(self.doc) - self.used)
        if unknown:
            where = self.path or "the top level"
            raise ConfigError(
                f"unknown key(s) {', '.join(self.key(k) for k in unknown)} in {where}; "
                f"known: {sorted(self.used)}"
            )


def _freeze(value: Any) -> Any:
    if isinstance(value, Mapping):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, list):
        return tuple(_freeze(v) for v in value)
    return value


def _thaw(value: Any) -> Any:
    if isinstance(value, tuple) and value and all(isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str)
                                                  for v in value):
        return {k: _thaw(v) for k, v in value}
    return value


# ---------------------------------------------------------------------------------------------
# sections
# ---------------------------------------------------------------------------------------------
def _is_number(value: Any) -> bool:
    """A real number (not a bool), finite or not."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@dataclass(frozen=True)
class RobotSection:
    """``[robot]``: which robot and task.

    Attributes:
        source: Shipped name, example-robot-data name, or a URDF / robot ``.toml`` path (resolved
            against the scenario's directory).
        sea_file: Optional SEA sidecar path.
        sea_defaults: ``[robot.sea.defaults]`` overrides as ``((key, value), ...)`` (SI keys of
            :mod:`sea_hri.robot`).
        sea_joints: ``[robot.sea.joints.NAME]`` overrides as ``((joint, ((key, value), ...)), ...)``.
        task: Task kind override (``None``: the robot description's).
        task_frame: Task frame override.
        locked_joints: Joints to lock (``None``: the description's).
        task_kind: The task kind in effect (resolved without loading the robot).
    """

    source: str
    sea_file: str | None = None
    sea_defaults: tuple[tuple[str, float], ...] = ()
    sea_joints: tuple[tuple[str, tuple[tuple[str, float], ...]], ...] = ()
    task: str | None = None
    task_frame: str | None = None
    locked_joints: tuple[str, ...] | None = None
    task_kind: str = "position"

    def __post_init__(self) -> None:
        if not self.source:
            raise ConfigError("robot.source must name a robot")
        if self.task is not None and self.task not in TASK_KINDS:
            raise ConfigError(f"robot.task = {self.task!r} is unknown; known: {sorted(TASK_KINDS)}")
        if self.task_kind not in TASK_KINDS:
            raise ConfigError(f"robot.task: task kind {self.task_kind!r} is unknown; known: {sorted(TASK_KINDS)}")
        for key, value in self.sea_defaults:
            if key not in SEA_KEYS:
                raise ConfigError(f"robot.sea.defaults.{key} is unknown; known: {sorted(SEA_KEYS)}")
        for joint, values in self.sea_joints:
            for key, value in values:
                if key not in SEA_KEYS:
                    raise ConfigError(f"robot.sea.joints.{joint}.{key} is unknown; known: {sorted(SEA_KEYS)}")

    @property
    def m_cartesian(self) -> int | None:
        """Task dimension for a Cartesian task (``None`` for a joint task: it is ``n``)."""
        rows = TASK_KINDS[self.task_kind]
        return None if rows is None else len(rows)

    def sea_overrides(self) -> dict[str, dict[str, float]] | None:
        """Overrides in the form :func:`sea_hri.robot.load_robot` takes."""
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
            raise ConfigError("initial: give either initial.q0_rad or a task-space start initial.x0_m, not both")


@dataclass(frozen=True)
class TrajectorySection:
    """``[trajectory]``: the desired path (task units; see :mod:`sea_hri.trajectory`).

    Attributes:
        kind: ``circle`` | ``sinusoid`` | ``constant``.
        center, radius, omega_rad_s, u, v, phase_rad: circle ``x_d = c + r(sin(ωt+φ)u + cos(ωt+φ)v)``.
        offset, amplitude: sinusoid ``x_d = offset + amplitude sin(ωt + φ)``.
        x: constant point.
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

    def __post_init__(self) -> None:
        if self.kind not in TRAJECTORY_KINDS:
            raise ConfigError(f"trajectory.kind = {self.kind!r} is unknown; known: {list(TRAJECTORY_KINDS)}")
        if self.kind == "circle" and (self.center is None or self.radius is None or self.radius <= 0):
            raise ConfigError("trajectory: a circle needs trajectory.center_m and trajectory.radius_m > 0")
        if self.kind == "sinusoid" and (self.offset is None or self.amplitude is None):
            raise ConfigError("trajectory: a sinusoid needs trajectory.offset_m and trajectory.amplitude_m")
        if self.kind == "constant" and self.x is None:
            raise ConfigError("trajectory: a constant needs trajectory.x_m")

    def build(self) -> Any:
        """The :mod:`sea_hri.trajectory` object."""
        from . import trajectory as tr

        if self.kind == "circle":
            return tr.Circle(center=self.center, radius=self.radius, omega=self.omega_rad_s, u=self.u, v=self.v,
                             phase=self.phase_rad)
        if self.kind == "sinusoid":
            return tr.Sinusoid(offset=self.offset, amplitude=self.amplitude, omega=self.omega_rad_s,
                               phase=self.phase_rad)
        return tr.Constant(self.x)


@dataclass(frozen=True)
class ControllerSection:
    """``[controller]``: controller kind, gains, intent and baseline parameters.

    Attributes:
        kind: ``proposed`` | ``impedance_switch`` | ``hard_switch``.
        gains: ``Gains`` fields given in the file, as ``((field, value), ...)`` (others: defaults).
        intent: ``force`` | ``tau_o``.
        R: Region radius (9)/(65) [N or N·m], ≥ 0 (``inf`` allowed).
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
    intent: str = "force"
    R: float = 2.0
    kappa: float = 0.7
    config: tuple[tuple[str, Any], ...] = ()
    impedance: Any = None
    hard: Any = None
    derivative_filter_rad_s: float = 50.0
    saturate: bool = True

    def __post_init__(self) -> None:
        if self.kind not in CONTROLLER_KINDS:
            raise ConfigError(f"controller.kind = {self.kind!r} is unknown; known: {list(CONTROLLER_KINDS)}")
        if self.intent not in ("force", "tau_o"):
            raise ConfigError(f"controller.intent.measure = {self.intent!r} is unknown; known: ['force', 'tau_o']")
        unit = "R_N" if self.intent == "force" else "R_Nm"
        if not (self.R >= 0):
            raise ConfigError(f"controller.intent.{unit} must be >= 0, got {self.R!r}")
        if not (0.0 < self.kappa < 1.0):
            raise ConfigError(f"controller.intent.kappa must satisfy 0 < kappa < 1, got {self.kappa!r}")
        if not (self.derivative_filter_rad_s > 0 and math.isfinite(self.derivative_filter_rad_s)):
            raise ConfigError(
                f"controller.derivative_filter_rad_s must be a finite number > 0, got {self.derivative_filter_rad_s!r}"
            )
        fields_ = set(GAIN_KEYS.values())
        for name, _ in self.gains:
            if name not in fields_:
                raise ConfigError(f"controller.gains: unknown gain {name!r}")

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
            raise ConfigError(f"{self.key}.ramp_s must be > 0, got {self.ramp_s!r}")
        if self.t1_s < 0:
            raise ConfigError(f"{self.key}.t1_s must be >= 0, got {self.t1_s!r}")
        if self.t2_s < self.t1_s + 2 * self.ramp_s:
            raise ConfigError(
                f"{self.key}.t2_s = {self.t2_s!r} must be >= t1_s + 2 ramp_s = {self.t1_s + 2 * self.ramp_s!r}"
            )


@dataclass(frozen=True)
class HumanSection:
    """``[human]``: the human model.

    Attributes:
        kind: ``none`` | ``ramp_hold`` | ``sinusoid`` | ``pushes`` | ``hand_pushes`` | ``virtual_hand``.
        pushes: The pushes (``ramp_hold``: one; ``pushes``: one or more).
        hand_pushes: The :class:`~sea_hri.virtual_hand.HandPush` es of ``hand_pushes``.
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
    hand: Any = None
    obstacle: str | None = None
    hand_pushes: tuple[Any, ...] = ()
    hand_stiffness: float = 0.0
    hand_damping: float = 0.0
    hand_max_force: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in HUMAN_KINDS:
            raise ConfigError(f"human.kind = {self.kind!r} is unknown; known: {list(HUMAN_KINDS)}")
        if self.kind in ("ramp_hold", "pushes") and not self.pushes:
            raise ConfigError(f"human: kind {self.kind!r} needs at least one push")
        if self.kind == "sinusoid" and self.amplitude is None:
            raise ConfigError("human.amplitude_N is required for a sinusoid")
        if self.kind == "virtual_hand" and self.hand is None:
            raise ConfigError("human: kind 'virtual_hand' needs the hand parameters")
        if self.kind == "hand_pushes" and not self.hand_pushes:
            raise ConfigError("human: kind 'hand_pushes' needs at least one [[human.pushes]]")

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
        plant_dt_s: Plant integration step [s], > 0, dividing the control period.
        integrator: ``rk4`` | ``heun`` | ``symplectic_euler``.
        saturate_torque: Clip ``τ`` at the SEA torque limits in the plant.
    """

    duration_s: float = 10.0
    control_rate_hz: float = 1000.0
    plant_dt_s: float = 1e-4
    integrator: str = "rk4"
    saturate_torque: bool = False

    def __post_init__(self) -> None:
        for key in ("duration_s", "control_rate_hz", "plant_dt_s"):
            value = getattr(self, key)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise ConfigError(f"simulation.{key} must be a finite number > 0, got {value!r}")
        if integer_substeps(self.control_dt_s, self.plant_dt_s) is None:
            raise ConfigError(
                f"simulation.plant_dt_s = {self.plant_dt_s!r} s must divide the control period "
                f"1/simulation.control_rate_hz = {self.control_dt_s!r} s "
                f"(ratio {self.control_dt_s / self.plant_dt_s:.6g})"
            )
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"simulation.integrator = {self.integrator!r} is unknown; known: {list(INTEGRATORS)}")

    @property
    def control_dt_s(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz


@dataclass(frozen=True)
class EstimatesSection:
    """``[estimates]``: initial parameter estimates as fractions of the truth.

    Attributes:
        psi_q_fraction: ``ψ̂_q(0) = fraction · ψ_q`` (inertial parameters and link friction), ≥ 0.
        psi_theta_fraction: ``ψ̂_θ(0) = fraction · D_θ``, ≥ 0.
    """

    psi_q_fraction: float = 1.0
    psi_theta_fraction: float = 1.0

    def __post_init__(self) -> None:
        for key in ("psi_q_fraction", "psi_theta_fraction"):
            value = getattr(self, key)
            if not (_is_number(value) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"estimates.{key} must be a finite number >= 0, got {value!r}")


@dataclass(frozen=True)
class ReportSection:
    """``[report]``: how the run is summarized.

    Attributes:
        path_tolerance: Tracking-error norm below which the arm is "on the path" (task units:
            m, or rad for a joint task), > 0.
        clearance_stride: The clearance series (``clearance.npz``, plot) is evaluated every
            ``k``-th control step, ≥ 1; the smallest clearance is exact over every step anyway
            (:meth:`sea_hri.obstacles.ClearanceMonitor.over_log`).
    """

    path_tolerance: float = 0.01
    clearance_stride: int = 10

    def __post_init__(self) -> None:
        if not (_is_number(self.path_tolerance) and math.isfinite(self.path_tolerance) and self.path_tolerance > 0):
            raise ConfigError(f"report.path_tolerance must be > 0, got {self.path_tolerance!r}")
        if isinstance(self.clearance_stride, bool) or not isinstance(self.clearance_stride, int) \
                or self.clearance_stride < 1:
            raise ConfigError(f"report.clearance_stride must be >= 1, got {self.clearance_stride!r}")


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
            raise ConfigError("name must be a non-empty string")
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ConfigError(f"obstacles: names must be unique, got {names}")
        kind = self.robot.task_kind
        if kind == "joint" and self.obstacles:
            raise ConfigError("obstacles: a joint-space task (robot.task = 'joint') cannot have Cartesian obstacles")
        if self.human.kind == "virtual_hand":
            if kind == "joint":
                raise ConfigError("human.kind = 'virtual_hand' needs a Cartesian task, the robot's task is 'joint'")
            if not self.obstacles:
                raise ConfigError("human.kind = 'virtual_hand' guides around an obstacle: add an [[obstacles]] table")
            if self.human.obstacle is not None and self.human.obstacle not in names:
                raise ConfigError(f"human.obstacle = {self.human.obstacle!r} is not an obstacle; obstacles: {names}")
        m = self.robot.m_cartesian
        if m is not None:
            self._check_dim("trajectory", self.trajectory, m)
            dim = self.human.force_dim
            if dim is not None and dim not in (1, m):
                key = {"sinusoid": "human.amplitude_N", "hand_pushes": "human.pushes[0].offset_m"}.get(
                    self.human.kind, "human.magnitude_N" if self.human.kind == "ramp_hold"
                    else "human.pushes[0].magnitude_N")
                raise ConfigError(f"{key} has {dim} entries; the task {kind!r} has {m} coordinates")
            if self.initial.x0 is not None and len(self.initial.x0) != m:
                raise ConfigError(f"initial.x0_m has {len(self.initial.x0)} entries; the task {kind!r} has {m}")

    @staticmethod
    def _check_dim(section: str, obj: Any, m: int) -> None:
        for name in ("center", "u", "v", "offset", "amplitude", "x"):
            value = getattr(obj, name, None)
            if value is not None and len(value) not in (m,) and not (name in ("offset", "amplitude") and len(value) == 1):
                unit = "_m" if name in ("center", "offset", "amplitude", "x") else ""
                raise ConfigError(f"{section}.{name}{unit} has {len(value)} entries; the task has {m} coordinates")

    @property
    def control_dt_s(self) -> float:
        """Control period [s]."""
        return self.simulation.control_dt_s

    def with_duration(self, duration_s: float) -> "Scenario":
        """A copy with another duration (e.g. truncated for a test)."""
        return dataclasses.replace(self, simulation=dataclasses.replace(self.simulation, duration_s=duration_s))

    def replace(self, **changes: Any) -> "Scenario":
        """A copy with top-level sections replaced (validated again)."""
        return dataclasses.replace(self, **changes)


# ---------------------------------------------------------------------------------------------
# parsing
# ---------------------------------------------------------------------------------------------
def _task_kind_of(source: str, base_dir: Path, task: str | None) -> str:
    """Task kind in effect, without loading the robot model."""
    if task is not None:
        return task
    candidate = Path(source)
    description: Path | None = None
    if candidate.suffix == ".toml":
        description = candidate if candidate.is_absolute() else base_dir / candidate
    elif not candidate.suffix and source in list_shipped_robots():
        description = shipped_robots_dir() / f"{source}.toml"
    if description is not None and description.is_file():
        try:
            doc = tomllib.loads(description.read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"robot.source: cannot read {description}: {exc}") from exc
        kind = doc.get("robot", {}).get("task", "position")
        return kind if isinstance(kind, str) else "position"
    return "position"


def _resolve_source(source: str, base_dir: Path) -> str:
    candidate = Path(source)
    if candidate.suffix in (".urdf", ".toml") and not candidate.is_absolute():
        resolved = base_dir / candidate
        if resolved.exists():
            return str(resolved)
    return source


def _parse_robot(t: _Table, base_dir: Path) -> RobotSection:
    source = t.string("source", required=True)
    source = _resolve_source(source, base_dir)
    sea_file = t.string("sea_file")
    if sea_file is not None and not Path(sea_file).is_absolute():
        sea_file = str(base_dir / sea_file)
    task = t.string("task", choices=sorted(TASK_KINDS))
    frame = t.string("task_frame")
    locked = t.raw("locked_joints")
    if locked is not None and (not isinstance(locked, list) or not all(isinstance(j, str) for j in locked)):
        raise ConfigError(f"robot.locked_joints must be a list of joint names, got {locked!r}")
    sea = t.table("sea")
    defaults = sea.table("defaults")
    defaults_values = tuple((k, defaults.number(k, required=True, minimum=0.0, allow_inf=True))
                            for k in sorted(defaults.doc) if k in SEA_KEYS)
    defaults.finish()
    joints = sea.table("joints")
    joint_values = []
    for joint in sorted(joints.doc):
        jt = joints.table(joint)
        joint_values.append((joint, tuple((k, jt.number(k, required=True, minimum=0.0, allow_inf=True))
                                          for k in sorted(jt.doc) if k in SEA_KEYS)))
        jt.finish()
    joints.finish()
    sea.finish()
    t.finish()
    return RobotSection(source=source, sea_file=sea_file, sea_defaults=defaults_values, sea_joints=tuple(joint_values),
                        task=task, task_frame=frame, locked_joints=None if locked is None else tuple(locked),
                        task_kind=_task_kind_of(source, base_dir, task))


def _parse_initial(t: _Table, kind: str) -> InitialSection:
    x_key = t.task_key("x0", "length", kind)
    section = InitialSection(q0_rad=t.vector("q0_rad"), x0=t.vector(x_key), ik_seed_q_rad=t.vector("ik_seed_q_rad"))
    t.finish()
    return section


def _parse_trajectory(t: _Table, kind: str) -> TrajectorySection:
    traj = t.string("kind", required=True, choices=TRAJECTORY_KINDS)
    values: dict[str, Any] = {"kind": traj}
    if traj == "circle":
        values["center"] = t.vector(t.task_key("center", "length", kind), required=True)
        values["radius"] = t.number(t.task_key("radius", "length", kind), required=True, minimum=0.0,
                                    strict_min=True)
        values["omega_rad_s"] = t.number("omega_rad_s", required=True)
        values["u"] = t.vector("u")
        values["v"] = t.vector("v")
        values["phase_rad"] = t.number("phase_rad", 0.0)
    elif traj == "sinusoid":
        values["offset"] = t.vector(t.task_key("offset", "length", kind), required=True, allow_scalar=True)
        values["amplitude"] = t.vector(t.task_key("amplitude", "length", kind), required=True, allow_scalar=True)
        values["omega_rad_s"] = t.number("omega_rad_s", required=True)
        values["phase_rad"] = t.number("phase_rad", 0.0)
    else:
        values["x"] = t.vector(t.task_key("x", "length", kind), required=True, allow_scalar=True)
    t.finish()
    return TrajectorySection(**values)


def _dataclass_from_table(cls: type, t: _Table, extra: Mapping[str, Any] | None = None,
                          skip: Sequence[str] = ()) -> Any:
    """Build a frozen dataclass from a table whose keys are its field names (nested tables for
    nested dataclass fields); unknown keys name the dotted path."""
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls) if f.init and f.name not in skip and f.name != "key"}
    values: dict[str, Any] = dict(extra or {})
    for name in list(t.doc):
        if name not in known:
            continue
        hint = hints.get(name)
        nested = _dataclass_type(hint)
        if nested is not None and isinstance(t.doc[name], Mapping):
            values[name] = _dataclass_from_table(nested, t.table(name))
            continue
        value = t.raw(name)
        if isinstance(value, list):
            value = tuple(value)
        values[name] = value
    t.finish()
    try:
        if any(f.name == "key" for f in dataclasses.fields(cls)):
            values["key"] = t.path
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(f"{t.path}: {exc}") from exc
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{t.path}: {exc}") from exc


def _dataclass_type(hint: Any) -> type | None:
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return hint
    for arg in typing.get_args(hint):
        if dataclasses.is_dataclass(arg) and isinstance(arg, type):
            return arg
    return None


def _parse_controller(t: _Table, kind: str) -> ControllerSection:
    from .control.baselines import HardSwitchConfig, ImpedanceSwitchConfig

    ctrl = t.string("kind", "proposed", choices=CONTROLLER_KINDS)
    gains_t = t.table("gains")
    gains: list[tuple[str, Any]] = []
    for key, fld in GAIN_KEYS.items():
        if not gains_t.has(key):
            continue
        if fld in _VECTOR_GAINS:
            value = gains_t.vector(key, allow_scalar=True)
            gains.append((fld, value[0] if len(value) == 1 else value))
        else:
            gains.append((fld, gains_t.number(key, minimum=0.0, strict_min=True)))
    gains_t.finish()
    intent_t = t.table("intent")
    measure = intent_t.string("measure", "force", choices=("force", "tau_o"))
    right, wrong = ("R_N", "R_Nm") if measure == "force" else ("R_Nm", "R_N")
    if intent_t.has(wrong):
        raise ConfigError(
            f"controller.intent.{wrong}: the measure {measure!r} has its radius in "
            f"{'N' if measure == 'force' else 'N·m'}: use controller.intent.{right}"
        )
    R = intent_t.number(right, 2.0, minimum=0.0, allow_inf=True)
    kappa = intent_t.number("kappa", 0.7)
    intent_t.finish()
    config_t = t.table("config")
    config = tuple((k, _freeze(v)) for k, v in sorted(config_t.doc.items()))
    config_t.used.update(config_t.doc)
    impedance = hard = None
    if ctrl == "impedance_switch":
        impedance = _task_unit_dataclass(ImpedanceSwitchConfig, t.table("impedance_switch"), kind)
    elif t.has("impedance_switch"):
        raise ConfigError("controller.impedance_switch is only read when controller.kind = 'impedance_switch'")
    if ctrl == "hard_switch":
        hard = _task_unit_dataclass(HardSwitchConfig, t.table("hard_switch"), kind)
    elif t.has("hard_switch"):
        raise ConfigError("controller.hard_switch is only read when controller.kind = 'hard_switch'")
    filt = t.number("derivative_filter_rad_s", 50.0, minimum=0.0, strict_min=True)
    saturate = t.boolean("saturate", True)
    if "saturate" in config_t.doc:
        raise ConfigError("controller.config.saturate: set controller.saturate instead")
    t.finish()
    return ControllerSection(kind=ctrl, gains=tuple(gains), intent=measure, R=R, kappa=kappa, config=config,
                             impedance=impedance, hard=hard, derivative_filter_rad_s=filt, saturate=saturate)


_JOINT_UNIT = {"_N_per_ms": "_Nm_per_rads", "_N_per_m": "_Nm_per_rad", "_Ns_per_m": "_Nms_per_rad", "_N": "_Nm"}


def _task_unit_dataclass(cls: type, t: _Table, kind: str) -> Any:
    """A baseline config whose field names carry Cartesian units; for a joint task the file uses
    the joint units (``_Nm_per_rad``, ``_Nms_per_rad``, ``_Nm``, ``_Nm_per_rads``)."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name == "key":
            continue
        name = f.name
        suffix = next((s for s in _JOINT_UNIT if name.endswith(s)), None)
        file_key = name
        if suffix is not None and kind == "joint":
            file_key = name[: -len(suffix)] + _JOINT_UNIT[suffix]
            if t.has(name):
                raise ConfigError(f"{t.key(name)}: the robot's task is 'joint': use {t.key(file_key)}")
        elif suffix is not None and t.has(name[: -len(suffix)] + _JOINT_UNIT[suffix]):
            raise ConfigError(
                f"{t.key(name[: -len(suffix)] + _JOINT_UNIT[suffix])}: the robot's task is {kind!r}: use {t.key(name)}"
            )
        if t.has(file_key):
            values[name] = t.number(file_key, minimum=0.0)
    t.finish()
    return cls(**values, key=t.path)


def _parse_push(t: _Table, kind: str) -> Push:
    mag_key = t.task_key("magnitude", "force", kind)
    push = Push(t1_s=t.number("t1_s", required=True), t2_s=t.number("t2_s", required=True),
                ramp_s=t.number("ramp_s", 0.004, minimum=0.0, strict_min=True),
                magnitude=t.vector(mag_key, required=True, allow_scalar=True), key=t.path)
    t.finish()
    return push


def _parse_human(t: _Table, kind: str) -> HumanSection:
    from .virtual_hand import VirtualHandConfig

    hk = t.string("kind", "none", choices=HUMAN_KINDS)
    if hk == "none":
        t.finish()
        return HumanSection()
    if hk == "ramp_hold":
        push = _parse_push(t, kind)
        return HumanSection(kind=hk, pushes=(push,))
    if hk == "sinusoid":
        amp = t.vector(t.task_key("amplitude", "force", kind), required=True, allow_scalar=True)
        section = HumanSection(kind=hk, amplitude=amp, omega_rad_s=t.number("omega_rad_s", required=True),
                               phase_rad=t.number("phase_rad", 0.0))
        t.finish()
        return section
    if hk == "pushes":
        raw = t.raw("pushes")
        if not isinstance(raw, list) or not raw:
            raise ConfigError("human.pushes must be an array of tables [[human.pushes]] with t1_s, t2_s, ...")
        pushes = tuple(_parse_push(_Table(p, f"human.pushes[{i}]"), kind) for i, p in enumerate(raw))
        t.finish()
        return HumanSection(kind=hk, pushes=pushes)
    if hk == "hand_pushes":
        from .virtual_hand import HandPush

        values = {
            "hand_stiffness": t.number(t.task_key("stiffness", "stiffness", kind), required=True, minimum=0.0,
                                       strict_min=True),
            "hand_damping": t.number(t.task_key("damping", "damping", kind), 0.0, minimum=0.0),
            "hand_max_force": t.number(t.task_key("max_force", "force", kind), required=True, minimum=0.0,
                                       strict_min=True),
        }
        raw = t.raw("pushes")
        if not isinstance(raw, list) or not raw:
            raise ConfigError("human.pushes must be an array of tables [[human.pushes]] with t1_s, t2_s, ramp_s, "
                              f"offset_{TASK_UNITS['length'][kind == 'joint']}")
        pushes = []
        for i, doc_i in enumerate(raw):
            pt = _Table(doc_i, f"human.pushes[{i}]")
            pushes.append(HandPush(t1_s=pt.number("t1_s", required=True), t2_s=pt.number("t2_s", required=True),
                                   ramp_s=pt.number("ramp_s", 0.2, minimum=0.0, strict_min=True),
                                   offset=pt.vector(pt.task_key("offset", "length", kind), required=True,
                                                    allow_scalar=True), key=pt.path))
            pt.finish()
        t.finish()
        return HumanSection(kind=hk, hand_pushes=tuple(pushes), **values)
    obstacle = t.string("obstacle")
    t.used.add("kind")
    sub = _Table({k: v for k, v in t.doc.items() if k not in ("kind", "obstacle")}, t.path)
    hand = _dataclass_from_table(VirtualHandConfig, sub)
    t.used.update(sub.used)
    t.finish()
    return HumanSection(kind=hk, hand=hand, obstacle=obstacle)


def _parse_obstacle(t: _Table, index: int) -> Obstacle:
    name = t.string("name", f"obstacle{index}")
    shape = t.string("shape", required=True, choices=sorted(SHAPES))
    values: dict[str, Any] = {
        "name": name, "shape": shape, "position_m": t.vector("position_m", required=True, size=3),
        "rpy_rad": t.vector("rpy_rad", (0.0, 0.0, 0.0), size=3),
        "appears_at_s": t.number("appears_at_s", 0.0, minimum=0.0),
        "disappears_at_s": t.number("disappears_at_s", math.inf, allow_inf=True),
    }
    for key in ("radius_m", "length_m"):
        if t.has(key):
            if key not in SHAPES[shape]:
                raise ConfigError(f"{t.key(key)}: a {shape} has no {key}; it needs {list(SHAPES[shape])}")
            values[key] = t.number(key, minimum=0.0, strict_min=True)
        elif key in SHAPES[shape]:
            raise ConfigError(f"{t.key(key)} is required for a {shape}")
    if t.has("size_m"):
        if shape != "box":
            raise ConfigError(f"{t.key('size_m')}: a {shape} has no size_m; it needs {list(SHAPES[shape])}")
        values["size_m"] = t.vector("size_m", size=3)
    t.finish()
    return Obstacle(**values, key=t.path)


def _table_from_toml(text: str, where: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML: {exc}") from exc


def parse_scenario(doc: Mapping[str, Any], *, name: str = "scenario", base_dir: Path | str = ".",
                   path: Path | None = None) -> Scenario:
    """Validate a scenario document (the parsed TOML) into a :class:`Scenario`.

    Args:
        doc: The TOML document as a mapping.
        name: Default name (when the document has no ``name``).
        base_dir: Directory relative paths are resolved against.
        path: The file the document came from (for messages and :attr:`Scenario.path`).

    Raises:
        ConfigError: unknown key or bad value; the message names the dotted key.
    """
    base = Path(base_dir)
    top = _Table(doc, "")
    scenario_name = top.string("name", name)
    description = top.string("description", "") or ""
    if not top.has("robot"):
        raise ConfigError("robot is required: a [robot] table with source = <robot name or URDF path>")
    robot = _parse_robot(top.table("robot"), base)
    kind = robot.task_kind
    initial = _parse_initial(top.table("initial"), kind)
    if not top.has("trajectory"):
        raise ConfigError("trajectory is required: a [trajectory] table with kind = circle | sinusoid | constant")
    trajectory = _parse_trajectory(top.table("trajectory"), kind)
    controller = _parse_controller(top.table("controller"), kind)
    human = _parse_human(top.table("human"), kind)
    raw_obstacles = top.raw("obstacles", [])
    if not isinstance(raw_obstacles, list):
        raise ConfigError("obstacles must be an array of tables [[obstacles]]")
    obstacles = tuple(_parse_obstacle(_Table(o, f"obstacles[{i}]"), i) for i, o in enumerate(raw_obstacles))
    sim_t = top.table("simulation")
    simulation = SimulationSection(
        duration_s=sim_t.number("duration_s", required=True, minimum=0.0, strict_min=True),
        control_rate_hz=sim_t.number("control_rate_hz", 1000.0, minimum=0.0, strict_min=True),
        plant_dt_s=sim_t.number("plant_dt_s", 1e-4, minimum=0.0, strict_min=True),
        integrator=sim_t.string("integrator", "rk4", choices=INTEGRATORS),
        saturate_torque=sim_t.boolean("saturate_torque", False),
    )
    sim_t.finish()
    noise_t = top.table("noise")
    noise = NoiseConfig(**{k: noise_t.number(k, 0.0, minimum=0.0) for k in
                            ("q_rad", "dq_rad_s", "theta_rad", "dtheta_rad_s", "force_N")},
                         seed=noise_t.integer("seed", 0))
    noise_t.finish()
    est_t = top.table("estimates")
    estimates = EstimatesSection(psi_q_fraction=est_t.number("psi_q_fraction", 1.0, minimum=0.0),
                                 psi_theta_fraction=est_t.number("psi_theta_fraction", 1.0, minimum=0.0))
    est_t.finish()
    rep_t = top.table("report")
    report = ReportSection(
        path_tolerance=rep_t.number(rep_t.task_key("path_tolerance", "length", kind), 0.01, minimum=0.0,
                                    strict_min=True),
        clearance_stride=rep_t.integer("clearance_stride", 10, minimum=1),
    )
    rep_t.finish()
    top.finish()
    return Scenario(name=scenario_name, description=description, robot=robot, initial=initial, trajectory=trajectory,
                    controller=controller, human=human, obstacles=obstacles, simulation=simulation, noise=noise,
                    estimates=estimates, report=report, path=path)


def shipped_scenarios_dir() -> Path | None:
    """Directory of the shipped scenarios (``scenarios/`` of the source tree or the wheel)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "scenarios", here.parent / "scenarios"):
        if candidate.is_dir():
            return candidate
    return None


def list_shipped_scenarios() -> list[str]:
    """Names of the shipped scenario files."""
    directory = shipped_scenarios_dir()
    return sorted(p.stem for p in directory.glob("*.toml")) if directory else []


def resolve_scenario_path(source: str | Path) -> Path:
    """A scenario file path: ``source`` itself, or a shipped scenario of that name.

    Raises:
        ConfigError: no such file and no shipped scenario of that name.
    """
    path = Path(source)
    if path.is_file():
        return path
    directory = shipped_scenarios_dir()
    if directory is not None and not path.suffix and (directory / f"{source}.toml").is_file():
        return directory / f"{source}.toml"
    known = ", ".join(list_shipped_scenarios())
    raise ConfigError(f"scenario file {str(source)!r} not found (shipped scenarios: {known})")


def load_scenario(source: str | Path) -> Scenario:
    """Read and validate a scenario file (or a shipped scenario by name).

    Raises:
        ConfigError: missing file, invalid TOML, unknown key or bad value (message names the key).
    """
    path = resolve_scenario_path(source)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from exc
    doc = _table_from_toml(text, str(path))
    try:
        return parse_scenario(doc, name=path.stem, base_dir=path.parent, path=path)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


# ---------------------------------------------------------------------------------------------
# building
# ---------------------------------------------------------------------------------------------
@dataclass
class Setup:
    """What :func:`build` makes from a scenario.

    Attributes:
        scenario: The scenario.
        robot: The SEA robot.
        trajectory: Desired trajectory.
        human: Human model.
        controller: The controller (proposed or baseline).
        plant: The simulated plant.
        obstacles: The obstacles.
        q0: Initial joint coordinates [rad].
        gains: The ``Gains`` in effect.
        hand: The virtual hand (``None`` unless ``human.kind = virtual_hand``).
    """

    scenario: Scenario
    robot: SEARobot
    trajectory: Any
    human: Any
    controller: Any
    plant: Any
    obstacles: tuple[Obstacle, ...]
    q0: np.ndarray
    gains: Any
    hand: Any = None


def build_robot(scenario: Scenario) -> SEARobot:
    """Load the scenario's robot.

    Raises:
        ConfigError: the robot cannot be loaded (message names ``robot.source`` and the cause).
    """
    from .robot import load_robot

    r = scenario.robot
    try:
        return load_robot(r.source, sea_file=r.sea_file, sea_overrides=r.sea_overrides(),
                          locked_joints=list(r.locked_joints) if r.locked_joints is not None else None,
                          task_frame=r.task_frame, task=r.task)
    except SeaHriError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"robot.source = {r.source!r}: {exc}") from exc


def solve_ik(robot: SEARobot, x_target: Sequence[float], q_seed: Sequence[float], *, tol: float = 1e-9,
             max_iter: int = 200, damping: float = 1e-6) -> np.ndarray:
    """Joint coordinates [rad] putting the task frame at ``x_target`` (task units), by damped
    Newton steps ``Δq = Jᵀ(JJᵀ + λ²I)⁻¹ (x* − x(q))`` from ``q_seed``, clipped to the joint limits.

    Raises:
        ConfigError: no convergence (``initial.x0_m`` out of reach); the message gives the residual.
    """
    from .kinematics import TaskKinematics

    kin = TaskKinematics(robot)
    target = np.asarray(x_target, dtype=float)
    q = np.array(q_seed, dtype=float)
    lower, upper = robot.lower_limits, robot.upper_limits
    zero = np.zeros(robot.n)
    residual = math.inf
    for _ in range(max_iter):
        kin.update(q, zero)
        err = target - kin.x
        residual = float(np.linalg.norm(err))
        if residual < tol:
            return q
        A = kin.J @ kin.J.T
        A.flat[:: A.shape[0] + 1] += damping
        step = kin.J.T @ np.linalg.solve(A, err)
        norm = float(np.linalg.norm(step))
        if norm > 0.5:
            step *= 0.5 / norm
        q = np.clip(q + step, lower, upper)
    unit = "rad" if robot.task.kind == "joint" else "m"
    raise ConfigError(
        f"initial.x0_{unit} = {list(target)}: inverse kinematics did not converge from {list(np.round(q_seed, 4))} "
        f"(residual {residual:.3g} {unit} after {max_iter} iterations): out of reach?"
    )


def initial_configuration(scenario: Scenario, robot: SEARobot) -> np.ndarray:
    """Initial joint coordinates [rad]: ``initial.q0_rad``, the IK solution of ``initial.x0``,
    or the robot's ``q0``.

    Raises:
        ConfigError: wrong length (names the key) or IK failure.
    """
    init = scenario.initial
    n = robot.n
    if init.q0_rad is not None:
        if len(init.q0_rad) != n:
            raise ConfigError(f"initial.q0_rad has {len(init.q0_rad)} entries; robot {robot.name!r} has {n} joints")
        return np.array(init.q0_rad)
    if init.x0 is not None:
        if len(init.x0) != robot.m:
            unit = "rad" if robot.task.kind == "joint" else "m"
            raise ConfigError(f"initial.x0_{unit} has {len(init.x0)} entries; the task has {robot.m} coordinates")
        seed = init.ik_seed_q_rad if init.ik_seed_q_rad is not None else robot.q0
        if len(seed) != n:
            raise ConfigError(f"initial.ik_seed_q_rad has {len(seed)} entries; robot {robot.name!r} has {n} joints")
        return solve_ik(robot, init.x0, seed)
    return np.array(robot.q0)


def _name_gain_keys(message: str) -> str:
    """Rewrite ``gain K_q`` (a ``Gains`` field) as the scenario key ``controller.gains.K_q_Nms_per_rad``."""
    for file_key, fld in GAIN_KEYS.items():
        message = message.replace(f"gain {fld} ", f"controller.gains.{file_key} ")
    return message.replace("gain R ", "controller.intent.R ").replace("gain kappa ", "controller.intent.kappa ")


def build_gains(scenario: Scenario, robot: SEARobot | None = None) -> Any:
    """The :class:`sea_hri.control.gains.Gains` of the scenario.

    Args:
        scenario: The scenario.
        robot: If given, per-joint gains must have 1 or ``n`` entries (``L_q``: 1 or ``p``, the
            number of parameters of ``ψ_q``).

    Raises:
        ConfigError: invalid gain; the message names the ``controller.gains`` key.
    """
    from .control.gains import Gains

    if robot is not None:
        inverse = {fld: key for key, fld in GAIN_KEYS.items()}
        for fld, value in scenario.controller.gains:
            if not isinstance(value, tuple) or len(value) == 1:
                continue
            if fld == "L_q":
                from .regressor import Regressors

                allowed = (Regressors(robot).p,)  # one per parameter of ψ_q
            else:
                allowed = (robot.n,)
            if len(value) not in allowed:
                raise ConfigError(
                    f"controller.gains.{inverse[fld]} has {len(value)} entries; give 1 or "
                    f"{' or '.join(map(str, allowed))} (robot {robot.name!r} has {robot.n} joints)"
                )

    try:
        return Gains(**scenario.controller.gain_values())
    except ConfigError as exc:
        raise type(exc)(_name_gain_keys(str(exc))) from exc


def build_human(scenario: Scenario, robot: SEARobot, trajectory: Any) -> tuple[Any, Any]:
    """``(human model, virtual hand or None)``.

    Raises:
        ConfigError: force vectors of the wrong dimension (names the key).
    """
    from . import human as hm

    h = scenario.human
    m = robot.m
    unit = "Nm" if robot.task.kind == "joint" else "N"
    for i, push in enumerate(h.pushes):
        if len(push.magnitude) not in (1, m):
            raise ConfigError(f"{push.key}.magnitude_{unit} has {len(push.magnitude)} entries; the task has {m}")
    if h.kind == "none":
        return hm.NoHuman(), None
    if h.kind == "ramp_hold":
        p = h.pushes[0]
        return hm.RampHoldForce(p.t1_s, p.t2_s, p.ramp_s, np.broadcast_to(p.magnitude, (m,))), None
    if h.kind == "pushes":
        return hm.PiecewiseForce([hm.RampHoldForce(p.t1_s, p.t2_s, p.ramp_s, np.broadcast_to(p.magnitude, (m,)))
                                  for p in h.pushes]), None
    if h.kind == "hand_pushes":
        from .virtual_hand import HandPushes

        return HandPushes(trajectory, h.hand_pushes, h.hand_stiffness, h.hand_damping, h.hand_max_force), None
    if h.kind == "sinusoid":
        if len(h.amplitude) not in (1, m):
            raise ConfigError(f"human.amplitude_{unit} has {len(h.amplitude)} entries; the task has {m}")
        return hm.SinusoidForce(np.broadcast_to(h.amplitude, (m,)), h.omega_rad_s, h.phase_rad), None
    from .obstacles import task_point
    from .virtual_hand import VirtualHand

    obstacle = next(o for o in scenario.obstacles if h.obstacle in (None, o.name))
    hand = VirtualHand(trajectory, task_point(robot, obstacle.position_m), obstacle.bounding_radius_m, h.hand,
                       appears_at_s=obstacle.appears_at_s, disappears_at_s=obstacle.disappears_at_s,
                       horizon_s=scenario.simulation.duration_s)
    return hand, hand


def _controller_config(scenario: Scenario, gains: Any, robot: SEARobot) -> Any:
    """``ControllerConfig`` from ``[controller.config]`` plus the gains, rate and intent.

    ``D_q_lower_bound`` (the friction bound of the gain conditions) defaults to the robot's
    link damping ``D_q`` from its SEA parameters (the simulated truth).
    """
    from .control import ControllerConfig

    c = scenario.controller
    t = _Table(_thaw(c.config) if c.config else {}, "controller.config")
    extra: dict[str, Any] = {"gains": gains, "control_dt_s": scenario.control_dt_s, "intent": c.intent,
                             "saturate": c.saturate}
    if not t.has("D_q_lower_bound"):
        extra["D_q_lower_bound"] = tuple(float(v) for v in robot.sea.D_q)
    for reserved in ("gains", "control_dt_s", "intent"):
        if t.has(reserved):
            raise ConfigError(f"controller.config.{reserved} is set elsewhere in the scenario "
                              f"({'controller.gains' if reserved == 'gains' else 'simulation.control_rate_hz' if reserved == 'control_dt_s' else 'controller.intent.measure'})")
    return _dataclass_from_table(ControllerConfig, t, extra=extra)


def build_controller(scenario: Scenario, robot: SEARobot, trajectory: Any, gains: Any) -> Any:
    """The controller the scenario asks for (proposed: ``HRIController``; baselines of
    :mod:`sea_hri.control.baselines`)."""
    c = scenario.controller
    est = scenario.estimates
    if c.kind == "proposed":
        from .control import HRIController
        from .regressor import true_parameters

        config = _controller_config(scenario, gains, robot)
        psi_q0 = est.psi_q_fraction * true_parameters(robot)
        psi_theta0 = est.psi_theta_fraction * np.array(robot.sea.D_theta)
        try:
            return HRIController(robot, trajectory, config, psi_q0=psi_q0, psi_theta0=psi_theta0)
        except ConfigError as exc:  # GainConditionError included: keep the type
            raise type(exc)(_name_gain_keys(str(exc))) from exc
    from .control.baselines import HardSwitchController, ImpedanceSwitchController, SwitchCommon

    if c.config:
        raise ConfigError("controller.config applies to the proposed controller only "
                          f"(controller.kind = {c.kind!r})")
    alpha_theta = float(gains.alpha_theta)
    K_theta = float(np.max(gains.vector("K_theta", robot.n)))
    common = SwitchCommon(intent=c.intent, R=c.R, alpha_theta_per_s=alpha_theta, K_theta_Nms_per_rad=K_theta,
                          gravity_scale=est.psi_q_fraction, derivative_filter_rad_s=c.derivative_filter_rad_s,
                          control_dt_s=scenario.control_dt_s, saturate=c.saturate)
    if c.kind == "impedance_switch":
        return ImpedanceSwitchController(robot, trajectory, common, c.impedance)
    return HardSwitchController(robot, trajectory, common, c.hard)


def build_plant(scenario: Scenario, robot: SEARobot) -> Any:
    """The :class:`sea_hri.plant.ElasticJointPlant` of the scenario."""
    from .plant import ElasticJointPlant, PlantConfig

    s, nz = scenario.simulation, scenario.noise
    noise = None if nz.is_zero else nz
    try:
        config = PlantConfig(control_dt_s=s.control_dt_s, dt_s=s.plant_dt_s, integrator=s.integrator, noise=noise,
                             saturate_torque=s.saturate_torque)
    except ConfigError as exc:
        raise ConfigError(f"simulation: {exc}") from exc
    return ElasticJointPlant(robot, config)


def build(scenario: Scenario, robot: SEARobot | None = None) -> Setup:
    """Build everything a run needs.

    Args:
        scenario: The scenario.
        robot: An already loaded robot (skips loading).

    Raises:
        ConfigError: anything inconsistent with the loaded robot (names the key).
    """
    robot = robot if robot is not None else build_robot(scenario)
    trajectory = scenario.trajectory.build()
    unit = "rad" if robot.task.kind == "joint" else "m"
    if trajectory.m != robot.m:
        raise ConfigError(
            f"trajectory: the {scenario.trajectory.kind} has {trajectory.m} coordinates (trajectory.*_{unit}); "
            f"the task {robot.task.kind!r} of {robot.name!r} has {robot.m}"
        )
    q0 = initial_configuration(scenario, robot)
    gains = build_gains(scenario, robot)
    human, hand = build_human(scenario, robot, trajectory)
    controller = build_controller(scenario, robot, trajectory, gains)
    plant = build_plant(scenario, robot)
    return Setup(scenario=scenario, robot=robot, trajectory=trajectory, human=human, controller=controller,
                 plant=plant, obstacles=scenario.obstacles, q0=q0, gains=gains, hand=hand)
