"""A driver over the simulated plant, with what real sensors and drives do to the signals.

:class:`SimulatedDriver` wraps an :class:`~sea_hri.sim.plant.ElasticJointPlant` (or anything with its
``step(tau, f_e)`` and ``q, dq, theta, dtheta, t`` attributes) and adds, all configurable and
seeded:

* quantisation of the sensor chain of :mod:`sea_hri.drivers.calibration` (motor encoder
  increments, spring- and joint-potentiometer ADC counts, per-mille torque command), when a
  calibration is given: the readings then pass through exactly the raw → SI conversions of the
  CANopen driver;
* Gaussian noise on q [rad], θ [rad], τ_o [N·m];
* ``latency_cycles`` of command latency (the torque written in cycle k acts from t_{k+L});
  ``L = 1`` is what a CiA 402 drive in CST mode does;
* dropped frames (probability per cycle; a dropped frame makes ``read`` return ``None``);
* ``dq`` either from the plant or, like the real joint potentiometer, a filtered difference of q.

Fault injection for tests: :meth:`inject_drop`, :meth:`inject_nan`, :meth:`inject_drive_fault`,
:meth:`inject_bus_loss`. The drive-side behaviour follows :mod:`sea_hri.drivers.safety.safe_state`: after
:meth:`safe_stop`, on a drive fault, or when no command arrives for ``rx_timeout_cycles`` cycles,
the joints go to motor hold.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...core.errors import ConfigError
from ...core.measurement import Measurement
from ...core.protocols import DriverHealth, DriverInfo
from ...sim.plant import ElasticJointPlant
from ..calibration import ArmCalibration
from ..filters import DifferenceFilter
from ..safety.safe_state import DEFAULT_HOLD, HeldMotors, MotorHold


@dataclass(frozen=True)
class SimulatedDriverConfig:
    """Sensor and drive imperfections of :class:`SimulatedDriver` (SI units)."""

    period_s: float = 1e-3
    latency_cycles: int = 1
    drop_probability: float = 0.0
    noise_q_rad: float = 0.0
    noise_theta_rad: float = 0.0
    noise_tau_o_Nm: float = 0.0
    dq_source: str = "difference"
    velocity_cutoff_hz: float = 30.0
    rx_timeout_cycles: int = 2
    seed: int = 0

    def __post_init__(self) -> None:
        if not (self.period_s > 0 and math.isfinite(self.period_s)):
            raise ConfigError(f"simulated driver key 'period_s' must be positive, got {self.period_s!r}")
        if not (isinstance(self.latency_cycles, int) and 0 <= self.latency_cycles <= 3):
            raise ConfigError(f"simulated driver key 'latency_cycles' must be 0..3, got {self.latency_cycles!r}")
        if not (0.0 <= self.drop_probability < 1.0):
            raise ConfigError(
                f"simulated driver key 'drop_probability' must be in [0, 1), got {self.drop_probability!r}"
            )
        for key in ("noise_q_rad", "noise_theta_rad", "noise_tau_o_Nm"):
            if not (getattr(self, key) >= 0.0):
                raise ConfigError(f"simulated driver key {key!r} must be >= 0")
        if self.dq_source not in ("difference", "plant"):
            raise ConfigError(
                f"simulated driver key 'dq_source' must be 'difference' or 'plant', got {self.dq_source!r}"
            )
        if not (isinstance(self.rx_timeout_cycles, int) and self.rx_timeout_cycles >= 1):
            raise ConfigError("simulated driver key 'rx_timeout_cycles' must be an int >= 1")


@dataclass(frozen=True)
class SimulatedDriverStats:
    """Counters of a :class:`SimulatedDriver` (a snapshot): frames ``dropped``, plant ``steps`` run."""

    dropped: int = 0
    steps: int = 0


class SimulatedDriver:
    """:class:`~sea_hri.core.protocols.Driver` over a plant; see the module docstring."""

    def __init__(
        self,
        plant: ElasticJointPlant,
        joint_names: Sequence[str],
        stiffness: ArrayLike,
        config: SimulatedDriverConfig = SimulatedDriverConfig(),
        calibration: ArmCalibration | None = None,
        hold: MotorHold = DEFAULT_HOLD,
        external_force: Callable[[ElasticJointPlant], np.ndarray | None] | None = None,
    ) -> None:
        """Args:
        plant: The plant, already reset to the initial state; its ``control_dt_s`` must be ``period_s``.
        joint_names: Joint names (n,).
        stiffness: SEA stiffness K (n,) [N·m/rad], used for τ_o without a calibration.
        config: Imperfections.
        calibration: Sensor chain to quantise through (None: no quantisation).
        hold: Gains of the motor hold (safe state).
        external_force: ``f(plant) -> f_e`` evaluated each step (a human), or None.
        """
        self.plant = plant
        self.config = config
        self.n = len(joint_names)
        self.K = np.asarray(stiffness, dtype=float).copy()
        self.cal = calibration
        if calibration is not None and calibration.n != self.n:
            raise ConfigError(f"calibration has {calibration.n} joints, driver has {self.n}")
        self.external_force = external_force
        fields_ = ("q", "dq", "theta", "dtheta", "tau_o")
        derived = {"tau_o": "spring potentiometer (K (θ − q) in simulation)"}
        if config.dq_source == "difference":
            derived["dq"] = f"filtered difference of q, cut-off {config.velocity_cutoff_hz} Hz"
        self.info = DriverInfo(
            tuple(joint_names),
            fields_,
            {"q": "rad", "dq": "rad/s", "theta": "rad", "dtheta": "rad/s", "tau_o": "N·m", "tau": "N·m"},
            derived,
            config.period_s,
        )
        self.health = DriverHealth()
        self._rng = np.random.default_rng(config.seed)
        self._dq_filter = DifferenceFilter(self.n, config.period_s, config.velocity_cutoff_hz)
        self._pipeline: list[tuple[int, np.ndarray]] = []
        self._applied = np.zeros(self.n)
        self._cycle = 0
        self._last_rx_cycle = 0
        self._held = HeldMotors(hold, self.n, held=False)  # every joint together: one quick stop for all
        self._hold_from: int | None = None
        self._drops_left = 0
        self._last_sample_k = 0
        self._nan_next = False
        self._bus_lost = False
        self._faults: dict[str, int] = {}
        self._pending_faults: dict[str, int] = {}
        self._n_dropped = 0
        self._n_steps = 0

    # --- fault injection ------------------------------------------------------------------------
    def inject_drop(self, cycles: int) -> None:
        """Drop the next ``cycles`` frames (``read`` returns None)."""
        self._drops_left = int(cycles)

    def inject_nan(self) -> None:
        """Make the next frame carry NaN in q (a broken sensor word)."""
        self._nan_next = True

    def inject_drive_fault(self, joint: str, code: int = 0x2310) -> None:
        """Put the drive of ``joint`` into FAULT at the next sample (it goes to motor hold by itself)."""
        if joint not in self.info.joint_names:
            raise ConfigError(f"unknown joint {joint!r}")
        self._pending_faults[joint] = code

    def inject_bus_loss(self) -> None:
        """Cut the bus: no more frames in either direction."""
        self._bus_lost = True

    # --- protocol -------------------------------------------------------------------------------
    @property
    def stats(self) -> SimulatedDriverStats:
        """The counters so far."""
        return SimulatedDriverStats(self._n_dropped, self._n_steps)

    @property
    def hold(self) -> MotorHold:
        """The motor hold gains (safe state)."""
        return self._held.gains

    @property
    def holding(self) -> bool:
        """True when the drives are in the safe state (motor hold) or a quick stop is on its way."""
        return bool(self._held.held[0]) or self._hold_from is not None

    @property
    def hold_since_cycle(self) -> int | None:
        """First period ``[t_k, t_k+1)`` run in motor hold (None: not held)."""
        return self._held.since[0]

    def open(self) -> Measurement:
        self._cycle = 0
        self._last_rx_cycle = 0
        m = self._sample(0)
        self._dq_filter.reset(m.q)
        self._last_sample_k = 0
        dq = np.array(self.plant.dq, dtype=float) if self.config.dq_source == "plant" else np.zeros(self.n)
        return Measurement(m.t, m.q, dq, m.theta, m.dtheta, None, m.tau_o)

    def _enter_hold(self) -> None:
        theta = self.plant.theta
        for j in range(self.n):
            self._held.set(j, True, theta[j], self._cycle)

    def _spring_torque(self) -> np.ndarray:
        """The true spring torque ``K (θ − q)`` [N·m] (what the drives' hold law feeds forward)."""
        p = self.plant
        return self.K * (p.theta - p.q)

    def _advance_to(self, k: int) -> None:
        while self._cycle < k:
            j = self._cycle
            if j - self._last_rx_cycle >= self.config.rx_timeout_cycles:
                self._enter_hold()  # communication watchdog of the drive (abort connection -> quick stop)
            if self._hold_from is not None and j >= self._hold_from:
                self._enter_hold()  # the quick stop command arrives with the command latency
            while self._pipeline and self._pipeline[0][0] <= j:
                self._applied[:] = self._pipeline.pop(0)[1]
            p = self.plant
            tau = self._held.torque(self._applied, p.theta, p.dtheta, self._spring_torque)
            if self.cal is not None:
                tau = self.cal.torque_from_raw(self.cal.torque_raw(tau))
            f_e = self.external_force(self.plant) if self.external_force is not None else None
            self.plant.step(tau, f_e)
            self._n_steps += 1
            self._cycle += 1

    def _sample(self, k: int) -> Measurement:
        p = self.plant
        q, theta, dtheta = np.array(p.q, dtype=float), np.array(p.theta, dtype=float), np.array(p.dtheta, dtype=float)
        tau_o = self.K * (theta - q)
        c = self.config
        if c.noise_q_rad:
            q = q + self._rng.normal(0.0, c.noise_q_rad, self.n)
        if c.noise_theta_rad:
            theta = theta + self._rng.normal(0.0, c.noise_theta_rad, self.n)
        if c.noise_tau_o_Nm:
            tau_o = tau_o + self._rng.normal(0.0, c.noise_tau_o_Nm, self.n)
        if self.cal is not None:
            theta = self.cal.theta(self.cal.counts(theta))
            dtheta = self.cal.dtheta(self.cal.velocity_raw(dtheta))
            tau_o = self.cal.tau_o(self.cal.spring_raw(tau_o))
            q = self.cal.q(self.cal.joint_raw(q))
        if self._nan_next:
            q[0] = np.nan
            self._nan_next = False
        return Measurement(k * c.period_s, q, np.zeros(self.n), theta, dtheta, None, tau_o)

    def read(self, k: int) -> Measurement | None:
        h = self.health
        self._advance_to(k)
        if self._pending_faults:
            self._faults.update(self._pending_faults)
            self._pending_faults.clear()
            self._enter_hold()
        h.faults = dict(self._faults)
        if self._bus_lost:
            h.fresh, h.bus_ok, h.detail = False, False, "bus lost"
            return None
        dropped = self._drops_left > 0 or (
            self.config.drop_probability > 0 and self._rng.random() < self.config.drop_probability
        )
        if dropped:
            self._drops_left = max(0, self._drops_left - 1)
            self._n_dropped += 1
            h.fresh, h.detail = False, "frame dropped"
            return None
        m = self._sample(k)
        if self.config.dq_source == "plant":
            dq = np.array(self.plant.dq, dtype=float)
        else:
            dq = self._dq_filter.update(m.q, steps=max(1, k - self._last_sample_k)).copy()
        self._last_sample_k = k
        h.fresh, h.detail = True, ""
        return Measurement(m.t, m.q, dq, m.theta, m.dtheta, None, m.tau_o)

    def write(self, tau: np.ndarray) -> None:
        if self._bus_lost:
            return
        self._last_rx_cycle = self._cycle
        if self._held.held[0]:
            return
        self._pipeline.append((self._cycle + self.config.latency_cycles, np.array(tau, dtype=float)))

    def safe_stop(self) -> None:
        """Quick stop: motor hold from ``latency_cycles`` periods on (the path of any command)."""
        if self._bus_lost:
            return
        self._last_rx_cycle = self._cycle
        if self._hold_from is None:
            self._hold_from = self._cycle + self.config.latency_cycles

    def close(self) -> None:
        self.safe_stop()
