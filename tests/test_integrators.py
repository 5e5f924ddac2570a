"""Tests of sea_hri.sim.integrators: the compiled Runge-Kutta maps on a linear elastic joint.

With a rigid link of inertia ``I`` and no gravity, eqs (3)-(4) are linear,
``y' = A y + b τ``, so the exact solution over a step with ``τ`` held is a matrix
exponential; the compiled maps must reproduce each method's order against it.
"""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.sim.integrators import HEUN, METHODS, RK4, compile_step, substep

K, B, DTH, DQ, INERTIA = 50.0, 0.2, 0.3, 0.1, 0.5


def _linear_accel(i, q, v, tau_link):
    """Link side of eq. (3) for a rigid link without gravity: ``I q'' = τ_link``."""
    return tau_link / INERTIA


def _exact(y0: np.ndarray, tau: float, T: float) -> np.ndarray:
    """Exact state after ``T`` of ``I q'' + D_q q' + K(q − θ) = 0``, ``B θ'' + D_θ θ' + K(θ − q) = τ``."""
    A = np.array([
        [0, 1, 0, 0, 0],
        [-K / INERTIA, -DQ / INERTIA, K / INERTIA, 0, 0],
        [0, 0, 0, 1, 0],
        [K / B, 0, -K / B, -DTH / B, 1 / B],
        [0, 0, 0, 0, 0],  # τ held: τ' = 0
    ])
    return (_expm(A * T) @ np.append(y0, tau))[:4]


def _expm(A: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a 30-term Taylor series (A is defective
    here: the free rigid-body mode driven by a constant τ is a Jordan block, so no eigen-split)."""
    s = max(0, int(np.ceil(np.log2(max(np.abs(A).sum(axis=1).max(), 1e-300)))) + 1)
    X = A / 2.0 ** s
    E, term = np.eye(len(A)), np.eye(len(A))
    for k in range(1, 30):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _integrate(method: str, h: float, T: float, y0: np.ndarray, tau: float) -> np.ndarray:
    maps = compile_step(method, h, np.array([K]), np.array([B]), np.array([DTH]), np.array([DQ]))
    Z = maps.new_work_vector()
    Z[maps.layout.state] = y0
    Z[maps.layout.tau] = tau
    for _ in range(int(round(T / h))):
        substep(maps, Z, _linear_accel)
    return Z[maps.layout.state].copy()


Y0 = np.array([0.1, -0.2, 0.05, 0.3])


def test_exact_solution_helper_is_right():
    # independent check of the reference: y(T) satisfies y' = A y + b τ by finite differences
    T, eps = 0.37, 1e-5
    d = (_exact(Y0, 1.5, T + eps) - _exact(Y0, 1.5, T - eps)) / (2 * eps)
    q, dq, th, dth = _exact(Y0, 1.5, T)
    expected = [dq, (-DQ * dq - K * (q - th)) / INERTIA, dth, (1.5 - DTH * dth - K * (th - q)) / B]
    np.testing.assert_allclose(d, expected, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("method,order", [("rk4", 4), ("heun", 2), ("symplectic_euler", 1)])
def test_order_against_exact_solution(method, order):
    T = 0.5
    exact = _exact(Y0, 1.5, T)
    errors = [np.abs(_integrate(method, h, T, Y0, 1.5) - exact).max() for h in (4e-3, 2e-3, 1e-3)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # halving the step divides the error by 2^order
    # (measured: rk4 16.2, 16.1; heun 4.04, 4.02; symplectic Euler 2.24, 2.12)
    assert np.all(ratios > 0.85 * 2.0 ** order) and np.all(ratios < 1.2 * 2.0 ** order), ratios


def test_rk4_matches_exact_solution_closely():
    err = np.abs(_integrate("rk4", 1e-4, 1.0, Y0, 1.5) - _exact(Y0, 1.5, 1.0)).max()
    assert err < 1e-11  # measured 1.8e-12


def test_symplectic_euler_energy_bounded_heun_drifts():
    """Undamped: symplectic Euler's energy error oscillates, Heun's grows (|1 + z + z²/2| > 1 on iℝ)."""
    def energy(y):
        q, dq, th, dth = y
        return 0.5 * INERTIA * dq ** 2 + 0.5 * B * dth ** 2 + 0.5 * K * (th - q) ** 2

    def energy_errors(method):
        maps = compile_step(method, 5e-3, np.array([K]), np.array([B]), np.zeros(1), np.zeros(1))
        Z = maps.new_work_vector()
        Z[maps.layout.state] = Y0
        E0, errs = energy(Y0), []
        for _ in range(8000):
            substep(maps, Z, _linear_accel)
            errs.append(abs(energy(Z[:4]) - E0))
        return np.array(errs)

    se = energy_errors("symplectic_euler")
    assert se[4000:].max() < 1.05 * se[:4000].max()
    he = energy_errors("heun")
    assert he[4000:].max() > 1.5 * he[:4000].max()


def test_tableaus_are_consistent():
    for tab in (RK4, HEUN):
        assert abs(sum(tab.b) - 1.0) < 1e-15
        assert len(tab.a) == tab.stages
        assert all(len(row) == i for i, row in enumerate(tab.a))
    assert METHODS["rk4"] == (4, 4) and METHODS["heun"] == (2, 2) and METHODS["symplectic_euler"] == (1, 1)


def test_maps_shapes_and_readonly():
    n = 3
    maps = compile_step("rk4", 1e-3, np.full(n, 10.0), np.ones(n), np.zeros(n), np.zeros(n))
    assert maps.layout.size == 10 * n
    assert len(maps.stage) == 4
    assert all(P.shape == (3 * n, 10 * n) for P in maps.stage)
    assert maps.final.shape == (4 * n, 10 * n)
    with pytest.raises(ValueError):
        maps.final[0, 0] = 1.0


@pytest.mark.parametrize("method,h", [("rk5", 1e-3), ("rk4", 0.0), ("rk4", -1e-3), ("rk4", float("nan"))])
def test_bad_arguments(method, h):
    with pytest.raises(ConfigError):
        compile_step(method, h, np.ones(1), np.ones(1), np.zeros(1), np.zeros(1))


# -- linear stability of the step maps (sea_hri.sim.integrators.linear_step_matrix) ---------------
def test_linear_step_matrix_is_the_stability_polynomial():
    from sea_hri.sim.integrators import linear_step_matrix

    A = np.array([[-3.0]])
    z = -3.0 * 0.1
    assert linear_step_matrix("rk4", 0.1, A)[0, 0] == pytest.approx(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
    assert linear_step_matrix("heun", 0.1, A)[0, 0] == pytest.approx(1 + z + z**2 / 2)
    # symplectic Euler on an oscillator q'' = -w² q: [q⁺, v⁺] = [[1 - h²w², h], [-h w², 1]] [q, v]
    w, h = 5.0, 0.1
    Phi = linear_step_matrix("symplectic_euler", h, np.array([[0.0, 1.0], [-(w**2), 0.0]]))
    assert Phi == pytest.approx(np.array([[1 - h * h * w * w, h], [-h * w * w, 1.0]]))


def test_largest_stable_step_known_limits():
    from sea_hri.sim.integrators import largest_stable_step

    # real axis: RK4 |R(z)| <= 1 for z >= -2.7853, Heun for z >= -2; symplectic Euler on an oscillator: h <= 2/w
    assert largest_stable_step("rk4", np.array([[-1.0]]), 10.0) == pytest.approx(2.7853, rel=2e-3)
    assert largest_stable_step("heun", np.array([[-1.0]]), 10.0) == pytest.approx(2.0, rel=2e-3)
    w = 5.0
    osc = np.array([[0.0, 1.0], [-(w**2), -1e-3]])
    assert largest_stable_step("symplectic_euler", osc, 10.0) == pytest.approx(2.0 / w, rel=2e-3)
    assert largest_stable_step("rk4", np.array([[-1.0]]), 1.0) == 1.0  # stable at the cap
