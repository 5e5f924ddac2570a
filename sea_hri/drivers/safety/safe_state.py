"""The drive-side safe state of an SEA joint: motor hold (quick stop, then hold position).

Why this state (and not zero torque): with zero motor torque an SEA joint is passive-compliant,
but nothing holds gravity: the rotor back-drives through the ball screw, the springs relax and an
arm under gravity falls onto the person it was working with. Holding the motor at the angle
``θ_hold`` it had when the stop was commanded keeps the springs loaded at the deflection that was
carrying the arm: the link then hangs on a spring of stiffness ``K`` anchored at ``θ_hold``, it
settles at ``q*`` with ``K (θ_hold − q*) = g(q*)`` (next to where it was, since under control
``θ ≈ q + K⁻¹ g(q)``), and a human can still push it away against that spring: the joint stays
compliant (stiffness K, not rigid) without ever being driven by the controller again. The motor
injects no energy beyond what holding needs. This is CiA 402 *quick stop* with quick stop option
code 6 ("slow down on quick stop ramp and stay in QUICK STOP ACTIVE"), written to 0x605A at
start-up by :class:`~sea_hri.drivers.canopen.driver.CanopenDriver`; the master commands it with
the quick-stop controlword, and every drive also enters it by itself when it loses its master
(heartbeat consumer 0x1016, RPDO deadline 0x1400:5, abort connection option 0x6007 = 3).

In FAULT (and every state with the power stage off) CiA 402 drives apply no torque: the motor is
held only by its holding brake, which the driver asks the drive to apply automatically whenever
the power stage is off (brake automation); an actuator without a brake lets the link fall on a
drive fault. The emulated CANopen drives model exactly this
(:class:`~sea_hri.drivers.emulation.emulated_drive.EmulatedArm`); the design per event is in
``docs/drivers.md``. :class:`~sea_hri.drivers.emulation.simulated.SimulatedDriver` (no CANopen)
holds its motors in every stopped state and after a few missed commands: a model of the
configured behaviour with a brake, not of a drive's object dictionary.

The hold law the emulated drives run (:meth:`MotorHold.torque`, applied per joint by
:class:`HeldMotors`) is a motor-side PD with spring feed-forward, at the drive's cycle:

    τ = τ_o + K_h (θ_hold − θ) − D_h θ'        [N·m, reflected to the joint]

with ``τ_o`` the spring torque read by the drive's own spring potentiometer [N·m], ``θ``, ``θ_hold``
[rad] and ``θ'`` [rad/s] the motor angle, held angle and speed reflected to the joint.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...core.errors import ConfigError


@dataclass(frozen=True)
class MotorHold:
    """Gains of the motor hold (reflected to the joint).

    Attributes:
        stiffness_Nm_per_rad: ``K_h`` of the motor position hold [N·m/rad].
        damping_Nms_per_rad: ``D_h`` [N·m·s/rad]; the default 20 = ``2 sqrt(K_h B)`` with
            ``B = 0.05 kg·m²`` is critical damping of that rotor inertia.
    """

    stiffness_Nm_per_rad: float = 2000.0
    damping_Nms_per_rad: float = 20.0

    def __post_init__(self) -> None:
        for key in ("stiffness_Nm_per_rad", "damping_Nms_per_rad"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0.0):
                raise ConfigError(f"hold key {key!r} must be finite and >= 0, got {value!r}")

    def torque(self, theta: np.ndarray, dtheta: np.ndarray, tau_o: np.ndarray, theta_hold: np.ndarray) -> np.ndarray:
        """Hold torque ``τ_o + K_h (θ_hold − θ) − D_h θ'`` [N·m], arrays (n,)."""
        return tau_o + self.stiffness_Nm_per_rad * (theta_hold - theta) - self.damping_Nms_per_rad * dtheta


DEFAULT_HOLD = MotorHold()  #: the default hold gains (2000 N·m/rad, 20 N·m·s/rad)


class HeldMotors:
    """Which motors of an arm are in motor hold, since which cycle, and at which motor angle.

    The one implementation of the drive side of the safe state, used by every emulated drive.

    Args:
        gains: The hold gains.
        n: Number of joints.
        held: Whether every motor starts held.
    """

    def __init__(self, gains: MotorHold, n: int, *, held: bool) -> None:
        self.gains = gains
        self.held = np.full(n, held, dtype=bool)  #: per joint: the motor is held
        self.theta_hold = np.zeros(n)  #: motor angle each held motor is held at [rad]
        self.since: list[int | None] = [None] * n  #: cycle from which each motor is held (None: running)

    def set(self, j: int, hold: bool, theta_j: float, k: int) -> None:
        """Hold (``hold``) or run motor ``j`` from cycle ``k``; a motor that starts holding is held
        at its current angle ``theta_j`` [rad]."""
        if hold and not self.held[j]:
            self.theta_hold[j] = theta_j
            self.since[j] = k
        if not hold:
            self.since[j] = None
        self.held[j] = hold

    def torque(
        self, command: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, tau_o: Callable[[], np.ndarray]
    ) -> np.ndarray:
        """Motor torque (n,) [N·m]: ``command`` where the motor runs, the hold torque where it is held.

        ``tau_o()`` gives the spring torque the drives measure [N·m]; it is only evaluated when a
        motor is held. With no motor held, ``command`` itself is returned.
        """
        if not self.held.any():
            return command
        return np.where(self.held, self.gains.torque(theta, dtheta, tau_o(), self.theta_hold), command)
