"""Observer (49)-(50) and the well-posed θ^_d'' (filtered derivative); the printed one diverges."""

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control import ControllerConfig, HRIController
from sea_hri.control.observer import DesiredInputObserver, FilteredDerivative
from sea_hri.core.errors import ConfigError
from sea_hri.interaction.human import NoHuman
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.model.regressor import true_parameters
from sea_hri.sim.simulation import simulate
from sea_hri.control.trajectory import paper_circle

DT = 1e-3


@pytest.mark.parametrize("N", [5.0, 20.0])
def test_filtered_derivative_within_bandwidth(N):
    """At ω = N/10 the estimate is within |jω/(jω+N) − ... | = ω/√(ω²+N²) ≈ 10 % of A ω of the truth."""
    d = FilteredDerivative(1, "filtered", N, DT)
    omega, A = N / 10.0, 0.7
    d.reset(np.zeros(1), np.array([A * omega]))
    t = np.arange(int(4 * 2 * np.pi / omega / DT)) * DT
    est = np.array([d.update(np.array([A * np.sin(omega * tk)]))[0] for tk in t])
    true = A * omega * np.cos(omega * t)
    late = t > t[-1] / 2
    bound = omega / np.hypot(omega, N) * A * omega
    err = np.abs(est - true)[late].max()
    assert err <= 1.02 * bound
    assert err >= 0.9 * bound  # the stated bound is the actual error (first-order lag), not slack


def test_derivative_modes():
    u = np.array([1.0, 2.0])
    bd = FilteredDerivative(2, "backward_difference", 10.0, DT)
    bd.reset(np.zeros(2))
    np.testing.assert_allclose(bd.update(u), u / DT)
    none = FilteredDerivative(2, "none", 10.0, DT)
    none.reset(np.zeros(2))
    assert not none.update(u).any()
    with pytest.raises(ConfigError, match="theta_d_ddot"):
        FilteredDerivative(2, "exact", 10.0, DT)


@pytest.mark.parametrize("L_o, psi0", [(0.0, 1.0), (20.0, 0.0)])
def test_observer_converges_on_a_consistent_rotor(L_o, psi0):
    """Rotor exactly on θ_d(t) under τ = Bθ_d'' + D_θθ_d' + τ_o: e_o → 0, θ^_d' → θ_d' from e_o(0) = 0.1."""
    B, D, K_e, beta = np.array([0.2]), np.array([1.0]), np.array([80.0]), 100.0
    obs = DesiredInputObserver(B, beta, K_e, np.array([L_o]), DT)
    th = lambda t: 0.3 * np.sin(2 * t)  # noqa: E731
    dth = lambda t: 0.6 * np.cos(2 * t)  # noqa: E731
    ddth = lambda t: -1.2 * np.sin(2 * t)  # noqa: E731
    obs.reset(np.array([th(0) - 0.1]), np.array([dth(0)]), np.array([psi0]))
    errs, derr = [], []
    for k in range(3000):
        t = k * DT
        tau_o = np.array([50.0 * th(t)])
        _, dhat, e_o = obs.output(np.array([th(t)]))
        errs.append(abs(e_o[0]))
        derr.append(abs(dhat[0] - dth(t)))
        tau = B * ddth(t) + D * dth(t) + tau_o
        obs.advance(tau, tau_o, np.array([dth(t)]))
    assert errs[0] == pytest.approx(0.1)
    assert max(errs[2000:]) < 2e-3 and max(derr[2000:]) < 2e-2


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def _run(robot, mode, duration=0.5):
    plant = ElasticJointPlant(robot, PlantConfig())
    meas = plant.reset(np.array([0.776, 1.057]))
    ctl = HRIController(robot, paper_circle(), ControllerConfig(theta_d_ddot=mode, saturate=False),
                        psi_q0=true_parameters(robot))
    return simulate(plant, ctl, NoHuman(), duration, measurement=meas)


def test_printed_backward_difference_diverges_and_filtered_does_not(two_link):
    """equations.md failure 1: the raw backward difference of θ^_d' makes (53) implicit and diverges."""
    raw = _run(two_link, "backward_difference")
    assert raw.diverged and raw.diverged_at_s < 0.2
    for mode in ("filtered", "none"):
        log = _run(two_link, mode)
        assert not log.diverged and np.abs(log.tau).max() < 50.0


def test_observer_step_is_49_term_by_term():
    """One period of (49)-(50): θ^_d, η and ψ^_o move exactly as printed, ``K_e e_o`` included (dropping or
    flipping a term fails)."""
    B, beta, K_e, L_o, dt = np.array([0.2, 0.5]), 100.0, np.array([80.0, 40.0]), np.array([20.0, 10.0]), 1e-3
    obs = DesiredInputObserver(B, beta, K_e, L_o, dt)
    obs.reset(np.array([0.3, -0.2]), np.array([0.1, 0.4]), psi_o=np.array([0.5, 1.5]))
    theta_d = np.array([0.31, -0.23])
    theta_hat, dtheta_hat, e_o = (v.copy() for v in obs.output(theta_d))
    np.testing.assert_allclose(e_o, theta_d - np.array([0.3, -0.2]))
    np.testing.assert_allclose(dtheta_hat, np.array([0.1, 0.4]) + beta * e_o)
    eta, psi_o = obs.eta.copy(), obs.psi_o.copy()
    tau, tau_o, dtheta = np.array([2.0, -1.0]), np.array([1.5, -0.5]), np.array([0.12, 0.35])
    obs.advance(tau, tau_o, dtheta)
    np.testing.assert_allclose(obs.theta_hat, theta_hat + dt * dtheta_hat)
    np.testing.assert_allclose(obs.eta, eta + dt / B * (tau - tau_o - psi_o * eta + K_e * e_o), rtol=1e-13)
    np.testing.assert_allclose(obs.psi_o, psi_o - dt * L_o * eta * (dtheta - eta), rtol=1e-13)
