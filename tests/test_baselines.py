"""Baselines of Figs. 9 and 14: the switch, the PSMC step, and the discontinuity at the switch."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from sea_hri import Measurement, load_robot
from sea_hri.app.run import run_scenario
from sea_hri.control.baselines import (
    HardSwitchConfig,
    HardSwitchController,
    ImpedanceSwitchConfig,
    ImpedanceSwitchController,
    SwitchCommon,
)
from sea_hri.control.trajectory import Circle, Sinusoid
from sea_hri.core.errors import ConfigError
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.scenario import parse_scenario


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def meas(robot, t=0.0, q=(0.5, 1.0), dq=(0.0, 0.0), theta=None, f_e=(0.0, 0.0)) -> Measurement:
    q = np.array(q, dtype=float)
    theta = q.copy() if theta is None else np.array(theta, dtype=float)
    return Measurement(
        t=t, q=q, dq=np.array(dq, float), theta=theta, dtheta=np.zeros(robot.n), f_e=np.array(f_e, float)
    )


def test_mode_follows_the_region(two_link) -> None:
    ctrl = ImpedanceSwitchController(two_link, Circle((0.2, 0.4), 0.2, 0.5), SwitchCommon(R=2.0))
    ctrl.reset(meas(two_link))
    ctrl.step(meas(two_link, f_e=(1.9, 0.0)))
    assert ctrl.signals["w"] == 1.0
    ctrl.step(meas(two_link, f_e=(1.5, 1.5)))  # |f| = 2.12 > R
    assert ctrl.signals["w"] == 0.0
    assert set(ctrl.signals) >= {"w", "x", "x_d", "theta_d", "theta_d_hat", "e_o", "s_q"}
    tau_o_ctrl = HardSwitchController(two_link, Circle((0.2, 0.4), 0.2, 0.5), SwitchCommon(intent="tau_o", R=1.0))
    tau_o_ctrl.reset(meas(two_link))
    K = np.asarray(two_link.sea.K)
    tau_o_ctrl.step(meas(two_link, theta=np.array([0.5, 1.0]) + np.array([0.9, 0.0]) / K))
    assert tau_o_ctrl.signals["w"] == 1.0
    tau_o_ctrl.step(meas(two_link, theta=np.array([0.5, 1.0]) + np.array([1.1, 0.0]) / K))
    assert tau_o_ctrl.signals["w"] == 0.0


def test_impedance_law_and_sea_mapping(two_link) -> None:
    """θ_d = q + K⁻¹(Jᵀ f + g) with f = −K_d Δx − D_d Δx'; τ is the motor law on θ_d."""
    traj = Circle((0.2, 0.4), 0.2, 0.5)
    cfg = ImpedanceSwitchConfig(stiffness_high_N_per_m=100.0, damping_high_Ns_per_m=10.0)
    ctrl = ImpedanceSwitchController(two_link, traj, SwitchCommon(R=2.0), cfg)
    m0 = meas(two_link)
    ctrl.reset(m0)
    m1 = meas(two_link, t=0.001, dq=(0.1, -0.2))
    tau = ctrl.step(m1)

    kin = TaskKinematics(two_link)
    kin.update(m1.q, m1.dq)
    x_d, dx_d, _ = traj.evaluate(m1.t)
    f = -100.0 * (kin.x - x_d) - 10.0 * (kin.J @ m1.dq - dx_d)
    tau_l = kin.J.T @ f + two_link.gravity(m1.q)
    K = np.asarray(two_link.sea.K)
    np.testing.assert_allclose(ctrl.signals["theta_d"], m1.q + tau_l / K, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ctrl.signals["tau_link"], tau_l, rtol=1e-12, atol=1e-12)
    assert np.all(np.isfinite(tau))


def test_psmc_step_solves_the_implicit_equations(two_link) -> None:
    cfg = HardSwitchConfig(
        proxy_stiffness_N_per_m=400.0,
        proxy_integral_N_per_ms=100.0,
        proxy_damping_Ns_per_m=20.0,
        proxy_time_constant_s=0.1,
        proxy_force_limit_N=5.0,
    )
    T = 1e-3
    ctrl = HardSwitchController(two_link, Circle((0.2, 0.4), 0.2, 0.5), SwitchCommon(control_dt_s=T), cfg)
    ctrl.proxy[:] = [0.3, 0.5]
    x, dx = np.array([0.3, 0.5]), np.array([0.0, 0.0])
    for x_d in (np.array([0.3005, 0.5]), np.array([0.5, 0.2])):  # small error: on the surface; large: saturated
        p_prev, a_prev = ctrl.proxy.copy(), ctrl._integral.copy()
        f = ctrl.psmc_force(x, dx, x_d, np.zeros(2))
        p = ctrl.proxy
        coupling = 400.0 * (p - x) + 100.0 * (a_prev + T * (p - x)) + 20.0 * ((p - p_prev) / T - dx)
        np.testing.assert_allclose(f, coupling, rtol=1e-10, atol=1e-10)  # f is the PID coupling force
        sigma = (x_d - p) + 0.1 * (0.0 - (p - p_prev) / T)
        inside = np.abs(f) < 5.0 - 1e-9
        np.testing.assert_allclose(sigma[inside], 0.0, atol=1e-12)  # sliding surface when not saturated
        assert np.all(np.sign(sigma[~inside]) == np.sign(f[~inside]))  # f = F sgn(σ) when saturated
        assert np.all(np.abs(f) <= 5.0 + 1e-12)
    assert (~inside).any()


def test_config_errors_name_keys(two_link) -> None:
    with pytest.raises(ConfigError, match=r"controller\.hard_switch\.proxy_force_limit_N"):
        HardSwitchConfig(proxy_force_limit_N=0.0)
    with pytest.raises(ConfigError, match=r"controller\.impedance_switch\.damping_low_Ns_per_m"):
        ImpedanceSwitchConfig(damping_low_Ns_per_m=-1.0)
    with pytest.raises(ConfigError, match=r"controller\.intent"):
        SwitchCommon(intent="emg")
    with pytest.raises(ConfigError, match="dimension"):
        HardSwitchController(two_link, Sinusoid(0.0, 1.0, 1.0), SwitchCommon())


# -- discontinuity at the switch -----------------------------------------------------------------
# A force ramping 0 -> 3 N over 0.5 s from t = 0.2 s crosses the region R = 2 N (w starts to fall at
# κR = 1.4 N, t = 0.43 s; f = R at t = 0.53 s). A continuous control output τ(t) sampled twice as
# fast changes half as much per step; a jump does not shrink with the period.
SWITCH_DOC = {
    "robot": {"source": "two_link"},
    "initial": {"x0_m": [0.2, 0.6], "ik_seed_q_rad": [0.8, 1.2]},
    "trajectory": {"kind": "circle", "center_m": [0.2, 0.4], "radius_m": 0.2, "omega_rad_s": 0.5},
    "controller": {"kind": "proposed", "intent": {"measure": "force", "R_N": 2.0, "kappa": 0.7}},
    "human": {"kind": "ramp_hold", "t1_s": 0.2, "t2_s": 3.0, "ramp_s": 0.5, "magnitude_N": [3.0, 0.0]},
    "simulation": {"duration_s": 0.8, "control_rate_hz": 1000.0, "plant_dt_s": 5e-4},
}


def _largest_step_near_switch(kind: str, rate_hz: float) -> tuple[float, np.ndarray]:
    doc = copy.deepcopy(SWITCH_DOC)
    doc["controller"]["kind"] = kind
    doc["simulation"]["control_rate_hz"] = rate_hz
    result = run_scenario(parse_scenario(doc, name=kind), write=False)
    log = result.log
    assert log.diverged_at_s is None
    window = (log.t[1:] > 0.35) & (log.t[1:] < 0.8)
    return float(np.abs(np.diff(log.tau, axis=0))[window].max()), log.w


@pytest.mark.parametrize("kind, continuous", [("proposed", True), ("hard_switch", False), ("impedance_switch", False)])
def test_torque_jumps_at_a_hard_switch_not_with_the_proposed_law(kind: str, continuous: bool) -> None:
    step_1k, w = _largest_step_near_switch(kind, 1000.0)
    step_2k, _ = _largest_step_near_switch(kind, 2000.0)
    assert w.min() < 0.01 and w[0] == 1.0  # the switch did happen
    ratio = step_2k / step_1k
    if continuous:
        assert ratio < 0.65, f"{kind}: per-step change {step_1k:.3g} -> {step_2k:.3g} N·m did not halve"
    else:
        assert ratio > 0.85, f"{kind}: per-step change {step_1k:.3g} -> {step_2k:.3g} N·m shrank: no jump?"
        assert step_1k > 5.0  # a jump of several N·m in one sample


def test_motor_level_with_filtered_theta_d_derivative(two_link) -> None:
    """τ = K(θ − q) − K_θ[(θ' − θ_d'ᶠ) + α_θ(θ − θ_d)], θ_d'ᶠ → the slope of a ramping θ_d."""
    common = SwitchCommon(
        R=2.0,
        alpha_theta_per_s=4.0,
        K_theta_Nms_per_rad=20.0,
        gravity_scale=0.0,
        derivative_filter_rad_s=50.0,
        control_dt_s=1e-3,
    )
    zero = ImpedanceSwitchConfig(stiffness_high_N_per_m=0.0, damping_high_Ns_per_m=0.0)
    ctrl = ImpedanceSwitchController(two_link, Circle((0.2, 0.4), 0.2, 0.5), common, zero)  # τ_l = 0: θ_d = q
    slope = np.array([0.5, -0.2])
    ctrl.reset(meas(two_link, q=(0.3, 0.9)))
    for k in range(1, 301):
        q = np.array([0.3, 0.9]) + slope * k * 1e-3
        theta = q + 0.01
        m = Measurement(t=k * 1e-3, q=q, dq=slope, theta=theta, dtheta=np.array([0.1, 0.2]), f_e=np.zeros(2))
        tau = ctrl.step(m)
    np.testing.assert_allclose(ctrl._dtheta_d, slope, rtol=1e-6)  # 300 ms ≫ 1/N = 20 ms
    K = np.asarray(two_link.sea.K)
    expected = K * 0.01 - 20.0 * ((np.array([0.1, 0.2]) - ctrl._dtheta_d) + 4.0 * 0.01)
    np.testing.assert_allclose(tau, expected, rtol=1e-12)
