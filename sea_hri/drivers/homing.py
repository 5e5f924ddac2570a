"""Homing of the motor encoders from the potentiometers, with checks of direction, spring zero and torque sign.

An incremental encoder's count at power-up is arbitrary; the potentiometers are absolute. With the arm at
rest on its springs, SEA statics (paper eq. (1), ``τ_o = K (θ − q)``) give the motor angle the encoder
should read:

    θ₀ = q + τ_o / K                                    [rad, reflected to the joint]

from the joint potentiometer ``q`` and the spring potentiometer ``τ_o``, so the encoder offset is
``offset = counts − θ₀ / (d ρ 2π / cpr)`` (:mod:`sea_hri.drivers.calibration`). :func:`home` brings
the drives up (bumpless: torque mode with the spring's torque as feed-forward), holds them at
``τ = τ_o`` for ``hold_cycles`` and averages the readings, then checks, per joint:

* **spring zero** (and the joint potentiometer's sign): at rest the spring carries gravity,
  ``|τ_o − g(q)| ≤ spring_zero_tolerance_Nm`` (``g`` of the robot model);
* **direction and torque sign**: a small torque step ``step_Nm`` for ``step_cycles`` must turn the motor
  forward, ``Δθ > 0`` (with the offset just found), and load the spring accordingly:
  ``Δτ_o`` and ``K (Δθ − Δq)`` agree in sign and within a factor 2. A motor direction, spring gain or
  torque sign written with the wrong sign fails this.

Only the offset is changed; a failed check names the joint and what disagreed, and nothing is written.
``sea-hri drive CONFIG --calibrate`` runs it and writes ``calibration.toml``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import DriverError
from ..core.measurement import Measurement
from ..model.robot import SEARobot
from .calibration import JointCalibration
from .canopen.driver import CanopenDriver


@dataclass(frozen=True)
class JointHoming:
    """Result for one joint: readings at rest, the offset found, the checks (name -> (passed, detail))."""

    joint: str
    counts: float
    q_rad: float
    tau_o_Nm: float
    gravity_Nm: float
    theta0_rad: float
    encoder_offset_counts: int
    checks: dict[str, tuple[bool, str]]

    @property
    def ok(self) -> bool:
        """Every check passed."""
        return all(passed for passed, _ in self.checks.values())


def _tau_o(m: Measurement) -> np.ndarray:
    if m.tau_o is None:
        raise DriverError("homing needs the spring torque tau_o (a driver with spring potentiometers)")
    return m.tau_o


def home(
    driver: CanopenDriver,
    robot: SEARobot,
    *,
    hold_cycles: int = 200,
    step_Nm: float = 0.5,
    step_cycles: int = 100,
    spring_zero_tolerance_Nm: float = 0.5,
    paced: bool = True,
) -> list[JointHoming]:
    """Home every joint of ``driver`` (not yet opened; opened and closed here); see the module docstring.

    ``paced``: cycle ``k`` starts at ``t_0 + k T`` (``T`` the driver's period; real drives need the SYNC
    period they were configured with); ``False`` runs the cycles back to back (lock-step emulation)."""
    cal = driver.cal
    K = np.asarray(robot.sea.K, dtype=float)
    m = driver.open()
    period = driver.config.period_s
    t0 = time.monotonic()

    def pace(k: int) -> None:
        if paced:
            delay = t0 + k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)

    try:
        counts = np.zeros(driver.n)
        q = np.zeros(driver.n)
        tau_o = np.zeros(driver.n)
        k = 0
        n_avg = 0
        for _ in range(hold_cycles):
            k += 1
            pace(k)
            driver.write(_tau_o(m))
            got = driver.read(k)
            if got is None:
                raise DriverError(f"homing: cycle {k}: {driver.health.detail}")
            m = got
            if k > hold_cycles // 2:  # average the second half (the first settles the feed-forward)
                counts += driver.raw("raw_position")
                q += m.q
                tau_o += _tau_o(m)
                n_avg += 1
        counts, q, tau_o = counts / n_avg, q / n_avg, tau_o / n_avg
        theta0 = q + tau_o / K
        per_count = np.array([j.motor_direction * j.rho * 2.0 * np.pi / j.encoder_counts_per_rev for j in cal.joints])
        offset = np.round(counts - theta0 / per_count).astype(int)
        hold = tau_o.copy()
        start_counts, start_q, start_tau = driver.raw("raw_position").copy(), m.q.copy(), _tau_o(m).copy()
        for _ in range(step_cycles):
            k += 1
            pace(k)
            driver.write(hold + step_Nm)
            got = driver.read(k)
            if got is None:
                raise DriverError(f"homing: cycle {k}: {driver.health.detail}")
            m = got
        d_theta = (driver.raw("raw_position") - start_counts) * per_count
        d_q, d_tau = m.q - start_q, _tau_o(m) - start_tau
        driver.safe_stop()
    finally:
        driver.close()
    g = robot.gravity(q)
    out = []
    for j, name in enumerate(driver.info.joint_names):
        checks: dict[str, tuple[bool, str]] = {}
        err = tau_o[j] - g[j]
        checks["spring zero"] = (
            abs(err) <= spring_zero_tolerance_Nm,
            f"at rest tau_o = {tau_o[j]:.3f} N·m, g(q) = {g[j]:.3f} N·m (difference {err:+.3f}, "
            f"tolerance {spring_zero_tolerance_Nm:g})",
        )
        checks["direction"] = (
            d_theta[j] > 0,
            f"a {step_Nm:+g} N·m step turned theta by {d_theta[j] * 1e3:+.3f} mrad (must be > 0)",
        )
        expected = K[j] * (d_theta[j] - d_q[j])
        ratio = d_tau[j] / expected if expected != 0 else float("nan")
        checks["torque sign"] = (
            bool(0.5 <= ratio <= 2.0),
            f"spring pot d tau_o = {d_tau[j]:+.4f} N·m vs K (d theta - d q) = {expected:+.4f} N·m (ratio {ratio:.2f})",
        )
        out.append(
            JointHoming(
                name,
                float(counts[j]),
                float(q[j]),
                float(tau_o[j]),
                float(g[j]),
                float(theta0[j]),
                int(offset[j]),
                checks,
            )
        )
    return out


def homed_calibrations(cals: list[JointCalibration], results: list[JointHoming]) -> list[JointCalibration]:
    """The calibrations with the encoder offsets found (a joint whose checks failed raises DriverError)."""
    bad = [r for r in results if not r.ok]
    if bad:
        lines = [f"{r.joint}: {n}: {d}" for r in bad for n, (ok, d) in r.checks.items() if not ok]
        raise DriverError("homing failed: " + "; ".join(lines))
    return [replace(c, encoder_offset_counts=r.encoder_offset_counts) for c, r in zip(cals, results)]
