"""Closed-loop modes of one SEA joint under the law (robot in charge), linearised and decoupled.

Run: ``python benchmarks/linear_modes.py [--M 0.27] [--gain K_q=8] [--velocity-lag-s 0.001] ...``.

The whole arm, sampled at the control rate (``sea_hri.control.tuning``: the actual controller and the
exact discretisation of the linearised plant, at 6 configurations):
``python benchmarks/linear_modes.py --robot two_link --q0 0.777096 1.057314 [--sea FILE] [--gain ...]``.

One joint of inertia ``M`` [kg·m²] (e.g. the smallest eigenvalue of the arm's ``M(q)``), exact model
compensation, ``w = 1``, regulation to a fixed point: link ``M q'' = K(θ − q) − D_q q'``, rotor
``B θ'' = τ − K(θ − q) − D_θ θ'``; robot level (12)-(15) with ``q'_r = −α_q q``; observer (49) with
``D^_θo = D_θ``; ``θ^_d''`` the filtered derivative ``N s/(s + N)`` of ``θ^_d'``; motor level (51)-(53) with
``ψ^_θ = D_θ``. The controller may see ``K^ ≠ K`` (``--K-hat``) and a ``q'`` lagged by a first-order filter
(``--velocity-lag-s``, a stand-in for a differentiated potentiometer). The state matrix is built by
differencing the (linear) right-hand side; the script prints every mode's frequency and damping ratio,
lightest damped first, for the V-A gains (``sea_hri.control.Gains()``) with the overrides given.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from sea_hri.control import Gains


def state_matrix(
    gains: Gains,
    M: float,
    K: float = 50.0,
    B: float = 0.2,
    D_q: float = 2.5,
    D_theta: float = 1.0,
    N: float = 5.0,
    K_hat: float | None = None,
    velocity_lag_s: float = 0.0,
) -> np.ndarray:
    """``A`` of ``x' = A x``, ``x = (q, q', θ, θ', θ^_d, η, ζ, v)`` (ζ: filter state, v: lagged ``q'``)."""
    K_hat = K if K_hat is None else K_hat
    a_q, K_q = gains.alpha_q, float(gains.vector("K_q", 1)[0])
    a_t, K_t = gains.alpha_theta, float(gains.vector("K_theta", 1)[0])
    beta, K_e = gains.beta, float(gains.vector("K_e", 1)[0])

    def f(x: np.ndarray) -> np.ndarray:
        q, dq_true, th, dth, thh, eta, zeta, v = x
        dq = v if velocity_lag_s > 0 else dq_true
        s_q = dq + a_q * q
        dq_r, ddq_r = -a_q * q, -a_q * dq
        theta_d = q - (K_q * s_q - M * ddq_r - D_q * dq_r) / K_hat  # (15), exact model
        e_o = theta_d - thh
        dthh = eta + beta * e_o  # (49)
        d = zeta + N * dthh  # N s/(s + N) of θ^_d' in state form
        dtheta_r = dthh - a_t * (th - thh)  # (52)
        s_t = dth - dtheta_r  # (51)
        ddtheta_r = d - a_t * (dth - dthh)
        tau = K_hat * (th - q) - K_t * s_t + B * ddtheta_r + D_theta * dtheta_r  # (53)
        deta = (tau - K_hat * (th - q) - D_theta * eta + K_e * e_o) / B  # (49)
        ddq = (K * (th - q) - D_q * dq_true) / M
        ddth = (tau - K * (th - q) - D_theta * dth) / B
        dv = (dq_true - v) / velocity_lag_s if velocity_lag_s > 0 else 0.0
        return np.array([dq_true, ddq, dth, ddth, dthh, deta, -N * d, dv])

    n = 8
    A = np.zeros((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        A[:, i] = f(e) - f(np.zeros(n))
    return A


def modes(A: np.ndarray) -> list[tuple[float, float, complex]]:
    """``(frequency [Hz], damping ratio, eigenvalue)`` of each mode (one per conjugate pair), least damped first."""
    out = []
    for lam in np.linalg.eigvals(A):
        if lam.imag < -1e-9 or abs(lam) < 1e-9:
            continue
        wn = abs(lam)
        out.append((wn / (2 * np.pi), -lam.real / wn, complex(lam)))
    return sorted(out, key=lambda m: m[1])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--M", type=float, nargs="+", default=[0.27, 0.6, 2.0], help="link inertias [kg·m²]")
    p.add_argument("--D-q", type=float, default=2.5, help="link friction [N·m·s/rad]")
    p.add_argument("--K-hat", type=float, default=None, help="the controller's K [N·m/rad] (default: the plant's 50)")
    p.add_argument("--velocity-lag-s", type=float, default=0.0, help="first-order lag of the q' the law sees [s]")
    p.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="override a gain of Gains()")
    p.add_argument("--circle", action="store_true", help="print λ_min(M(q)) of the two-link arm along the V-A circle")
    p.add_argument("--robot", default=None, help="the whole arm instead: a robot name or URDF (sampled closed loop)")
    p.add_argument("--sea", default=None, help="SEA sidecar TOML for --robot")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate for --robot [Hz]")
    p.add_argument("--q0", type=float, nargs="+", default=None, help="configuration to spread around [rad]")
    a = p.parse_args(argv)
    if a.robot is not None:
        from sea_hri import load_robot
        from sea_hri.control.tuning import closed_loop_modes, sample_configurations

        robot = load_robot(a.robot, sea_file=a.sea, q0=a.q0)
        gains = Gains().replace(**{k: float(v) for k, v in (g.split("=", 1) for g in a.gain)})
        ms = closed_loop_modes(robot, gains, 1.0 / a.rate, sample_configurations(robot))
        print(f"{robot.name}: {len(ms)} modes over 6 configurations at {a.rate:g} Hz")
        for m in ms[:3]:
            print(f"  least damped: {m}")
        print(f"  slowest:      {max(ms, key=lambda m: m.time_constant_s)}")
        return 0
    if a.circle:
        import pinocchio as pin

        from sea_hri import load_robot
        from sea_hri.app.robustness import ik_two_link

        robot = load_robot("two_link")
        data = robot.model.createData()
        lam = []
        for t in np.linspace(0.0, 4.0 * np.pi, 400):
            Mq = pin.crba(robot.model, data, ik_two_link(0.2 + 0.2 * np.sin(0.5 * t), 0.4 + 0.2 * np.cos(0.5 * t)))
            lam.append(np.linalg.eigvalsh(np.triu(Mq) + np.triu(Mq, 1).T)[0])
        print(f"two_link along the circle (63): lambda_min(M(q)) from {min(lam):.3f} to {max(lam):.3f} kg·m²")
    gains = Gains().replace(**{k: float(v) for k, v in (g.split("=", 1) for g in a.gain)})
    print(
        f"gains: alpha_q {gains.alpha_q}, K_q {gains.K_q}, alpha_theta {gains.alpha_theta}, K_theta {gains.K_theta}, "
        f"beta {gains.beta}, K_e {gains.K_e}; D_q {a.D_q}, K_hat {a.K_hat or 50.0}, q' lag {a.velocity_lag_s} s"
    )
    for M in a.M:
        A = state_matrix(gains, M, D_q=a.D_q, K_hat=a.K_hat, velocity_lag_s=a.velocity_lag_s)
        print(f"M = {M} kg·m² (K_q/M = {float(gains.vector('K_q', 1)[0]) / M:.0f} rad/s):")
        for hz, zeta, lam in modes(A)[:3]:
            print(f"  {hz:8.3f} Hz  damping ratio {zeta:+.4f}  ({lam.real:+.2f} {lam.imag:+.2f}j /s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
