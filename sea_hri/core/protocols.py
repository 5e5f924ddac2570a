"""The contracts between the parts: :class:`Controller`, :class:`Plant` and :class:`Driver`.

A controller takes one :class:`~sea_hri.core.measurement.Measurement` per period and returns the
motor torque; a plant (simulated) or a driver (real joints) produces those measurements and
applies the torque. Nothing here depends on how any of them is implemented.

**Drivers.** What the real-time loop needs from real (or emulated) SEA joints.

A driver brings a set of SEA joints up, hands one timestamped :class:`~sea_hri.core.measurement.Measurement`
per control period, takes one motor-torque vector per period, and can put the joints into the
safe state (see :mod:`sea_hri.drivers.safety.supervisor` for the choice of that state). Every call is
made from the loop thread; a driver never blocks longer than its period.

Timing convention, shared by every driver in this package: the loop runs cycles ``k = 0, 1, ...``
at nominal times ``t_k = k T``. ``read(k)`` samples the sensors for cycle ``k`` (on CANopen: it
sends SYNC ``k``), ``write(tau)`` sends the torque computed from that sample. The torque is
applied by the drive at the next SYNC, so it acts on the joints over ``[t_{k+1}, t_{k+2})``:
one period of transport latency on top of the zero-order hold, exactly as a CiA 402 drive in
cyclic synchronous torque mode does. :class:`~sea_hri.drivers.emulation.simulated.SimulatedDriver` models
the same latency with ``latency_cycles = 1``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from .measurement import Measurement


@dataclass(frozen=True)
class DriverInfo:
    """What a driver measures and in which units.

    Attributes:
        joint_names: The joints, in the order of every array the driver exchanges.
        fields: Measurement fields that carry sensor data, among
            ``"q", "dq", "theta", "dtheta", "tau_o", "f_e"``.
        units: Unit of each field, e.g. ``{"q": "rad", "tau_o": "N·m"}``; commands are
            motor torques reflected to the joint, ``units["tau"]`` (always ``"N·m"``).
        derived: Fields computed by the driver rather than sensed directly, with how
            (e.g. ``{"dq": "filtered difference of the joint potentiometer"}``).
        period_s: Control period the driver is configured for [s].
    """

    joint_names: tuple[str, ...]
    fields: tuple[str, ...]
    units: dict[str, str] = field(default_factory=dict)
    derived: dict[str, str] = field(default_factory=dict)
    period_s: float = 1e-3

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)


@dataclass
class DriverHealth:
    """Per-cycle status a driver reports next to its measurement (mutable, reused every cycle).

    Attributes:
        fresh: True when ``read`` obtained a new sample this cycle (False: frame dropped / late).
        bus_ok: False once the bus is considered lost.
        faults: Joint name -> drive error code for every drive reporting FAULT.
        detail: Free text for the log (last error).
    """

    fresh: bool = True
    bus_ok: bool = True
    faults: dict[str, int] = field(default_factory=dict)
    detail: str = ""


@runtime_checkable
class Driver(Protocol):
    """A set of SEA joints the real-time loop can run a controller on."""

    info: DriverInfo
    health: DriverHealth

    def open(self) -> Measurement:
        """Bring the joints up (bus, NMT, CiA 402 enable) and return a first measurement at t = 0."""

    def read(self, k: int) -> Measurement | None:
        """Sample cycle ``k`` (nominal time ``k * info.period_s``); ``None`` when no fresh sample.

        Updates :attr:`health`. Never raises for a dropped frame; raises
        :class:`~sea_hri.core.errors.DriverError` only when the driver cannot go on.
        """

    def write(self, tau: np.ndarray) -> None:
        """Send motor torques ``tau`` (n,) [N·m, reflected to the joint] for the current cycle."""

    def safe_stop(self) -> None:
        """Command the safe state (motor hold through CiA 402 quick stop); idempotent, call every cycle."""

    def close(self) -> None:
        """Leave the joints in the safe state and release the bus."""


@runtime_checkable
class Controller(Protocol):
    """What plants, drivers and the CLI rely on: Measurement in, motor torque out."""

    def reset(self, measurement: Measurement) -> None:
        """Reset every internal state from a measurement."""
        ...

    def step(self, measurement: Measurement) -> np.ndarray:
        """The motor torque ``τ`` (n,) [N·m] to hold until the next sample."""
        ...

    @property
    def signals(self) -> Mapping[str, np.ndarray | float]:
        """Last step's signals for logging (at least ``w, x, x_d, theta_d, theta_d_hat, e_o, s_q``)."""
        ...


@runtime_checkable
class Plant(Protocol):
    """What a closed-loop runner needs from a (simulated) robot: a clock, reset and step.

    ``step(τ, f_e)`` applies the motor torque ``τ`` (n,) [N·m] and the task-space force
    ``f_e`` (m,) [N] (or ``None``), held over one control period ``control_dt_s``, and
    returns the measurement at the end of it.
    """

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        ...

    @property
    def control_dt_s(self) -> float:
        """Control period [s] by which ``step`` advances."""
        ...

    def reset(
        self,
        q: np.ndarray,
        dq: np.ndarray | None = None,
        theta: np.ndarray | None = None,
        dtheta: np.ndarray | None = None,
        t: float = 0.0,
    ) -> Measurement:
        """Set the state; return the measurement at time ``t``."""
        ...

    def step(self, tau: np.ndarray, f_e: np.ndarray | None = None) -> Measurement:
        """Advance one control period under ``τ`` and ``f_e``; return the new measurement."""
        ...
