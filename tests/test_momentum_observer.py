"""Momentum observer of the external torque: bandwidth, no false torque along a motion, each term needed.

The links are integrated alone (RK4 at 0.1 ms, Pinocchio's ABA): ``M q'' + C q' + D_q q' + g =
τ_o + τ_ext`` with a smooth state-feedback ``τ_o`` (gravity compensation plus a PD to a fast
sinusoid), sampled at 1 kHz like the controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from sea_hri.control.momentum_observer import MomentumObserver
from sea_hri.core.errors import ConfigError
from sea_hri.model.regressor import Regressors, true_parameters

DT = 1e-3
SUB = 10


def _tau_o(robot, data, q, dq, t):
    q_d = np.array([0.4, 0.6])[: robot.n] + 0.8 * np.sin(2.0 * np.pi * 1.0 * t + np.arange(robot.n))
    g = pin.computeGeneralizedGravity(robot.model, data, q)
    return g + 60.0 * (q_d - q) - 4.0 * dq


def _run(robot, tau_ext, duration_s, moving=True):
    """Samples ``(q, dq, τ_o)`` at 1 kHz of the links driven by ``τ_o`` and a constant ``τ_ext``."""
    model, data = robot.model, robot.model.createData()
    D = np.asarray(robot.sea.D_q, dtype=float)
    q = np.array([0.4, 0.6])[: robot.n].copy()
    dq = np.zeros(robot.n)

    def tau(q, dq, t):
        if moving:
            return _tau_o(robot, data, q, dq, t)
        return pin.computeGeneralizedGravity(model, data, q).copy()

    def f(q, dq, t):
        return dq, pin.aba(model, data, q, dq, tau(q, dq, t) + tau_ext - D * dq).copy()

    out = []
    h = DT / SUB
    for k in range(int(round(duration_s / DT)) + 1):
        t = k * DT
        out.append((q.copy(), dq.copy(), tau(q, dq, t).copy()))
        for i in range(SUB):
            s = t + i * h
            k1 = f(q, dq, s)
            k2 = f(q + 0.5 * h * k1[0], dq + 0.5 * h * k1[1], s + 0.5 * h)
            k3 = f(q + 0.5 * h * k2[0], dq + 0.5 * h * k2[1], s + 0.5 * h)
            k4 = f(q + h * k3[0], dq + h * k3[1], s + h)
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dq = dq + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return out


def _observe(robot, samples, bandwidth, flip=None):
    """Run the observer on the samples; ``flip``: ``"coriolis"`` (the ``−Cᵀq'`` part of ``Y_n``
    with the wrong sign) or ``"momentum"`` (``−Y_p``)."""
    reg = Regressors(robot)
    psi = true_parameters(robot)
    obs = MomentumObserver(robot.n, bandwidth, DT)
    n = robot.n
    f0 = reg.p_inertial
    est = []
    for k, (q, dq, tau_o) in enumerate(samples):
        Yp, Yn = reg.momentum_and_rest(q, dq)
        Yp, Yn = Yp.copy(), Yn.copy()
        if flip == "coriolis":
            # Y_n = −(Cᵀq' part) + D_q q' + g: rebuild it with +Cᵀq'
            rest = reg.gravity(q).copy()
            rest[np.arange(n), f0 + np.arange(n)] = dq
            Yn = 2.0 * rest - Yn
        elif flip == "momentum":
            Yp = -Yp
        if k == 0:
            obs.reset(Yp, Yn, psi, tau_o)
        else:
            obs.update(Yp, Yn, psi, tau_o)
        est.append(obs.tau_ext.copy())
    return np.array(est)



def test_constant_external_torque_with_the_stated_bandwidth(two_link):
    """A constant τ_ext applied at t = 0 on a moving arm: reached as 1 − exp(−K_O t)."""
    tau_ext = np.array([1.5, -0.8])
    K_O = 40.0
    est = _observe(two_link, _run(two_link, tau_ext, 0.3), K_O)
    t = np.arange(len(est)) * DT
    # final value
    np.testing.assert_allclose(est[-1], tau_ext, atol=1e-4)  # measured 4e-5 N·m
    # time constant: first time 63.2 % of the step is reached, per joint
    for j in range(2):
        frac = est[:, j] / tau_ext[j]
        tau_meas = t[np.argmax(frac >= 1.0 - np.exp(-1.0))]
        assert 0.5 / K_O < tau_meas < 2.0 / K_O
        assert abs(tau_meas - 1.0 / K_O) < 1.5e-3  # measured 25 ms for 1/K_O = 25 ms
    # whole response against the first-order law
    expected = np.outer(1.0 - np.exp(-K_O * t), tau_ext)
    assert np.abs(est - expected).max() < 1.2e-3  # measured 5.8e-4 N·m


def test_no_false_torque_along_a_fast_motion(two_link):
    """Nobody touching, arm moving fast under gravity: the estimate stays ~0 while τ_o is large."""
    samples = _run(two_link, np.zeros(2), 2.0)
    est = _observe(two_link, samples, 50.0)
    tau_o = np.array([s[2] for s in samples])
    dq = np.array([s[1] for s in samples])
    assert np.abs(dq).max() > 4.0  # a fast motion: measured 8.3 rad/s
    assert np.abs(tau_o).max() > 50.0  # measured 101  # the raw τ_o the torque intent used to take [N·m]
    assert np.abs(est).max() < 1.5e-3  # measured 6.6e-4 N·m


@pytest.mark.parametrize("flip", ["coriolis", "momentum"])
def test_each_term_is_needed(two_link, flip):
    """The same run with the Coriolis term's sign or the momentum's sign flipped: a large false torque."""
    samples = _run(two_link, np.zeros(2), 2.0)
    est = _observe(two_link, samples, 50.0, flip=flip)
    assert np.abs(est).max() > {"coriolis": 9.0, "momentum": 90.0}[flip]  # measured 18 and 180 N·m


def test_at_rest_holding_gravity_is_zero(two_link):
    """Static arm, τ_o = g(q): r stays 0 (the raw τ_o is the gravity torque)."""
    est = _observe(two_link, _run(two_link, np.zeros(2), 0.2, moving=False), 50.0)
    assert np.abs(est).max() < 1e-12  # measured 3e-15 N·m


def test_bad_arguments():
    with pytest.raises(ConfigError, match="bandwidth"):
        MomentumObserver(2, 0.0, DT)
    with pytest.raises(ConfigError, match="dt"):
        MomentumObserver(2, 10.0, -1.0)
    with pytest.raises(ConfigError, match="reset"):
        MomentumObserver(1, 10.0, DT).update(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros(1), np.zeros(1))


# -- in the controller (intent "tau_ext") ------------------------------------------------------


@pytest.mark.parametrize(
    "extra, bound",
    [
        ({}, 0.036),  # Y_p, Y_n shared with the filtered regressor: measured 0.018 N·m
        ({"composite_adaptation": False}, 0.01),  # computed by the hook itself: measured 0.005 N·m
        ({"composite_every": 2}, 0.036),  # filtered regressor not every step: measured 0.018 N·m
    ],
)
def test_controller_estimate_follows_the_push(two_link, extra, bound):
    """Two-link circle, a constant 2.2 N push from t = 0.5 s: τ^_ext follows Jᵀ f_e (0.2 s after
    the push) and stays ~0 before it, on each code path of the hook."""
    from sea_hri.control import ControllerConfig, HRIController
    from sea_hri.control.gains import Gains
    from sea_hri.control.trajectory import paper_circle
    from sea_hri.interaction.human import RampHoldForce
    from sea_hri.model.kinematics import TaskKinematics
    from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
    from sea_hri.sim.simulation import simulate

    plant = ElasticJointPlant(two_link, PlantConfig())
    m0 = plant.reset(np.array([0.777096, 1.057314]))
    cfg = ControllerConfig(gains=Gains(R=0.5), intent="tau_ext", **extra)
    ctl = HRIController(two_link, paper_circle(), cfg, psi_q0=true_parameters(two_link))
    rec = []
    push = RampHoldForce(t1=0.5, t2=10.0, ramp_s=0.004, magnitude=(2.0, -1.0))
    log = simulate(plant, ctl, push, 1.5, measurement=m0, callback=lambda k, m, tau, s: rec.append(s["tau_ext_hat"]))
    est, t = np.array(rec), log.t
    kin = TaskKinematics(two_link)
    err = []
    for k in np.flatnonzero(t > 0.7):
        kin.update(log.q[k], log.dq[k])
        err.append(est[k] - kin.J.T @ log.f_e[k])
    assert np.abs(est[t < 0.5]).max() < 1e-4  # measured 4e-5 N·m
    assert np.abs(err).max() < bound
    assert np.linalg.norm(kin.J.T @ log.f_e[-1]) > 1.5  # the torque followed [N·m]
    assert log.w[t > 0.6].max() < 0.01  # > R = 0.5 N·m: human in charge


@pytest.mark.slow
def test_panda_without_force_sensor():
    """scenarios/panda_no_sensor.toml: nobody touching, w = 1 along the circle; a 10 N push at the
    hand takes w below 0.01 within 100 ms; back within 1 cm of the path after the release. The raw
    τ_o of the same arm holds ~36 N·m of gravity: as the intent it gives w = 0 from the start."""
    from sea_hri.scenario import build, load_scenario
    from sea_hri.sim.simulation import simulate

    sc = load_scenario("panda_no_sensor")
    setup = build(sc)
    log = simulate(
        setup.plant, setup.controller, setup.human, sc.simulation.duration_s, measurement=setup.plant.reset(setup.q0)
    )
    t, w = log.t, log.w
    t1, t2 = 4.0, 6.0  # the push (sc.human)
    assert (sc.human.pushes[0].t1_s, sc.human.pushes[0].t2_s) == (t1, t2)
    assert w[t < t1].min() == 1.0  # measured 1.0 (max |τ^_ext| 2.4e-4 N·m)
    t_yield = t[np.argmax((t >= t1) & (w < 0.01))] - t1
    assert 0.0 < t_yield < 0.1  # measured 58 ms (20 ms ramp, 20 ms observer, the w shaping)
    e = np.linalg.norm(log.x - log.x_d, axis=1)
    assert np.sqrt(np.mean(e[(t > 1.0) & (t < t1)] ** 2)) < 0.0035  # measured 1.7 mm rms
    assert e[(t > t1 + 0.5) & (t < t2)].min() > 0.1  # the hand had taken it far off the path [m]
    last_off = t[np.flatnonzero(e >= 0.01)[-1]]
    assert t2 < last_off < t2 + 5.8  # measured 5.06 s after the release (pushed 0.64 m away)
    assert e[-1] < 0.005  # measured 1.6 mm
    # the raw τ_o as the intent, same radius: w falls with nobody touching
    raw = build(dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, intent="tau_o")))
    log_raw = simulate(raw.plant, raw.controller, raw.human, 0.5, measurement=raw.plant.reset(raw.q0))
    assert log_raw.w.min() < 0.01


def test_controller_config_names_the_bandwidth():
    from sea_hri.control import ControllerConfig

    with pytest.raises(ConfigError, match="momentum_observer_bandwidth_rad_s"):
        ControllerConfig(intent="tau_ext", momentum_observer_bandwidth_rad_s=0.0)
    with pytest.raises(ConfigError, match=r"intent = 'tau_x'; known: \('force', 'tau_o', 'tau_ext'\)"):
        ControllerConfig(intent="tau_x")
