"""The driver protocol: what the real-time loop needs from real (or emulated) SEA joints.

A driver brings a set of SEA joints up, hands one timestamped :class:`~sea_hri.measurement.Measurement`
per control period, takes one motor-torque vector per period, and can put the joints into the
safe state (see :mod:`sea_hri.drivers.supervisor` for the choice of that state). Every call is
made from the loop thread; a driver never blocks longer than its period.

Timing convention, shared by every driver in this package: the loop runs cycles ``k = 0, 1, ...``
at nominal times ``t_k = k T``. ``read(k)`` samples the sensors for cycle ``k`` (on CANopen: it
sends SYNC ``k``), ``write(tau)`` sends the torque computed from that sample. The torque is
applied by the drive at the next SYNC, so it acts on the joints over ``[t_{k+1}, t_{k+2})``:
one period of transport latency on top of the zero-order hold, exactly as a CiA 402 drive in
cyclic synchronous torque mode does. :class:`~sea_hri.drivers.simulated.SimulatedDriver` models
the same latency with ``latency_cycles = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..measurement import Measurement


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
        :class:`~sea_hri.errors.DriverError` only when the driver cannot go on.
        """

    def write(self, tau: np.ndarray) -> None:
        """Send motor torques ``tau`` (n,) [N·m, reflected to the joint] for the current cycle."""

    def safe_stop(self) -> None:
        """Command the safe state (motor hold through CiA 402 quick stop); idempotent, call every cycle."""

    def close(self) -> None:
        """Leave the joints in the safe state and release the bus."""
