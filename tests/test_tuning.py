"""Tests of sea_hri.control.tuning: the sampled closed loop, its modes, the gain search.

Measured (``python -m pytest tests/test_tuning.py``):

* the linear prediction ``Φ^k X_0`` against the nonlinear closed loop (the real plant at RK4
  1e-4 s and the real controller) from a 1e-5 rad perturbation, 200 steps, two_link with the
  paper gains: largest state difference / largest response 1.4e-5 (1.4e-4 from 1e-4 rad: the
  nonlinearity); asserted < 3e-5 (a wrong plant map, sign or state mapping gives order 1);
* the paper gains on two_link at the V-A start have the lightly damped ~16.4 Hz mode of the
  issue (damping ratio 0.006); asserted 15-18 Hz, |ζ| < 0.02;
* design_gains on two_link with SEA K = 2000, B = 0.5, D_θ = 2, D_q = 1: (34) ratio 2.0, (62c) 2.01,
  least damping ratio 0.111 (55.5 Hz) over the loops without and with one period of latency, slowest
  time constant 1.34 s, noise figure 6.70 N·m; the paper gains there fail (34);
* with one period of command latency: Φ predicts the real controller on a plant fed ``τ_{k−1}`` to
  6.3e-6 (0.12 with the latency dropped from the model); the paper gains' 16 Hz mode goes from +0.006
  to −0.045; the noise figure matches the rms per-step ``|Δτ|`` of the noisy nonlinear loop to
  0.976-1.024; the V-A arm with the link velocity observer gets gains with ζ 0.101 and noise figure
  0.387 N·m, while the latency-free search's gains there (β T = 1.26) are unstable with the latency.
"""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control import ControllerConfig, Gains, HRIController
from sea_hri.control.gains import check_gains
from sea_hri.control.trajectory import Constant
from sea_hri.control.tuning import (
    BETA_DT_MAX,
    CONDITION_MARGIN,
    DAMPING_RATIO_MIN,
    MOTOR_RATE_DT_MAX,
    NOISE_STEP_MAX_NM,
    SensorNoise,
    _plant_maps,
    closed_loop_matrix,
    closed_loop_modes,
    controller_jacobian,
    design_gains,
    evaluate_gains,
    gains_from_bandwidths,
    link_inertias,
    loop_matrices,
    modes_of,
    noise_step_rms,
    sample_configurations,
    tuned_gains,
)
from sea_hri.core.errors import ConfigError
from sea_hri.core.measurement import Measurement
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.sim import ElasticJointPlant, PlantConfig

Q_FIG6 = np.array([0.777096, 1.057314])
#: design_gains on the stiff two_link (K = 2000) at Q_FIG6: (least damping ratio, slowest time constant [s],
#: noise figure [N·m]).
MEASURED_STIFF = (0.111, 1.34, 6.70)
#: design_gains on the V-A two_link with the link velocity observer: (least damping ratio, noise figure [N·m]).
MEASURED_OBSERVER = (0.101, 0.387)


def _stiff(robot):
    return robot.with_sea(robot.sea.replace(K=2000.0, B=0.5, D_theta=2.0, D_q=1.0))


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def test_linear_prediction_matches_the_nonlinear_closed_loop(two_link):
    robot = two_link
    n, T = robot.n, 1e-3
    gains = Gains()
    Phi = closed_loop_matrix(robot, gains, T, Q_FIG6)
    # the real loop from the same equilibrium, adaptation frozen, q perturbed by 1e-4 rad
    kin = TaskKinematics(robot)
    kin.update(Q_FIG6, np.zeros(n))
    cfg = ControllerConfig(
        gains=gains.replace(L_q=0.0, L_theta=0.0, L_o=0.0), q_rest=tuple(Q_FIG6), saturate=False, D_q_lower_bound=2.5
    )
    ctl = HRIController(robot, Constant(kin.x.copy()), cfg)
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T, dt_s=1e-4))
    m0 = plant.reset(Q_FIG6)
    ctl.reset(m0)
    c0 = np.concatenate([ctl.observer.theta_hat, ctl.observer.eta, ctl.ddtheta._zeta])
    y0 = np.concatenate([plant.q, plant.dq, plant.theta, plant.dtheta])
    dq0 = np.array([1e-5, -1e-5])
    meas = plant.reset(Q_FIG6 + dq0, theta=y0[2 * n : 3 * n])
    X = np.zeros(7 * n)
    X[:n] = dq0
    errors, responses = [], []
    for _ in range(200):
        tau = ctl.step(Measurement(t=0.0, q=meas.q, dq=meas.dq, theta=meas.theta, dtheta=meas.dtheta, f_e=np.zeros(2)))
        meas = plant.step(tau)
        y = np.concatenate([plant.q, plant.dq, plant.theta, plant.dtheta]) - y0
        c = np.concatenate([ctl.observer.theta_hat, ctl.observer.eta, ctl.ddtheta._zeta]) - c0
        X = Phi @ X
        responses.append(np.abs(np.concatenate([y, c])))
        errors.append(np.abs(np.concatenate([y, c]) - X))
    # measured 1.4e-5 (second order in the perturbation: 1.4e-4 at 1e-4 rad)
    assert np.max(errors) / np.max(responses) < 3e-5


def test_paper_gains_show_the_lightly_damped_mode(two_link):
    modes = closed_loop_modes(two_link, Gains(), 1e-3, [Q_FIG6])
    least = modes[0]
    assert 15.0 < least.frequency_hz < 18.0
    assert abs(least.damping_ratio) < 0.02
    assert modes == sorted(modes, key=lambda m: m.damping_ratio)


def test_modes_of_a_known_discrete_pair():
    T = 1e-3
    s = -2.0 + 30.0j  # ζ = 2/√904, |s| = √904 rad/s
    z = np.exp(s * T)
    Phi = np.array([[z.real, -z.imag], [z.imag, z.real]])
    (mode,) = modes_of(Phi, T)
    assert mode.frequency_hz == pytest.approx(abs(s) / (2 * np.pi), rel=1e-9)
    assert mode.damping_ratio == pytest.approx(2.0 / abs(s), rel=1e-9)
    assert mode.time_constant_s == pytest.approx(0.5, rel=1e-9)


def test_bandwidth_gains_meet_the_conditions_with_the_margin(two_link):
    robot = _stiff(two_link)
    qs = sample_configurations(robot, center=Q_FIG6)
    g = gains_from_bandwidths(robot, 40.0, 1300.0, 5.0, link_inertias(robot, qs))
    report = check_gains(g, robot.sea.K, robot.sea.D_q)
    assert report.ok
    assert report["(34)"].ratio == pytest.approx(CONDITION_MARGIN, rel=1e-6)
    assert report["(34)"].ratio >= CONDITION_MARGIN
    assert report["(62b)"].ratio >= CONDITION_MARGIN
    assert CONDITION_MARGIN <= report["(62c)"].ratio < 1.05 * CONDITION_MARGIN  # the smallest K_e that meets it
    with pytest.raises(ConfigError, match=r"\(62\) cannot hold"):
        gains_from_bandwidths(robot, 40.0, 1e-3, 5.0, link_inertias(robot, qs))


def _assert_caps(result, robot):
    """The caps of the search hold on a design: β T ≤ BETA_DT_MAX, (K_θ/B) T ≤ MOTOR_RATE_DT_MAX per joint."""
    T, g = result.period_s, result.gains
    assert g.beta * T <= BETA_DT_MAX * (1 + 1e-12)
    rate = g.vector("K_theta", robot.n) / np.asarray(robot.sea.B)
    assert np.all(rate * T <= MOTOR_RATE_DT_MAX * (1 + 1e-12))


def test_design_gains_for_stiff_seas(two_link):
    robot = _stiff(load_robot("two_link", q0=Q_FIG6))
    assert not check_gains(Gains(), robot.sea.K, robot.sea.D_q).ok  # the paper gains fail (34) here
    result = design_gains(robot, 1e-3)
    assert result.ok
    assert result.report.ok
    assert all(c.ratio >= CONDITION_MARGIN for c in result.report.conditions if c.required)
    assert result.least_damped.damping_ratio >= DAMPING_RATIO_MIN
    assert result.least_damped.damping_ratio > MEASURED_STIFF[0] / 2
    assert all(abs(m.z) < 1.0 for m in result.modes)
    assert result.slowest.time_constant_s < 2 * MEASURED_STIFF[1]
    assert result.latency_cycles == 1
    # K = 2000: (62) with the margin needs beta K_theta >= K sqrt(K_theta / D_q), which carries the q noise
    # above the bound (docs/tuning.md): the bound is reported, not met
    assert result.noise_step_Nm < 2 * MEASURED_STIFF[2]
    assert result.noise_ok == (result.noise_step_Nm <= NOISE_STEP_MAX_NM)
    _assert_caps(result, robot)
    # the modes include those of the loop with one period of latency, recomputed here
    qs = [np.array(q) for q in result.configurations]
    late = closed_loop_modes(robot, result.gains, 1e-3, qs, latency_cycles=1)
    assert late[0].damping_ratio >= result.least_damped.damping_ratio - 1e-9
    assert late[0].damping_ratio >= DAMPING_RATIO_MIN
    assert tuned_gains(robot, 1e-3) is tuned_gains(robot, 1e-3)  # cached


def test_design_for_the_robustness_arm_with_the_observer():
    """The V-A two-link SEAs (K = 50) at the matrix's start with q' from the link velocity observer."""
    from sea_hri.app.robustness import ik_two_link

    robot = load_robot("two_link", q0=ik_two_link(0.19, 0.7))
    result = design_gains(robot, 1e-3, config_changes={"link_velocity": "observer"})
    assert result.ok
    _assert_caps(result, robot)
    assert result.noise_step_Nm <= NOISE_STEP_MAX_NM  # measured MEASURED_OBSERVER[1]
    assert result.noise_step_Nm == pytest.approx(MEASURED_OBSERVER[1], rel=0.5)
    assert result.least_damped.damping_ratio >= DAMPING_RATIO_MIN  # measured MEASURED_OBSERVER[0]
    assert result.noise_ok
    # the gains the latency-free search found there (beta T = 1.26, they saturate every corner of the
    # robustness matrix with the sensor effects): the loop with one period of latency is unstable
    old = Gains(alpha_q=16.0, K_q=(44.5, 18.5), alpha_theta=225.7, K_theta=62.8, beta=1257.0, K_e=0.81)
    qs = [np.array(q) for q in result.configurations]
    figs = evaluate_gains(robot, old, 1e-3, qs, config_changes={"link_velocity": "observer"})
    assert figs.modes_latency[0].damping_ratio < -0.03  # measured -0.060 at 86 Hz
    assert figs.noise_step_Nm == np.inf
    no_latency = evaluate_gains(robot, old, 1e-3, qs, latency_cycles=0, config_changes={"link_velocity": "observer"})
    assert no_latency.modes[0].damping_ratio > 0.0  # stable without it: only the latency loop refuses them


def test_design_gains_refuses_bad_arguments(two_link):
    with pytest.raises(ConfigError, match="control_dt_s"):
        design_gains(two_link, 0.0)
    with pytest.raises(ConfigError, match="margin"):
        design_gains(two_link, 1e-3, margin=1.0)
    for tol in (-0.1, 0.5, float("nan")):
        with pytest.raises(ConfigError, match="stiffness_tolerance"):
            design_gains(two_link, 1e-3, stiffness_tolerance=tol)


def test_a_stiffness_tolerance_keeps_the_bounds_on_the_real_stiffness():
    """Designed from a stiffness 20 % high, with ``stiffness_tolerance = 0.2``, the gains meet the damping and
    noise bounds on the plant of the real stiffness; designed without it they miss the noise bound there. The
    robustness matrix's ``D_q = 0.5`` arm, q' from the link velocity observer; measured: with the tolerance
    damping ratio 0.103, noise 0.498 N·m per step on the real plant, without it 0.561 and 0.608."""
    from sea_hri.app.robustness import ik_two_link

    true_robot = load_robot("two_link", q0=ik_two_link(0.19, 0.7))
    true_robot = true_robot.with_sea(true_robot.sea.replace(D_q=np.full(2, 0.5)))
    high = true_robot.with_sea(true_robot.sea.replace(K=1.2 * np.asarray(true_robot.sea.K)))
    changes = {"link_velocity": "observer"}
    qs = sample_configurations(high, center=true_robot.q0)
    robust = design_gains(high, 1e-3, configurations=qs, config_changes=changes, stiffness_tolerance=0.2)
    plain = design_gains(high, 1e-3, configurations=qs, config_changes=changes)
    assert robust.stiffness_tolerance == 0.2 and robust.ok and robust.noise_ok
    on_true = evaluate_gains(true_robot, robust.gains, 1e-3, qs, config_changes=changes)
    assert on_true.modes[0].damping_ratio >= DAMPING_RATIO_MIN
    assert on_true.noise_step_Nm <= NOISE_STEP_MAX_NM
    # the result's figures are the worst over the three plants, so they bound those of the real one
    assert robust.noise_step_Nm >= on_true.noise_step_Nm - 1e-12
    assert robust.least_damped.damping_ratio <= on_true.modes[0].damping_ratio + 1e-12
    # the conditions hold for the stiffest plant of the range, K^/(1 − 0.2)
    assert check_gains(robust.gains, np.asarray(high.sea.K) / 0.8, 0.5).ok
    assert robust.report.ok
    # without the tolerance the design is good for the stiffness it was given only
    assert plain.noise_ok
    assert evaluate_gains(true_robot, plain.gains, 1e-3, qs, config_changes=changes).noise_step_Nm > NOISE_STEP_MAX_NM


# -- the scenario keys: [controller] gains = "auto" and the default / refused plant step ------------
STIFF_SEA = {
    "defaults": {
        "stiffness_Nm_per_rad": 2000.0,
        "rotor_inertia_kgm2": 0.5,
        "rotor_damping_Nms_per_rad": 2.0,
        "link_damping_Nms_per_rad": 1.0,
    }
}


def _scenario(**changes):
    from sea_hri.scenario import parse_scenario

    doc = {
        "robot": {"source": "two_link", "sea": STIFF_SEA},
        "initial": {"q0_rad": list(Q_FIG6)},
        "trajectory": {"kind": "circle", "center_m": [0.2, 0.4], "radius_m": 0.2, "omega_rad_s": 0.5},
        "controller": {"gains": "auto", "intent": {"R_N": 3.0, "kappa": 0.5}},
        "simulation": {"duration_s": 1.0},
    }
    for key, value in changes.items():
        if "." in key:
            section, name = key.split(".")
            doc[section][name] = value
        else:
            doc[key] = value
    return parse_scenario(doc)


def test_auto_gains_in_a_scenario_are_the_tuners():
    from sea_hri.scenario import build

    setup = build(_scenario())
    expected = tuned_gains(setup.robot, 1e-3, base=Gains(R=3.0, kappa=0.5), center=Q_FIG6).gains
    assert setup.gains == expected
    # designed around the initial configuration, not the description's q0 = 0 (a singular pose)
    assert setup.gains != tuned_gains(setup.robot, 1e-3, base=Gains(R=3.0, kappa=0.5)).gains
    assert setup.gains.R == 3.0 and setup.gains.kappa == 0.5
    assert setup.controller.gain_report.ok  # the controller accepted them without allow_unstable_gains
    with pytest.raises(ConfigError, match="controller.gains"):
        _scenario(**{"controller.gains": "automatic"})


def test_auto_gains_take_the_stiffness_tolerance_and_the_link_velocity_of_the_scenario():
    from sea_hri.scenario import build

    base = Gains(R=3.0, kappa=0.5)
    setup = build(_scenario(**{"controller.gains_stiffness_tolerance": 0.2}))
    assert setup.gains == tuned_gains(setup.robot, 1e-3, base=base, center=Q_FIG6, stiffness_tolerance=0.2).gains
    assert setup.gains != tuned_gains(setup.robot, 1e-3, base=base, center=Q_FIG6).gains
    observer = build(_scenario(**{"controller.config": {"link_velocity": "observer"}}))
    expected = tuned_gains(observer.robot, 1e-3, base=base, center=Q_FIG6, link_velocity="observer").gains
    assert observer.gains == expected
    for value in (-0.1, 0.5):
        with pytest.raises(ConfigError, match="controller.gains_stiffness_tolerance"):
            _scenario(**{"controller.gains_stiffness_tolerance": value})
    with pytest.raises(ConfigError, match='only read with controller.gains = "auto"'):
        _scenario(**{"controller.gains": {}, "controller.gains_stiffness_tolerance": 0.2})


def test_scenario_plant_step_default_and_refusal():
    from sea_hri.scenario import build, build_plant, build_robot

    setup = build(_scenario())
    assert setup.plant.config.dt_s == 1e-3  # two_link with K = 2000: the limit is above 2 ms
    q0 = [0.0, -0.3, 0.0, 0.6, 0.0, 0.9, 0.0]
    circle = {"kind": "circle", "center_m": [0.3, 0.0, 0.4], "radius_m": 0.02, "omega_rad_s": 0.5}
    sc = _scenario(
        **{"robot.source": "xarm7", "initial.q0_rad": q0, "simulation.plant_dt_s": 1e-3, "trajectory": circle}
    )
    with pytest.raises(ConfigError, match=r"simulation.plant_dt_s: .*unstable.*joint7.*use dt_s = 0.000333333") as info:
        build_plant(sc, build_robot(sc))
    assert info.value.key == "simulation.plant_dt_s"


# -- the loop with command latency, the link velocity observer, and the noise figure -------------------------
def _delayed_loop(robot, gains, q_star, T, steps, dq0=None, noise=None, link_velocity="measured", seed=0):
    """The real controller (told L = 1) and the real plant fed the torque of the previous period.

    Returns the (y, c) deviations per step and the torques; ``noise``: (σ_q, σ_θ, σ_τo) added to the readings.
    """
    n = robot.n
    kin = TaskKinematics(robot)
    kin.update(q_star, np.zeros(n))
    cfg = ControllerConfig(
        gains=gains.replace(L_q=0.0, L_theta=0.0, L_o=0.0),
        q_rest=tuple(q_star),
        saturate=False,
        D_q_lower_bound=tuple(float(d) for d in robot.sea.D_q),
        command_latency_cycles=1,
        link_velocity=link_velocity,
        allow_unstable_gains=True,
    )
    ctl = HRIController(robot, Constant(kin.x.copy()), cfg)
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T, dt_s=1e-4))
    m0 = plant.reset(q_star)
    K = np.asarray(robot.sea.K)

    def reading(m, rng):
        q, th, tau_o = m.q.copy(), m.theta.copy(), K * (m.theta - m.q)
        if rng is not None:
            q += rng.normal(0.0, noise[0], n)
            th += rng.normal(0.0, noise[1], n)
            tau_o += rng.normal(0.0, noise[2], n)
        return Measurement(t=0.0, q=q, dq=m.dq, theta=th, dtheta=m.dtheta, f_e=np.zeros(robot.m), tau_o=tau_o)

    ctl.reset(reading(m0, None))
    c0 = np.concatenate([ctl.observer.theta_hat, ctl.observer.eta, ctl.ddtheta._zeta])
    y0 = np.concatenate([plant.q, plant.dq, plant.theta, plant.dtheta])
    pending = ctl._in_flight[0].copy()  # what the drive applies first: the static torque
    meas = plant.reset(q_star + (np.zeros(n) if dq0 is None else dq0), theta=y0[2 * n : 3 * n])
    rng = None if noise is None else np.random.default_rng(seed)
    states, taus = [], []
    for _ in range(steps):
        tau = np.array(ctl.step(reading(meas, rng)))
        meas = plant.step(pending)
        pending = tau
        y = np.concatenate([plant.q, plant.dq, plant.theta, plant.dtheta]) - y0
        c = np.concatenate([ctl.observer.theta_hat, ctl.observer.eta, ctl.ddtheta._zeta]) - c0
        states.append(np.concatenate([y, c]))
        taus.append(tau)
    return np.array(states), np.array(taus)


def test_latency_model_matches_the_delayed_nonlinear_loop(two_link):
    """Φ with one period of latency predicts the real controller on a plant fed τ_{k−1}; Φ without does not."""
    robot, T = two_link, 1e-3
    n = robot.n
    gains = Gains(K_q=8.0)  # the paper gains with K_q = 8: stable with the latency (the V-A K_q = 20 is not)
    dq0 = np.array([1e-5, -1e-5])
    states, _ = _delayed_loop(robot, gains, Q_FIG6, T, 200, dq0)
    errors = {}
    for L in (0, 1):
        Phi = closed_loop_matrix(robot, gains, T, Q_FIG6, latency_cycles=L)
        X = np.zeros(Phi.shape[0])
        X[:n] = dq0
        pred = []
        for _ in range(200):
            X = Phi @ X
            pred.append(X[: 7 * n])
        errors[L] = np.max(np.abs(np.array(pred) - states)) / np.max(np.abs(states))
    # measured: 6.3e-6 with the latency in the model, 0.12 without (modes 15.0 Hz, ζ 0.158 / 0.212)
    assert errors[1] < 3e-5
    assert errors[0] > 0.05


def test_paper_gains_are_unstable_with_one_period_of_latency(two_link):
    """The V-A gains' 16 Hz mode: on the edge without latency, unstable with one period of it."""
    qs = [Q_FIG6]
    figs = evaluate_gains(two_link, Gains(), 1e-3, qs, latency_cycles=1)
    no_latency = closed_loop_modes(two_link, Gains(), 1e-3, qs)[0]
    assert no_latency.damping_ratio > 0.0  # measured +0.006
    assert figs.modes_latency[0].damping_ratio < -0.02  # measured -0.045 at 16.3 Hz
    assert 15.0 < figs.modes_latency[0].frequency_hz < 18.0
    assert figs.noise_step_Nm == np.inf  # an unstable loop has no stationary noise figure
    assert figs.modes[0].damping_ratio == min(no_latency.damping_ratio, figs.modes_latency[0].damping_ratio)


def test_noise_figure_matches_the_noisy_nonlinear_loop(two_link):
    """noise_step_rms against the real controller and plant with Gaussian reading noise (latency 1)."""
    robot, T = two_link, 1e-3
    qs = sample_configurations(robot, center=Q_FIG6)
    gains = gains_from_bandwidths(robot, 40.0, 125.0, 5.0, link_inertias(robot, qs))
    sigma = (5e-5, 1e-5, 5e-3)
    noise = SensorNoise(q_rad=sigma[0], theta_rad=sigma[1], tau_o_Nm=sigma[2])
    figs = evaluate_gains(robot, gains, T, [Q_FIG6], latency_cycles=1, noise=noise)
    Ad, Bd = _plant_maps(robot, Q_FIG6, T)
    Phi, Gam, C, D = loop_matrices(controller_jacobian(robot, gains, T, Q_FIG6), Ad, Bd, 1)
    predicted = noise_step_rms(Phi, Gam, C, D, noise.stds(robot.n))
    assert figs.noise_step_Nm == pytest.approx(np.max(predicted))
    _, taus = _delayed_loop(robot, gains, Q_FIG6, T, 4000, noise=sigma, seed=3)
    measured = np.sqrt(np.mean(np.diff(taus[500:], axis=0) ** 2, axis=0))
    # measured/predicted 0.976-1.024 per joint (3500 steps, seeds 3 and 4); predicted 0.021, 0.069 N·m
    assert measured == pytest.approx(predicted, rel=0.1)
    # the τ_o noise alone gives 0.35 and 0.11 of the figure: the q and θ noise are counted
    only_tau = noise_step_rms(Phi, Gam, C, D, SensorNoise(q_rad=0.0, theta_rad=0.0).stds(robot.n))
    assert np.all(only_tau < 0.5 * predicted)
