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
start-up; a drive that loses its master (no RPDO / SYNC) does the same (abort connection option
code 0x6007 = 3, quick stop), so the state is reached even when the bus is gone.

The hold law a drive runs (and that the simulated driver and the emulated drive implement) is a
motor-side PD with spring feed-forward, at the drive's cycle:

    τ = τ_o + K_h (θ_hold − θ) − D_h θ'        [N·m, reflected to the joint]

with ``τ_o`` the spring torque read by the drive's own spring potentiometer. A real drive may
instead close its holding brake; the link-side behaviour is the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...core.errors import ConfigError


@dataclass(frozen=True)
class MotorHold:
    """Gains of the motor hold (reflected to the joint).

    Attributes:
        stiffness_Nm_per_rad: ``K_h`` of the motor position hold.
        damping_Nms_per_rad: ``D_h``; the default ``2 sqrt(K_h B)`` with ``B = 0.05 kg·m²`` is
            critical damping of the rotor of the shipped one-joint arm.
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
