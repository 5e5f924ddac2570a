"""HRIController: construction, gain check, measurement contract, saturation, reset, isolation,
and the human-in-charge closed loop against the damped system (19)."""

import ast
import pathlib

import numpy as np
import pinocchio as pin
import pytest

import sea_hri.control as control
from sea_hri import Measurement, load_robot
from sea_hri.control import FIG7_SETTINGS, ControllerConfig, Gains, HRIController
from sea_hri.core.errors import ConfigError, GainConditionError, MeasurementError
from sea_hri.interaction.human import RampHoldForce
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.model.regressor import true_parameters
from sea_hri.sim.simulation import simulate
from sea_hri.control.trajectory import Constant, paper_circle

Q0 = np.array([0.776, 1.057])


@pytest.fixture(scope="module")
def robot():
    return load_robot("two_link")


def meas(robot, t=0.0, q=Q0, dq=None, f=None, tau_o=None, theta=None):
    dq = np.zeros(2) if dq is None else dq
    theta = robot.static_equilibrium_theta(q) if theta is None else theta
    return Measurement(t=t, q=q, dq=dq, theta=theta, dtheta=np.zeros(2), f_e=np.zeros(2) if f is None else f,
                       tau_o=tau_o)


def test_control_package_never_imports_the_simulator():
    root = pathlib.Path(control.__file__).parent
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")]
            for name in names:
                assert "plant" not in name and "simulation" not in name, f"{path.name} imports {name}"


def test_satisfies_the_controller_protocol(robot):
    assert isinstance(HRIController(robot, paper_circle()), control.Controller)


def test_gain_conditions_gate_construction(robot):
    with pytest.raises(GainConditionError, match=r"\(62b\)"):
        HRIController(robot, paper_circle(), ControllerConfig(gains=FIG7_SETTINGS["very_small"]))
    ctl = HRIController(robot, paper_circle(), ControllerConfig(gains=FIG7_SETTINGS["very_small"],
                                                                allow_unstable_gains=True))
    assert not ctl.gain_report.ok
    # the default (paper gains, D_q >= 2.5) passes; a lower friction bound does not
    assert HRIController(robot, paper_circle()).gain_report.ok
    with pytest.raises(GainConditionError):
        HRIController(robot, paper_circle(), ControllerConfig(D_q_lower_bound=0.5))


@pytest.mark.parametrize("kwargs, key", [(dict(intent="emg"), "intent"), (dict(control_dt_s=0.0), "control_dt_s"),
                                         (dict(theta_d_ddot="exact"), "theta_d_ddot"),
                                         (dict(w_filter="third"), "w_filter"),
                                         (dict(D_q_lower_bound=-1.0), "D_q_lower_bound"),
                                         (dict(saturate=1), "saturate")])
def test_config_errors_name_the_key(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        ControllerConfig(**kwargs)


def test_measurement_contract(robot):
    ctl = HRIController(robot, paper_circle(), psi_q0=true_parameters(robot))
    with pytest.raises(MeasurementError, match="reset"):
        ctl.step(meas(robot))
    ctl.reset(meas(robot))
    with pytest.raises(MeasurementError, match="f_e"):
        ctl.step(Measurement(t=0.001, q=Q0, dq=np.zeros(2), theta=Q0, dtheta=np.zeros(2)))
    with pytest.raises(MeasurementError, match="q"):
        ctl.step(meas(robot, q=np.array([np.nan, 0.0])))
    with pytest.raises(ConfigError, match="trajectory"):
        HRIController(robot, Constant([0.1, 0.2, 0.3]))
    tau = ctl.step(meas(robot, t=0.001))
    assert tau.shape == (2,) and np.all(np.isfinite(tau))
    sig = ctl.signals
    for key in ("w", "x", "x_d", "x_ref", "theta_d", "theta_d_hat", "e_o", "s_q", "w_raw", "w_ref", "psi_q"):
        assert key in sig
    assert sig["x"].shape == (2,) and sig["theta_d"].shape == (2,)


def test_reset_reproduces_the_same_torques(robot):
    ctl = HRIController(robot, paper_circle(), psi_q0=0.5 * true_parameters(robot))
    ms = [meas(robot, t=0.001 * k, dq=np.array([0.01 * k, -0.02 * k])) for k in range(30)]
    runs = []
    for _ in range(2):
        ctl.reset(ms[0])
        runs.append(np.array([ctl.step(m).copy() for m in ms]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_torque_limit_is_honoured_and_freezes_adaptation(robot):
    limited = robot.with_sea(robot.sea.replace(tau_max=np.full(2, 1.0)))
    ctl = HRIController(limited, paper_circle(), ControllerConfig(gains=Gains(L_q=1.0)),
                        psi_q0=true_parameters(robot))
    ctl.reset(meas(robot))
    psi0 = ctl.psi_q
    tau = ctl.step(meas(robot, t=0.001, dq=np.array([1.0, -1.0])))
    assert np.all(np.abs(tau) <= 1.0) and ctl.saturated
    np.testing.assert_array_equal(ctl.psi_q, psi0)


def test_tau_o_intent_uses_the_spring_torque(robot):
    """Intent 'tau_o' (65): w from ‖K(θ − q)‖; a large deflection means human-in-charge."""
    cfg = ControllerConfig(intent="tau_o", gains=Gains(R=30.0))
    ctl = HRIController(robot, paper_circle(), cfg, psi_q0=true_parameters(robot))
    ctl.reset(Measurement(t=0.0, q=Q0, dq=np.zeros(2), theta=robot.static_equilibrium_theta(Q0),
                          dtheta=np.zeros(2)))
    assert ctl.w_raw == 1.0  # gravity torque alone is inside the region
    m = Measurement(t=0.001, q=Q0, dq=np.zeros(2), theta=Q0 + 1.0, dtheta=np.zeros(2))
    ctl.step(m)
    assert ctl.w_raw == 0.0  # 50 N·m per joint: outside


def test_human_in_charge_is_the_damped_system_19(robot):
    """R → 0, exact model: a constant push moves the SEA arm like M q'' + (C + D_q) q' = Jᵀ f_e."""
    f = np.array([3.0, -2.0])
    plant = ElasticJointPlant(robot, PlantConfig())
    m0 = plant.reset(Q0)
    cfg = ControllerConfig(gains=Gains(R=0.0), safe_reengagement=False)
    ctl = HRIController(robot, paper_circle(), cfg, psi_q0=true_parameters(robot),
                        psi_theta0=robot.sea.D_theta)
    log = simulate(plant, ctl, RampHoldForce(0.0, 10.0, 1e-3, f), 1.5, measurement=m0)
    assert np.all(log.w == 0.0)
    # the ideal damped system, RK4 at 0.1 ms
    model, data = robot.model, robot.model.createData()
    kin = TaskKinematics(robot)
    D = robot.sea.D_q

    def acc(q, dq, t):
        kin.update(q, dq)
        ramp = min(1.0, t / 1e-3)
        tau = kin.J.T @ (ramp * f) - D * dq + pin.computeGeneralizedGravity(model, data, q)
        return pin.aba(model, data, q, dq, tau)

    q, dq, h = Q0.copy(), np.zeros(2), 1e-4
    qs = []
    for k in range(15000):
        t = k * h
        if k % 10 == 0:
            qs.append(q.copy())
        k1q, k1v = dq, acc(q, dq, t)
        k2q, k2v = dq + 0.5 * h * k1v, acc(q + 0.5 * h * k1q, dq + 0.5 * h * k1v, t + 0.5 * h)
        k3q, k3v = dq + 0.5 * h * k2v, acc(q + 0.5 * h * k2q, dq + 0.5 * h * k2v, t + 0.5 * h)
        k4q, k4v = dq + h * k3v, acc(q + h * k3q, dq + h * k3v, t + h)
        q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
        dq = dq + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    qs = np.array(qs)
    travel = np.abs(qs[-1] - Q0).max()
    assert travel > 0.3  # the push really moves the arm
    assert np.abs(log.q - qs).max() < 0.05 * travel


def test_latency_compensation_feeds_the_observer_the_acting_torque(robot):
    """With ``command_latency_cycles = L`` the observer (49) integrates ``τ_{k−L}`` (what acts over the coming
    period), starting from the spring torque the drive holds at reset."""
    for L in (0, 1, 2):
        ctl = HRIController(robot, paper_circle(), ControllerConfig(command_latency_cycles=L))
        seen = []
        advance = ctl.observer.advance
        ctl.observer.advance = lambda tau, tau_o, dtheta, adapt=True: (seen.append(tau.copy()),
                                                                         advance(tau, tau_o, dtheta, adapt))
        m0 = meas(robot)
        ctl.reset(m0)
        sent = [ctl.step(meas(robot, t=0.001 * k, dq=np.array([0.01 * k, 0.0]))).copy() for k in range(1, 6)]
        tau_o0 = robot.sea.K * (m0.theta - m0.q)
        expected = [tau_o0] * L + sent[: len(sent) - L]
        np.testing.assert_allclose(np.array(seen), np.array(expected), rtol=1e-12)


def test_printed_preset_is_the_printed_law(robot):
    cfg = ControllerConfig.printed()
    assert (cfg.w_filter, cfg.safe_reengagement, cfg.theta_d_ddot, cfg.e_p_sign) == ("none", False, "none", "printed")
    assert not (cfg.robust_adaptation or cfg.projection or cfg.friction_columns or cfg.freeze_when_saturated)
    assert cfg.gains.gamma_p == 0.0 and cfg.adaptation_metric == "uniform"
    assert cfg.pinv_damping == 0.0 and cfg.pinv_singular_threshold == 0.0 and cfg.null_space_gain_per_s == 0.0
    ctl = HRIController(robot, paper_circle(), ControllerConfig.printed(gains=Gains(L_q=1.0)),
                        psi_q0=true_parameters(robot))
    rl = ctl.regressors.p_inertial
    assert not ctl.psi_q0[rl : rl + 2].any() and not ctl.L_q[rl : rl + 2].any()  # no friction columns
    np.testing.assert_allclose(ctl.L_q[:rl], 1.0)  # L_q in each parameter's own units


def test_relative_metric_scales_L_q_by_the_parameter_classes(robot):
    ctl = HRIController(robot, paper_circle(), ControllerConfig(gains=Gains(L_q=1.0)), psi_q0=true_parameters(robot))
    # body 1 of two_link: m = 2 kg, |mc| = 0.42 kg·m, I_max = 0.5882 kg·m² -> ℓ = √(0.5882/2) = 0.5423 m
    m, ell = 2.0, np.sqrt(0.5882 / 2.0)
    np.testing.assert_allclose(ctl.L_q[:10], [m**2] + [(m * ell) ** 2] * 3 + [(m * ell * ell) ** 2] * 6, rtol=1e-3)
    np.testing.assert_allclose(ctl.L_q[20:22], 2.5**2)  # friction: max(D^_q, D_q lower bound)
