"""Virtual human hands: one guides the end effector around an obstacle, one pushes the arm off its path.

* :class:`VirtualHand`: guidance around an obstacle (below).
* :class:`HandPushes`: the human grasps, pushes the arm ``offset`` away from its path with a
  bounded spring–damper force, and lets go (the pushes of the one-joint experiments, Fig. 13).


The hand is a :class:`sea_hri.interaction.human.HumanModel` (``force(t, x, dx) -> f_e``): a spring–damper
between the end effector ``x`` and a guide point ``g(t)`` that follows the robot's desired path
``x_d(t)`` but is lifted over the obstacle along a detour direction ``d̂``:

* ``v = x_d − c`` (``c`` the obstacle centre in task coordinates), ``ρ = ‖v − (v·d̂) d̂‖`` the
  distance of the path point from the obstacle's axis along ``d̂``;
* ``r = r_o + margin`` (``r_o`` the obstacle's bounding radius), ``r_z = zone_factor · r``;
* ``g = x_d + H b(ρ) d̂`` with the C¹ bump ``b(ρ) = ½ (1 + cos(π ρ / r_z))`` for ``ρ < r_z``,
  ``0`` outside, and ``H`` the smallest height (+2 %) with ``H b(ρ) ≥ √(r² − ρ²)`` for ``ρ < r``:
  a guide on a path through the obstacle's centre plane clears the inflated sphere of radius ``r``
  (a path passing on the far side of the centre along ``−d̂`` is lifted less than it needs:
  choose ``d̂`` pointing away from the path's side; the run's clearance figure tells).

The hand grasps when the path enters the zone ``ρ < r_z`` (no earlier than ``reaction_time_s``
after the obstacle appears), holds on until ``release_hold_s`` after the path has left the zone,
and its grip ramps (smoothstep) over ``grip_ramp_s`` at both ends: the grip ``a(t) ∈ [0, 1]``.
Force, with a human-like saturation ``F_max``:

``f_raw = K_h (g − x) + D_h (g' − x')``,  ``f = a(t) · f_raw · min(1, F_max / ‖f_raw‖)``,

so ``‖f‖ ≤ F_max`` always. The grasp windows are planned once, from the trajectory sampled every
``plan_dt_s`` over ``[0, horizon_s]``, which makes ``force`` a pure function of ``(t, x, dx)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..control.trajectory import Trajectory
from ..core.errors import ConfigError
from ..core.validation import finite_number


@dataclass(frozen=True)
class VirtualHandConfig:
    """Parameters of the virtual hand (SI units).

    Attributes:
        stiffness_N_per_m: Spring ``K_h`` between hand and end effector [N/m], > 0.
        damping_Ns_per_m: Damper ``D_h`` [N·s/m], ≥ 0.
        max_force_N: Saturation ``F_max`` of the hand force norm [N], > 0 (a human guiding an
            arm: 30–50 N).
        reaction_time_s: Delay between the obstacle appearing and the hand acting [s], ≥ 0.
        grip_ramp_s: Duration of the grip ramp at grasp and release [s], ≥ 0.
        margin_m: Clearance the hand keeps from the obstacle's bounding sphere [m], ≥ 0.
        zone_factor: ``r_z / r``: how far ahead of the obstacle the detour starts, > 1.
        release_hold_s: How long the hand holds on after the path has left the zone [s], ≥ 0.
        detour_direction: Direction ``d̂`` of the detour in task coordinates (normalized here);
            ``None``: the last task axis (``z`` for ``position`` and ``xz`` tasks).
        key: Dotted key prefix used in error messages.
    """

    stiffness_N_per_m: float = 400.0
    damping_Ns_per_m: float = 40.0
    max_force_N: float = 40.0
    reaction_time_s: float = 0.3
    grip_ramp_s: float = 0.2
    margin_m: float = 0.05
    zone_factor: float = 2.0
    release_hold_s: float = 0.3
    detour_direction: tuple[float, ...] | None = None
    key: str = field(default="human", compare=False, repr=False)

    def __post_init__(self) -> None:
        k = self.key
        checks = {
            "stiffness_N_per_m": lambda v: v > 0,
            "damping_Ns_per_m": lambda v: v >= 0,
            "max_force_N": lambda v: v > 0,
            "reaction_time_s": lambda v: v >= 0,
            "grip_ramp_s": lambda v: v >= 0,
            "margin_m": lambda v: v >= 0,
            "zone_factor": lambda v: v > 1,
            "release_hold_s": lambda v: v >= 0,
        }
        rules = {"stiffness_N_per_m": "> 0", "max_force_N": "> 0", "zone_factor": "> 1"}
        for name, ok in checks.items():
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
                or not ok(value)
            ):
                raise ConfigError(f"{k}.{name} must be a finite number {rules.get(name, '>= 0')}, got {value!r}")
        if self.detour_direction is not None:
            d = np.asarray(self.detour_direction, dtype=float)
            if d.ndim != 1 or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
                raise ConfigError(f"{k}.detour_direction must be a non-zero vector, got {self.detour_direction!r}")


def _bump(rho: float, r_z: float) -> tuple[float, float]:
    """``b(ρ)`` and ``db/dρ`` of the cosine bump of support ``r_z``."""
    if rho >= r_z:
        return 0.0, 0.0
    a = math.pi / r_z
    return 0.5 * (1.0 + math.cos(a * rho)), -0.5 * a * math.sin(a * rho)


def _smoothstep(u: float) -> float:
    if u <= 0.0:
        return 0.0
    if u >= 1.0:
        return 1.0
    return u * u * (3.0 - 2.0 * u)


class VirtualHand:
    """The virtual human hand (a :class:`sea_hri.interaction.human.HumanModel`).

    Args:
        trajectory: The robot's desired path ``x_d(t)`` (``evaluate(t) -> (x_d, x_d', x_d'')``).
        obstacle_center: Obstacle centre in task coordinates [m], shape ``(m,)``.
        obstacle_radius_m: Bounding radius ``r_o`` of the obstacle [m], > 0.
        config: Hand parameters.
        appears_at_s: When the obstacle appears [s].
        disappears_at_s: When it is removed [s] (the hand lets go then at the latest).
        horizon_s: Planning horizon (the run's duration) [s].
        plan_dt_s: Sampling period of the planning [s].

    Attributes:
        windows: Grasp windows ``(t_grasp, t_release)`` [s]; the grip is 1 on
            ``[t_grasp + grip_ramp_s, t_release]`` and 0 after ``t_release + grip_ramp_s``.
        H_m: Detour height ``H`` [m].
    """

    def __init__(
        self,
        trajectory: Trajectory,
        obstacle_center: Sequence[float] | np.ndarray,
        obstacle_radius_m: float,
        config: VirtualHandConfig = VirtualHandConfig(),
        *,
        appears_at_s: float = 0.0,
        disappears_at_s: float = math.inf,
        horizon_s: float,
        plan_dt_s: float = 1e-3,
    ) -> None:
        self.trajectory = trajectory
        self.config = config
        self.c = np.asarray(obstacle_center, dtype=float).reshape(-1).copy()
        m = self.c.size
        if m < 2:
            raise ConfigError(f"{config.key}: the virtual hand needs a Cartesian task (m >= 2), got m = {m}")
        if not obstacle_radius_m > 0:
            raise ConfigError(f"{config.key}: obstacle radius must be > 0, got {obstacle_radius_m!r}")
        if not (horizon_s > 0 and math.isfinite(horizon_s)):
            raise ConfigError(f"{config.key}: planning horizon must be > 0, got {horizon_s!r}")
        direction = np.zeros(m)
        if config.detour_direction is None:
            direction[-1] = 1.0
        else:
            d = np.asarray(config.detour_direction, dtype=float)
            if d.shape != (m,):
                raise ConfigError(
                    f"{config.key}.detour_direction must have {m} components (the task dimension), got {d.size}"
                )
            direction = d / np.linalg.norm(d)
        self.d = direction
        self.r = float(obstacle_radius_m) + config.margin_m
        self.r_z = config.zone_factor * self.r
        rho = np.linspace(0.0, self.r, 2001)[:-1]
        need = np.sqrt(self.r**2 - rho**2)
        bump = 0.5 * (1.0 + np.cos(np.pi * rho / self.r_z))
        self.H_m = 1.02 * float(np.max(need / bump))
        self.appears_at_s = float(appears_at_s)
        self.disappears_at_s = float(disappears_at_s)
        self.windows = self._plan(horizon_s, plan_dt_s)
        self._raw = np.zeros(m)

    # -- geometry ------------------------------------------------------------------------------
    def _rho(self, x_d: np.ndarray) -> tuple[float, np.ndarray]:
        v = x_d - self.c
        perp = v - (v @ self.d) * self.d
        return float(np.linalg.norm(perp)), perp

    def guide(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Guide point ``g(t)`` [m] and its velocity ``g'(t)`` [m/s], shape ``(m,)`` each."""
        x_d, dx_d, _ = self.trajectory.evaluate(t)
        rho, perp = self._rho(x_d)
        b, db = _bump(rho, self.r_z)
        g = x_d + (self.H_m * b) * self.d
        if b == 0.0 or rho < 1e-12:
            return g, np.array(dx_d, dtype=float)
        drho = float(perp @ (dx_d - (dx_d @ self.d) * self.d)) / rho
        return g, dx_d + (self.H_m * db * drho) * self.d

    def _plan(self, horizon_s: float, dt: float) -> list[tuple[float, float]]:
        cfg = self.config
        start = self.appears_at_s + cfg.reaction_time_s
        stop = min(horizon_s, self.disappears_at_s)
        if start >= stop:
            return []
        ts = np.arange(start, stop + 0.5 * dt, dt)
        inside = np.array([self._rho(self.trajectory.evaluate(float(t))[0])[0] < self.r_z for t in ts])
        windows: list[tuple[float, float]] = []
        i = 0
        while i < len(ts):
            if not inside[i]:
                i += 1
                continue
            j = i
            while j + 1 < len(ts) and inside[j + 1]:
                j += 1
            t_grasp = float(ts[i])
            t_release = min(float(ts[j]) + cfg.release_hold_s, self.disappears_at_s)
            if windows and t_grasp <= windows[-1][1] + cfg.grip_ramp_s:
                windows[-1] = (windows[-1][0], t_release)
            else:
                windows.append((t_grasp, t_release))
            i = j + 1
        return windows

    def grip(self, t: float) -> float:
        """Grip ``a(t) ∈ [0, 1]``: 0 when not touching the robot."""
        ramp = self.config.grip_ramp_s
        for t_grasp, t_release in self.windows:
            if t < t_grasp or t > t_release + ramp:
                continue
            if ramp == 0.0:
                return 1.0 if t <= t_release else 0.0
            return min(_smoothstep((t - t_grasp) / ramp), 1.0 - _smoothstep((t - t_release) / ramp))
        return 0.0

    @property
    def release_time_s(self) -> float | None:
        """When the hand has fully let go for the last time [s] (``None`` if it never grasps)."""
        if not self.windows:
            return None
        return self.windows[-1][1] + self.config.grip_ramp_s

    # -- HumanModel ----------------------------------------------------------------------------
    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Hand force ``f_e`` [N] on the end effector at time ``t`` [s], position ``x`` [m],
        velocity ``dx`` [m/s] (task coordinates, shape ``(m,)``)."""
        a = self.grip(t)
        if a == 0.0:
            return np.zeros_like(self.c)
        g, dg = self.guide(t)
        cfg = self.config
        raw = cfg.stiffness_N_per_m * (g - x) + cfg.damping_Ns_per_m * (dg - dx)
        norm = float(np.linalg.norm(raw))
        scale = a if norm <= cfg.max_force_N else a * cfg.max_force_N / norm
        return raw * scale


@dataclass(frozen=True)
class HandPush:
    """One push of :class:`HandPushes`: the hand grasps at ``t1_s``, moves its target by ``offset``
    away from the path over ``ramp_s``, holds, and lets go over the last ``ramp_s`` before ``t2_s``.

    Attributes:
        t1_s: Grasp time [s]. t2_s: Time the hand has let go [s], ``t2_s ≥ t1_s + 2 ramp_s``.
        ramp_s: Ramp duration [s], > 0.
        offset: Target offset from the desired path (task units: m, or rad for a joint task).
        key: Dotted key prefix for error messages.
    """

    t1_s: float
    t2_s: float
    ramp_s: float
    offset: tuple[float, ...]
    key: str = field(default="human.pushes[0]", compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("t1_s", "t2_s", "ramp_s"):
            finite_number(f"{self.key}.{name}", getattr(self, name), "s", key=f"{self.key}.{name}")
        if not self.ramp_s > 0:
            raise ConfigError(f"{self.key}.ramp_s must be > 0, got {self.ramp_s!r}")
        if self.t2_s < self.t1_s + 2 * self.ramp_s:
            raise ConfigError(
                f"{self.key}.t2_s = {self.t2_s!r} must be >= t1_s + 2 ramp_s = {self.t1_s + 2 * self.ramp_s!r}"
            )
        d = np.asarray(self.offset, dtype=float)
        if d.ndim != 1 or d.size == 0 or not np.all(np.isfinite(d)):
            raise ConfigError(f"{self.key}.offset must be a list of finite numbers, got {self.offset!r}")

    def shape(self, t: float) -> tuple[float, float, float]:
        """``(grip a, offset factor b, b')`` at ``t``: ``a`` falls 1 → 0 over the last ramp,
        ``b`` rises 0 → 1 over the first (smoothstep), both 0 outside ``[t1_s, t2_s]``."""
        if t < self.t1_s or t > self.t2_s:
            return 0.0, 0.0, 0.0
        u = (t - self.t1_s) / self.ramp_s
        b = _smoothstep(u)
        db = 6.0 * u * (1.0 - u) / self.ramp_s if 0.0 < u < 1.0 else 0.0
        a = 1.0 - _smoothstep((t - (self.t2_s - self.ramp_s)) / self.ramp_s)
        return a, b, db


class HandPushes:
    """A human hand that grasps the robot and pushes it off its path, then lets go.

    During a push (:class:`HandPush`) the hand is a spring–damper towards a target that starts on
    the desired path and moves ``offset`` away from it,
    ``x_h = x_d(t) + b(t) offset``, ``f_raw = K_h (x_h − x) + D_h (x_h' − x')``,
    ``f = a(t) f_raw min(1, F_max / ‖f_raw‖)``: the human imposes a motion, with a bounded force,
    rather than a force (a constant force on a yielding, passive arm runs it away). ``f`` is a task
    force [N] (a joint torque [N·m] for a joint task); ``‖f‖ ≤ F_max``.

    Args:
        trajectory: The desired path ``x_d(t)``.
        pushes: The pushes (offsets of the trajectory's dimension).
        stiffness: ``K_h`` [N/m or N·m/rad], > 0. damping: ``D_h`` [N·s/m or N·m·s/rad], ≥ 0.
        max_force: ``F_max`` [N or N·m], > 0.
        key: Dotted key prefix for error messages.
    """

    def __init__(
        self,
        trajectory: Trajectory,
        pushes: Sequence[HandPush],
        stiffness: float,
        damping: float,
        max_force: float,
        *,
        key: str = "human",
    ) -> None:
        self.trajectory = trajectory
        self.pushes = tuple(pushes)
        if not self.pushes:
            raise ConfigError(f"{key}.pushes: give at least one push")
        for name, value, ok in (
            ("stiffness", stiffness, stiffness > 0),
            ("damping", damping, damping >= 0),
            ("max_force", max_force, max_force > 0),
        ):
            if not (math.isfinite(value) and ok):
                raise ConfigError(
                    f"{key}.{name} = {value!r} must be finite and {'>= 0' if name == 'damping' else '> 0'}"
                )
        m = trajectory.m
        for p in self.pushes:
            if len(p.offset) not in (1, m):
                raise ConfigError(f"{p.key}.offset has {len(p.offset)} entries; the task has {m} coordinates")
        self._offsets = [np.broadcast_to(np.asarray(p.offset, dtype=float), (m,)) for p in self.pushes]
        self.stiffness, self.damping, self.max_force = float(stiffness), float(damping), float(max_force)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """``(x_h, x_h', a)``: the hand's target, its velocity and the grip at ``t``."""
        x_d, dx_d, _ = self.trajectory.evaluate(t)
        x_h, dx_h = np.array(x_d, dtype=float), np.array(dx_d, dtype=float)
        grip = 0.0
        for push, offset in zip(self.pushes, self._offsets):
            a, b, db = push.shape(t)
            if a > 0.0 or b > 0.0:
                grip = max(grip, a)
                x_h += b * offset
                dx_h += db * offset
        return x_h, dx_h, grip

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Hand force ``f_e`` (m,) at time ``t`` [s], task position ``x`` and velocity ``dx``."""
        x_h, dx_h, grip = self.target(t)
        if grip == 0.0:
            return np.zeros(np.shape(x))
        raw = self.stiffness * (x_h - x) + self.damping * (dx_h - dx)
        norm = float(np.linalg.norm(raw))
        scale = grip if norm <= self.max_force else grip * self.max_force / norm
        return raw * scale
