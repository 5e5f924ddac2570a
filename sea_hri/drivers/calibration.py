"""Calibration of the sensor chain of the paper's SEA (Li et al. 2017, section II-A, Fig. 1).

One joint: a servomotor with a rotary encoder turns a ball screw (through an optional gearbox);
the nut pushes the output carriage through linear springs; the carriage drives the joint with a
pair of cables on a drum of radius ``r``. A linear potentiometer measures the spring deflection,
a rotary potentiometer the joint angle. With ``φ`` the motor shaft angle [rad]:

* motor side, reflected to the joint: nut travel ``x_n = ℓ φ / (2π N)`` (lead ``ℓ`` [m/rev],
  gear ratio ``N`` motor revs per screw rev); ``θ = x_n / r``, so ``θ = ρ φ`` with
  ``ρ = ℓ / (2π N r)`` [rad/rad]; ``φ = 2π (counts − offset) / cpr`` and the sign ``d = ±1``
  of the motor direction: ``θ = d ρ 2π (counts − offset)/cpr``; ``θ' = d ρ 2π v / cpr``
  (``v`` = velocity actual value [inc/s]).
* spring: ``V_s = raw_s · (volts per count)``, deflection ``δ = g_s (V_s − V_s0)`` [m] (``g_s``
  [m/V], sign included), carriage force ``F = k_s δ`` [N], output torque ``τ_o = F r`` [N·m].
  The joint stiffness of the SEA is therefore ``K = k_s r²`` [N·m/rad] and ``τ_o = K (θ − q)``
  (paper eq. 5) when ``δ = r (θ − q)``.
* joint: ``V_q = raw_q · (volts per count)``, ``q = g_q (V_q − V_q0)`` [rad] (``g_q`` [rad/V]).
* torque command: the drive takes a motor-shaft torque ``τ_m`` in per mille of the motor rated
  torque (0x6071, 0x6076). Power balance ``τ θ' = τ_m φ'`` gives ``τ_m = d ρ τ``, with ``τ``
  the motor torque reflected to the joint (the ``τ`` of paper eq. 4); efficiency is taken as 1.

Every conversion is vectorised over the joints of an :class:`ArmCalibration`; its inverse
(used by the emulated drive to produce raw readings from a simulated state) quantises and
saturates exactly as the ADC and the integer objects do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..core.errors import ConfigError
from ..core.tables import Table


@dataclass(frozen=True)
class JointCalibration:
    """Sensor and transmission constants of one SEA joint (SI unless the name says otherwise).

    The defaults describe an illustrative actuator matched to the shipped ``one_joint`` robot
    (K = k_s r² = 20000 · 0.05² = 50 N·m/rad); the paper does not publish its constants.
    """

    encoder_counts_per_rev: int = 4096
    gear_ratio: float = 1.0
    screw_lead_m: float = 0.002
    drum_radius_m: float = 0.05
    motor_direction: int = 1
    encoder_offset_counts: int = 0
    spring_rate_N_per_m: float = 20000.0
    spring_adc_bits: int = 16
    spring_adc_full_scale_V: float = 5.0
    spring_zero_V: float = 2.5
    spring_gain_m_per_V: float = 0.02
    joint_adc_bits: int = 16
    joint_adc_full_scale_V: float = 5.0
    joint_zero_V: float = 2.5
    joint_gain_rad_per_V: float = math.radians(340.0) / 5.0
    motor_rated_torque_Nm: float = 0.1
    max_torque_per_mille: int = 3000

    def __post_init__(self) -> None:
        positive = (
            "encoder_counts_per_rev",
            "gear_ratio",
            "screw_lead_m",
            "drum_radius_m",
            "spring_rate_N_per_m",
            "spring_adc_full_scale_V",
            "joint_adc_full_scale_V",
            "motor_rated_torque_Nm",
            "max_torque_per_mille",
        )
        for key in positive:
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"calibration key {key!r} must be a positive number, got {value!r}")
        if self.motor_direction not in (1, -1):
            raise ConfigError(f"calibration key 'motor_direction' must be +1 or -1, got {self.motor_direction!r}")
        for key in ("spring_adc_bits", "joint_adc_bits"):
            if getattr(self, key) not in range(8, 17):
                raise ConfigError(
                    f"calibration key {key!r} must be 8..16 (UNSIGNED16 object), got {getattr(self, key)!r}"
                )
        for key in ("spring_gain_m_per_V", "joint_gain_rad_per_V"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value != 0.0):
                raise ConfigError(f"calibration key {key!r} must be finite and non-zero, got {value!r}")
        if self.max_torque_per_mille > 32767:
            raise ConfigError("calibration key 'max_torque_per_mille' must be <= 32767 (INTEGER16 0x6071)")

    @property
    def rho(self) -> float:
        """Transmission ratio ``ρ = ℓ / (2π N r)``: joint-reflected motor angle per motor angle [rad/rad]."""
        return self.screw_lead_m / (2.0 * math.pi * self.gear_ratio * self.drum_radius_m)

    @property
    def stiffness_Nm_per_rad(self) -> float:
        """Joint stiffness ``K = k_s r²`` [N·m/rad] implied by the springs and the drum."""
        return self.spring_rate_N_per_m * self.drum_radius_m**2

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "calibration") -> JointCalibration:
        """Build from a TOML table; a bad or unknown key raises :class:`ConfigError` naming ``where.key``."""
        t = Table(data, where)
        values: dict[str, Any] = {}
        for f in fields(cls):
            if not t.has(f.name):
                continue
            if isinstance(f.default, int):
                value = t.raw(f.name)
                if isinstance(value, bool) or not isinstance(value, int):
                    raise ConfigError(f"{t.key(f.name)} must be an integer, got {value!r}")
                values[f.name] = value
            else:
                values[f.name] = t.number(f.name)
        t.finish()
        try:
            return cls(**values)
        except ConfigError as exc:
            raise ConfigError(f"{where}: {exc}") from None


class ArmCalibration:
    """Vectorised conversions raw <-> SI for ``n`` joints (arrays of shape (n,)).

    Forward direction (driver): :meth:`theta`, :meth:`dtheta`, :meth:`tau_o`, :meth:`q`,
    :meth:`torque_raw`. Inverse direction (emulated drive): :meth:`counts`, :meth:`velocity_raw`,
    :meth:`spring_raw`, :meth:`joint_raw`, :meth:`torque_from_raw`.
    """

    def __init__(self, joints: Sequence[JointCalibration]) -> None:
        if not joints:
            raise ConfigError("calibration: at least one joint is needed")
        self.joints = tuple(joints)
        a = lambda f: np.array([f(j) for j in self.joints], dtype=float)  # noqa: E731
        self.n = len(self.joints)
        self._rad_per_count = a(lambda j: j.motor_direction * j.rho * 2.0 * math.pi / j.encoder_counts_per_rev)
        self._offset = a(lambda j: j.encoder_offset_counts)
        self._spring_V_per_count = a(lambda j: j.spring_adc_full_scale_V / (1 << j.spring_adc_bits))
        self._spring_max = a(lambda j: (1 << j.spring_adc_bits) - 1)
        self._spring_zero = a(lambda j: j.spring_zero_V)
        self._spring_Nm_per_V = a(lambda j: j.spring_gain_m_per_V * j.spring_rate_N_per_m * j.drum_radius_m)
        self._joint_V_per_count = a(lambda j: j.joint_adc_full_scale_V / (1 << j.joint_adc_bits))
        self._joint_max = a(lambda j: (1 << j.joint_adc_bits) - 1)
        self._joint_zero = a(lambda j: j.joint_zero_V)
        self._joint_rad_per_V = a(lambda j: j.joint_gain_rad_per_V)
        self._spring_range = a(
            lambda j: (
                abs(j.spring_gain_m_per_V)
                * min(j.spring_zero_V, j.spring_adc_full_scale_V - j.spring_zero_V)
                / j.drum_radius_m
            )
        )
        # joint torque [N·m] per per-mille unit of 0x6071: τ = τ_m / (d ρ), τ_m = raw/1000 · rated
        self._Nm_per_permille = a(lambda j: j.motor_rated_torque_Nm / 1000.0 / (j.motor_direction * j.rho))
        self._max_permille = a(lambda j: j.max_torque_per_mille)
        self.stiffness = a(lambda j: j.stiffness_Nm_per_rad)

    # --- raw -> SI (driver side) -------------------------------------------------------------
    @property
    def spring_range_rad(self) -> np.ndarray:
        """Per joint: the spring deflection ``|θ − q|`` [rad] at which the spring potentiometer's ADC reaches
        its nearer rail: ``g_s min(V_s0, V_fs − V_s0) / r`` (``δ = r (θ − q)``)."""
        return self._spring_range.copy()

    @property
    def adc_max(self) -> tuple[np.ndarray, np.ndarray]:
        """Largest raw count of the spring and the joint potentiometer ADCs (their upper rails)."""
        return self._spring_max.copy(), self._joint_max.copy()

    def theta(self, counts: np.ndarray) -> np.ndarray:
        """Motor position reflected to the joint [rad] from encoder increments (0x6064)."""
        return (np.asarray(counts, dtype=float) - self._offset) * self._rad_per_count

    def dtheta(self, velocity: np.ndarray) -> np.ndarray:
        """Motor velocity reflected to the joint [rad/s] from increments per second (0x606C)."""
        return np.asarray(velocity, dtype=float) * self._rad_per_count

    def tau_o(self, spring_raw: np.ndarray) -> np.ndarray:
        """SEA output torque ``τ_o = k_s r g_s (V_s − V_s0)`` [N·m] from spring-pot ADC counts (0x2001)."""
        volts = np.asarray(spring_raw, dtype=float) * self._spring_V_per_count
        return (volts - self._spring_zero) * self._spring_Nm_per_V

    def q(self, joint_raw: np.ndarray) -> np.ndarray:
        """Joint angle ``q = g_q (V_q − V_q0)`` [rad] from joint-pot ADC counts (0x2002)."""
        volts = np.asarray(joint_raw, dtype=float) * self._joint_V_per_count
        return (volts - self._joint_zero) * self._joint_rad_per_V

    def torque_raw(self, tau: np.ndarray) -> np.ndarray:
        """Target torque (0x6071, per mille of rated motor torque, int) for joint torques ``tau`` [N·m].

        Rounded to the nearest unit and saturated at ``±max_torque_per_mille``.
        """
        raw = np.rint(np.asarray(tau, dtype=float) / self._Nm_per_permille)
        return np.clip(raw, -self._max_permille, self._max_permille).astype(np.int64)

    def acceleration_raw(self, accel_rad_s2: float | np.ndarray) -> np.ndarray:
        """A motor acceleration reflected to the joint [rad/s²] in encoder increments/s² (int, >= 1).

        The acceleration unit of a drive whose velocity (0x606C) is in increments/s: that of 0x6085.
        """
        raw = np.rint(np.abs(np.asarray(accel_rad_s2, dtype=float)) / self._rad_per_count)
        return np.maximum(raw, 1).astype(np.int64)

    def torque_resolution(self) -> np.ndarray:
        """Joint torque of one per-mille unit [N·m] (the command quantum)."""
        return np.abs(self._Nm_per_permille)

    # --- SI -> raw (emulated drive side) ------------------------------------------------------
    def torque_from_raw(self, raw: np.ndarray) -> np.ndarray:
        """Joint torque [N·m] a drive applies for target-torque units ``raw`` (clipped to max torque)."""
        raw = np.clip(np.asarray(raw, dtype=float), -self._max_permille, self._max_permille)
        return raw * self._Nm_per_permille

    def counts(self, theta: np.ndarray) -> np.ndarray:
        """Encoder increments (int, floor as an incremental encoder counts edges) for ``θ`` [rad]."""
        return (np.floor(np.asarray(theta, dtype=float) / self._rad_per_count + 1e-9) + self._offset).astype(np.int64)

    def velocity_raw(self, dtheta: np.ndarray) -> np.ndarray:
        """Velocity actual value [inc/s, int] for ``θ'`` [rad/s]."""
        return np.rint(np.asarray(dtheta, dtype=float) / self._rad_per_count).astype(np.int64)

    def spring_raw(self, tau_o: np.ndarray) -> np.ndarray:
        """Spring-pot ADC counts (int, saturated to the ADC range) for ``τ_o`` [N·m]."""
        volts = np.asarray(tau_o, dtype=float) / self._spring_Nm_per_V + self._spring_zero
        return np.clip(np.rint(volts / self._spring_V_per_count), 0, self._spring_max).astype(np.int64)

    def joint_raw(self, q: np.ndarray) -> np.ndarray:
        """Joint-pot ADC counts (int, saturated to the ADC range) for ``q`` [rad]."""
        volts = np.asarray(q, dtype=float) / self._joint_rad_per_V + self._joint_zero
        return np.clip(np.rint(volts / self._joint_V_per_count), 0, self._joint_max).astype(np.int64)

    def check_stiffness(self, K: np.ndarray, joint_names: Sequence[str], rtol: float = 0.02) -> None:
        """Raise :class:`ConfigError` when ``k_s r²`` differs from the robot's ``K`` by more than ``rtol``."""
        for name, k_cal, k_rob in zip(joint_names, self.stiffness, np.asarray(K, dtype=float)):
            if abs(k_cal - k_rob) > rtol * abs(k_rob):
                raise ConfigError(
                    f"calibration of joint {name!r}: spring_rate_N_per_m * drum_radius_m**2 = {k_cal:.6g} N·m/rad "
                    f"differs from the robot's SEA stiffness {k_rob:.6g} N·m/rad"
                )
