"""Motor level (51)-(54): the formula, and the closed loop (56) on a rotor alone."""

import numpy as np
import pytest

from sea_hri.control import ControllerConfig
from sea_hri.control.motor_level import MotorLevel
from sea_hri.core.errors import ConfigError

DT = 1e-3


def test_torque_formula_53():
    B, a, Kt = np.array([0.2, 0.3]), 4.0, np.array([20.0, 25.0])
    ml = MotorLevel(B, a, Kt, np.array([1e-3, 1e-3]), DT)
    ml.reset(np.array([0.5, 0.7]))
    th, dth, tau_o = np.array([0.1, -0.2]), np.array([0.3, 0.1]), np.array([2.0, -1.0])
    th_h, dth_h, ddth_h = np.array([0.12, -0.25]), np.array([0.2, 0.15]), np.array([1.0, -2.0])
    tau = ml.torque(th, dth, tau_o, th_h, dth_h, ddth_h).copy()
    dthr = dth_h - a * (th - th_h)
    s = dth - dthr
    ddthr = ddth_h - a * (dth - dth_h)
    np.testing.assert_allclose(tau, tau_o - Kt * s + B * ddthr + dthr * np.array([0.5, 0.7]), atol=1e-14)
    psi = ml.psi_theta.copy()
    ml.adapt()
    np.testing.assert_allclose(ml.psi_theta, psi - DT * 1e-3 * dthr * s)


@pytest.mark.parametrize("psi0", [1.0, 0.0])
def test_rotor_tracks_a_smooth_reference(psi0):
    """Rotor B θ'' + D_θ θ' = τ − τ_o under (53) with exact θ^_d derivatives: Δθ^ → 0 (56)."""
    B, D = np.array([0.2]), np.array([1.0])
    ml = MotorLevel(B, 4.0, np.array([20.0]), np.array([0.5]), DT)
    ml.reset(np.array([psi0]))
    th, dth = np.array([0.2]), np.zeros(1)  # 0.2 rad off at start
    errs = []
    h = 1e-4
    for k in range(5000):
        t = k * DT
        ref = (np.array([0.3 * np.sin(t)]), np.array([0.3 * np.cos(t)]), np.array([-0.3 * np.sin(t)]))
        errs.append(abs(th[0] - ref[0][0]))
        tau_o = 50.0 * th  # link held at q = 0
        tau = ml.torque(th, dth, tau_o, *ref).copy()
        ml.adapt()
        for _ in range(10):  # rotor dynamics (4), Euler at 0.1 ms, τ held
            ddth = (tau - D * dth - 50.0 * th) / B
            th, dth = th + h * dth, dth + h * ddth
    assert errs[0] == pytest.approx(0.2)
    assert max(errs[3000:]) < (2e-3 if psi0 == 1.0 else 2e-2)


def test_projection_keeps_the_friction_estimate_within_its_bounds():
    """(54) projected on [0, ψ_θ,max]: an update that would leave the box stops at its face."""
    B = np.array([0.2, 0.2])
    ml = MotorLevel(B, 4.0, np.array([20.0, 20.0]), np.array([1e3, 1e3]), DT, psi_theta_max=np.array([2.0, np.inf]))
    ml.reset(np.array([1.9, 0.05]))
    th, dth = np.zeros(2), np.array([1.0, -1.0])
    # θ' = ±1 with the reference at rest: s_θ = θ' and θ_r' = 0, so push θ_r' through θ^_d' instead
    ml.torque(th, dth, np.zeros(2), np.zeros(2), np.array([2.0, 2.0]), np.zeros(2))
    # θ_r' = 2, s_θ = (1 − 2, −1 − 2) = (−1, −3): ψ' = −L θ_r' s_θ = (+2000, +6000) per s: 2 and 6 per step
    ml.adapt()
    assert ml.psi_theta[0] == 2.0  # stopped at the bound
    assert ml.psi_theta[1] == pytest.approx(0.05 + 6.0)  # no bound on the second joint
    ml.torque(th, -dth, np.zeros(2), np.zeros(2), np.array([2.0, 2.0]), np.zeros(2))
    ml.adapt()  # s_θ = (−3, −1): the first moves up again (held at 2), the second up by 2
    assert ml.psi_theta[0] == 2.0
    ml.torque(th, np.array([5.0, 5.0]), np.zeros(2), np.zeros(2), np.array([2.0, 2.0]), np.zeros(2))
    ml.adapt()  # s_θ = (3, 3): ψ' = −6000 per s, −6 per step: both clip at 0
    assert ml.psi_theta[0] == 0.0 and ml.psi_theta[1] == pytest.approx(2.05)


def test_friction_bound_from_the_controller_config():
    with pytest.raises(ConfigError):
        ControllerConfig(psi_theta_max_Nms_per_rad=0.0)
    assert ControllerConfig(psi_theta_max_Nms_per_rad=(1.0, 2.0)).psi_theta_max_Nms_per_rad == (1.0, 2.0)


def test_torque_stacked_is_torque_bit_for_bit():
    """``torque_stacked`` (the controller's) runs the same operations as ``torque`` on stacks."""
    rng = np.random.default_rng(5)
    n = 7
    a = MotorLevel(rng.uniform(0.1, 1.0, n), 30.0, rng.uniform(5, 50, n), rng.uniform(0, 1e-2, n), DT)
    b = MotorLevel(a.B, a.alpha, a.K_theta, a.L_theta, DT)
    a.reset(rng.uniform(0.0, 2.0, n))
    b.reset(a.psi_theta.copy())
    for _ in range(50):
        th, dth, tau_o = rng.standard_normal((3, n))
        hats = rng.standard_normal((3, n))  # [θ^_d'', θ^_d', θ^_d]
        t1 = a.torque(th, dth, tau_o, hats[2], hats[1], hats[0]).copy()
        t2 = b.torque_stacked(th, dth, tau_o, hats).copy()
        assert np.array_equal(t1, t2)
        for x, y in ((a.s_theta, b.s_theta), (a.dtheta_r, b.dtheta_r), (a.ddtheta_r, b.ddtheta_r)):
            assert np.array_equal(x, y)
        a.adapt()
        b.adapt()
        assert np.array_equal(a.psi_theta, b.psi_theta)
