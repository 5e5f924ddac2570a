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
the quick-stop controlword. On a drive fault the driver asks for a quick-stop ramp as the fault
reaction (0x605E = 2); in FAULT itself CiA 402 switches the power stage off, so a real drive does
not hold the motor there. The emulated drives hold the motor in every state but OPERATION ENABLED
(FAULT included), and also when the master falls silent.

What is NOT configured yet (a later change adds it): nothing makes a real drive *detect* that its
master is gone. The driver writes abort connection option code 0x6007 = 3 (quick stop), but no
heartbeat (producer 0x1017 / consumer 0x1016), no node guarding (0x100C / 0x100D) and no RPDO
deadline (event timer) are set up, so a real drive that loses its master keeps its last target
torque. The emulated drives (:class:`~sea_hri.drivers.emulation.emulated_drive.EmulatedArm`,
:class:`~sea_hri.drivers.emulation.simulated.SimulatedDriver`) do quick-stop after a few cycles
without a command; that models the intended behaviour, not what the hardware is told to do.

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
