"""Tests of sea_hri.sim.plant: the elastic-joint plant of eqs (3)-(4).

Measured tolerances (RK4, dt_s = 1e-4 s unless said; ``python -m pytest tests/test_plant.py``):

* energy with D_q = D_θ = 0 and zero input, 10 s, largest |E(t) − E(0)| / E(0):
  two_link 1.7e-11, ur5 1.9e-11, panda 1.7e-9, i.e. conserved to 10, 10 and 8 digits;
  asserted below 1e-9, 1e-9 and 1e-7.
* static equilibrium θ − q = K⁻¹ g(q) held by τ = g(q) for 1 s: largest |q(t) − q(0)|
  two_link 0, ur5 6.4e-12, panda 2.5e-12 rad (asserted < 1e-10 rad).
* work-energy balance with damping, τ and f_e (0.5 s, dt 2e-4 s): residual / (|work| + dissipated)
  two_link 7.1e-9, panda 6.2e-8 (asserted < 1e-6; the trapezoid rule on the dissipation is O(h²)).
* RK4 / Heun / symplectic Euler error ratio per halving of dt_s: 16.0 / 4.0 / 2.0.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from sea_hri import ConfigError, MeasurementError, TaskKinematics, load_robot
from sea_hri.sim.integrators import compile_step, substep
from sea_hri.core.protocols import Plant
from sea_hri.sim import ElasticJointPlant, NoiseConfig, PlantConfig


@pytest.fixture(scope="module")
def robots():
    return {name: load_robot(name) for name in ("two_link", "ur5", "panda", "one_joint")}


def _undamped(robot):
    return robot.with_sea(robot.sea.replace(D_q=0.0, D_theta=0.0))


def _excitation(robot, q0, k, dt):
    """Deterministic inputs: sinusoidal torques around the gravity-holding torque, a small force."""
    t = k * dt
    tau = robot.gravity(q0) + 2.0 * np.sin(3.0 * t + np.arange(robot.n))
    f_e = 2.0 * np.cos(2.0 * t + np.arange(robot.m))
    return tau, f_e


# -- configuration ----------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs,key", [
    ({"control_dt_s": 1e-3, "dt_s": 3e-4}, "control_dt_s"),
    ({"control_dt_s": 1e-4, "dt_s": 1e-3}, "control_dt_s"),
    ({"control_dt_s": 0.0}, "control_dt_s"),
    ({"control_dt_s": -1e-3}, "control_dt_s"),
    ({"dt_s": float("nan")}, "dt_s"),
    ({"dt_s": float("inf")}, "dt_s"),
    ({"integrator": "euler"}, "integrator"),
    ({"noise": {"q_rad": 1e-3}}, "noise"),
    ({"saturate_torque": 1}, "saturate_torque"),
])
def test_bad_config(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        PlantConfig(**kwargs)


@pytest.mark.parametrize("kwargs,key", [
    ({"q_rad": -1.0}, "q_rad"), ({"force_N": float("nan")}, "force_N"), ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"), ({"dtheta_rad_s": "0.1"}, "dtheta_rad_s"),
])
def test_bad_noise_config(kwargs, key):
    with pytest.raises(ConfigError, match=key):
        NoiseConfig(**kwargs)


def test_config_substeps_and_frozen():
    cfg = PlantConfig(control_dt_s=1e-3, dt_s=1e-4)
    assert cfg.substeps == 10
    assert PlantConfig(control_dt_s=1e-3, dt_s=1e-3).substeps == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.dt_s = 1e-5


def test_plant_protocol_and_defaults(robots):
    robot = robots["two_link"]
    plant = ElasticJointPlant(robot)
    assert isinstance(plant, Plant)
    assert plant.t == 0.0 and plant.control_dt_s == 1e-3
    np.testing.assert_array_equal(plant.q, robot.q0)
    np.testing.assert_allclose(plant.theta, robot.static_equilibrium_theta(robot.q0), rtol=0, atol=1e-15)
    q = np.array([0.3, -0.4])
    meas = plant.reset(q, t=2.5)
    assert meas.t == 2.5
    meas.validate(robot.n, robot.m)
    np.testing.assert_array_equal(meas.dq, 0.0)
    np.testing.assert_array_equal(meas.dtheta, 0.0)
    np.testing.assert_allclose(meas.theta - meas.q, robot.gravity(q) / robot.sea.K, rtol=1e-14)
    np.testing.assert_allclose(meas.tau_o, robot.gravity(q), rtol=1e-12)
    np.testing.assert_array_equal(meas.f_e, np.zeros(robot.m))
    for k in range(1, 4):
        meas = plant.step(robot.gravity(q))
        assert meas.t == 2.5 + k * 1e-3


def test_bad_reset_arguments(robots):
    plant = ElasticJointPlant(robots["two_link"])
    with pytest.raises(ConfigError, match="q has shape"):
        plant.reset(np.zeros(3))
    with pytest.raises(ConfigError, match="dtheta"):
        plant.reset(np.zeros(2), dtheta=np.array([0.0, np.nan]))
    with pytest.raises(ConfigError, match="joint2"):
        plant.reset(np.array([0.0, np.inf]))
    with pytest.raises(ConfigError, match="t must be"):
        plant.reset(np.zeros(2), t=float("nan"))
    with pytest.raises(ConfigError):
        ElasticJointPlant("two_link")


@pytest.mark.parametrize("tau,f_e,match", [
    (np.zeros(3), None, "tau has shape"),
    (np.array([0.0, np.nan]), None, "tau is not finite at joints \\['joint2'\\]"),
    (np.array([np.inf, 0.0]), None, "joint1"),
    (np.array([1e150, 1e150]), np.zeros(3), "f_e has shape"),   # huge finite tau passes the tau check
    (np.zeros(2), np.array([np.nan, 0.0]), "f_e is not finite"),
    (np.zeros(2), np.array([[1.0, 0.0]]), "f_e has shape"),
    ("abc", None, "tau must be"),
])
def test_bad_step_inputs_raise_and_leave_state(robots, tau, f_e, match):
    plant = ElasticJointPlant(robots["two_link"])
    plant.reset(np.array([0.2, 0.1]), dq=np.array([0.5, -0.5]))
    before = (plant.t, plant.q, plant.dq, plant.theta, plant.dtheta)
    with pytest.raises(MeasurementError, match=match):
        plant.step(tau, f_e)
    after = (plant.t, plant.q, plant.dq, plant.theta, plant.dtheta)
    assert before[0] == after[0]
    for a, b in zip(before[1:], after[1:]):
        np.testing.assert_array_equal(a, b)


# -- physics ----------------------------------------------------------------------------------
@pytest.mark.parametrize("name,tol", [("two_link", 1e-9), ("ur5", 1e-9), ("panda", 1e-7)])
def test_energy_conserved_without_damping_and_input(robots, name, tol):
    """D_q = D_θ = 0, τ = 0, f_e = 0: E = T_link + T_rotor + U_spring + U_gravity is constant (10 s).
    Measured largest relative deviation: two_link 1.7e-11, ur5 1.9e-11, panda 1.7e-9."""
    robot = _undamped(robots[name])
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-2, dt_s=1e-4))
    plant.reset(robot.q0 + 0.2)
    E0 = plant.energy()
    terms0 = plant.energy_terms()
    dev = 0.0
    zero = np.zeros(robot.n)
    for k in range(1000):
        plant.step(zero)
        if k % 10 == 9:
            dev = max(dev, abs(plant.energy() - E0))
    assert dev / abs(E0) < tol
    # the run is not trivial: energy moved between the terms
    terms = plant.energy_terms()
    names = ("link_kinetic", "rotor_kinetic", "spring", "gravity")
    assert max(abs(getattr(terms, k) - getattr(terms0, k)) for k in names) > 0.05 * abs(E0)
    assert plant.energy() == terms.total


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_work_energy_balance_with_damping_torque_and_force(robots, name):
    """E(T) − E(0) = Σ τᵀΔθ + Σ f_eᵀΔx − ∫ (q'ᵀ D_q q' + θ'ᵀ D_θ θ') dt, τ, f_e held per step.

    With τ, f_e constant over a step the work terms are exact; the dissipation integral is a
    trapezoid (O(h²)). This checks the signs of every term of (3)-(4) and of τ_e = Jᵀ f_e.
    """
    robot = robots[name]
    dt = 2e-4
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=dt, dt_s=dt))
    kin = TaskKinematics(robot)
    q0 = robot.q0 + 0.1
    plant.reset(q0)
    K, Dq, Dth = robot.sea.K, robot.sea.D_q, robot.sea.D_theta
    E0 = plant.energy()
    work = dissipated = 0.0
    x = kin.position(plant.q)

    def dissipation():
        return float(plant.dq @ (Dq * plant.dq) + plant.dtheta @ (Dth * plant.dtheta))

    p_prev, th_prev = dissipation(), plant.theta
    for k in range(2500):  # 0.5 s
        tau, f_e = _excitation(robot, q0, k, dt)
        tau = tau * 5.0
        plant.step(tau, f_e)
        x_new = kin.position(plant.q)
        work += float(tau @ (plant.theta - th_prev) + f_e @ (x_new - x))
        p = dissipation()
        dissipated += 0.5 * dt * (p + p_prev)
        p_prev, th_prev, x = p, plant.theta, x_new
    balance = plant.energy() - E0 - (work - dissipated)
    scale = abs(work) + abs(dissipated)
    assert dissipated > 1e-3 and abs(work) > 1e-3
    assert abs(balance) < 1e-6 * scale, (balance, work, dissipated)


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_static_equilibrium_is_held(robots, name):
    """θ − q = K⁻¹ g(q) with τ = K(θ − q) = g(q): q'' = θ'' = 0, the plant stays put (1 s)."""
    robot = robots[name]
    rng = np.random.default_rng(3)
    q = robot.q0 + rng.uniform(-0.3, 0.3, robot.n)
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-4))
    meas = plant.reset(q)
    tau = robot.gravity(q)
    np.testing.assert_allclose(meas.tau_o, tau, rtol=1e-12, atol=1e-12)
    for _ in range(1000):
        meas = plant.step(tau)
    assert np.abs(meas.q - q).max() < 1e-10        # measured ≤ 6.4e-12 rad (ur5)
    assert np.abs(meas.theta - robot.static_equilibrium_theta(q)).max() < 1e-10
    assert np.abs(meas.dq).max() < 1e-9            # measured ≤ 2.3e-11 rad/s
    # without the holding torque the same start does move (so the check above can fail)
    plant.reset(q)
    for _ in range(100):
        meas = plant.step(np.zeros(robot.n))
    assert np.abs(meas.q - q).max() > 1e-4


@pytest.mark.parametrize("name", ["two_link", "panda", "one_joint"])
def test_matches_independent_integration(robots, name):
    """The plant (ABA, compiled RK4, Jacobian per stage) against scipy's DOP853 on
    M q'' = Jᵀf_e − C q' − g − D_q q' − K(q − θ) with M from CRBA and J from TaskKinematics."""
    solve_ivp = pytest.importorskip("scipy.integrate").solve_ivp
    robot = robots[name]
    n = robot.n
    K, B, Dth, Dq = robot.sea.K, robot.sea.B, robot.sea.D_theta, robot.sea.D_q
    kin = TaskKinematics(robot)
    data = robot.model.createData()
    dt = 1e-3
    q0 = robot.q0 + 0.1
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=dt, dt_s=1e-4))
    plant.reset(q0, dq=np.full(n, 0.2))
    y = np.concatenate([q0, np.full(n, 0.2), robot.static_equilibrium_theta(q0), np.zeros(n)])
    for k in range(40):
        tau, f_e = _excitation(robot, q0, k, dt)
        meas = plant.step(tau, f_e)

        def rhs(_t, y, tau=tau, f_e=f_e):
            q, dq, th, dth = np.split(y, 4)
            M = pin.crba(robot.model, data, q)
            h = pin.nonLinearEffects(robot.model, data, q, dq)
            ddq = np.linalg.solve(M, kin.jacobian(q).T @ f_e - h - Dq * dq - K * (q - th))
            return np.concatenate([dq, ddq, dth, (tau - Dth * dth - K * (th - q)) / B])

        y = solve_ivp(rhs, (0.0, dt), y, method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    # measured (angles, velocities): two_link (4e-15, 6e-14), panda (2.1e-11, 1.4e-8), one_joint (2e-13)
    np.testing.assert_allclose(np.concatenate([meas.q, meas.theta]), y[[*range(n), *range(2 * n, 3 * n)]],
                               rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.concatenate([meas.dq, meas.dtheta]), y[[*range(n, 2 * n), *range(3 * n, 4 * n)]],
                               rtol=0, atol=1e-7)
    assert np.abs(meas.q - q0).max() > 1e-3  # it moved


def test_accelerations_are_eqs_3_4(robots):
    robot = robots["panda"]
    rng = np.random.default_rng(7)
    n = robot.n
    plant = ElasticJointPlant(robot)
    q, dq, th, dth = robot.q0 + rng.normal(0, 0.2, n), rng.normal(0, 1, n), rng.normal(0, 0.2, n), rng.normal(0, 1, n)
    plant.reset(q, dq, th, dth)
    tau, f_e = rng.normal(0, 5, n), rng.normal(0, 5, robot.m)
    ddq, ddth = plant.accelerations(tau, f_e)
    sea = robot.sea
    M = pin.crba(robot.model, robot.model.createData(), q)
    h = pin.rnea(robot.model, robot.model.createData(), q, dq, np.zeros(n))
    J = TaskKinematics(robot).jacobian(q)
    # (3): M q'' + C q' + g + D_q q' + K (q − θ) = Jᵀ f_e
    np.testing.assert_allclose(M @ ddq + h + sea.D_q * dq + sea.K * (q - th), J.T @ f_e, atol=1e-9)
    # (4): B θ'' + D_θ θ' + K (θ − q) = τ
    np.testing.assert_allclose(sea.B * ddth + sea.D_theta * dth + sea.K * (th - q), tau, atol=1e-12)


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_interaction_torque_is_jacobian_transpose(robots, name):
    """τ_e = Jᵀ f_e (5): against TaskKinematics and against virtual work, ∂(f_eᵀ Γ(q))/∂q by central FD."""
    robot = robots[name]
    rng = np.random.default_rng(11)
    plant = ElasticJointPlant(robot)
    kin = TaskKinematics(robot)
    q = robot.q0 + rng.normal(0, 0.3, robot.n)
    f_e = rng.normal(0, 10, robot.m)
    tau_e = plant.interaction_torque(q, f_e)
    np.testing.assert_allclose(tau_e, kin.jacobian(q).T @ f_e, atol=1e-12)
    eps = 1e-6
    fd = np.array([(f_e @ kin.position(q + eps * e) - f_e @ kin.position(q - eps * e)) / (2 * eps)
                   for e in np.eye(robot.n)])
    np.testing.assert_allclose(tau_e, fd, atol=1e-7)


def test_joint_task_force_is_joint_torque(robots):
    robot = robots["one_joint"]
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-3))
    np.testing.assert_array_equal(plant.interaction_torque(np.array([0.3]), np.array([2.5])), [2.5])
    plant.reset(np.array([0.3]))
    ddq0, _ = plant.accelerations(robot.gravity(np.array([0.3])))
    ddq1, _ = plant.accelerations(robot.gravity(np.array([0.3])), np.array([2.5]))
    M = pin.crba(robot.model, robot.model.createData(), np.array([0.3]))
    np.testing.assert_allclose(M @ (ddq1 - ddq0), [2.5], rtol=1e-12)


def test_zero_force_equals_no_force(robots):
    robot = robots["panda"]
    a, b = ElasticJointPlant(robot), ElasticJointPlant(robot)
    for k in range(20):
        tau, _ = _excitation(robot, robot.q0, k, 1e-3)
        ma, mb = a.step(tau, None), b.step(tau, np.zeros(robot.m))
    np.testing.assert_array_equal(ma.q, mb.q)
    np.testing.assert_array_equal(ma.theta, mb.theta)


def test_zero_order_hold(robots):
    """τ and f_e are held over the control period: one step of 10 substeps = 10 steps of 1 substep
    with the same inputs, and both equal the reference integrator fed constant inputs."""
    robot = robots["two_link"]
    slow = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-4))
    fast = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-4, dt_s=1e-4))
    q0 = np.array([0.4, 0.7])
    slow.reset(q0)
    fast.reset(q0)
    for k in range(5):
        tau, f_e = _excitation(robot, q0, k, 1e-3)
        ms = slow.step(tau, f_e)
        for _ in range(10):
            mf = fast.step(tau, f_e)
        np.testing.assert_allclose(ms.q, mf.q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(ms.dtheta, mf.dtheta, rtol=0, atol=1e-13)
        np.testing.assert_array_equal(ms.f_e, f_e)
        assert ms.t == pytest.approx(mf.t, abs=1e-15)
    # reference: sea_hri.sim.integrators.substep with the held τ and an ABA + Jᵀ f_e callback
    sea = robot.sea
    maps = compile_step("rk4", 1e-4, sea.K, sea.B, sea.D_theta, sea.D_q)
    Z = maps.new_work_vector()
    Z[maps.layout.q], Z[maps.layout.theta] = q0, robot.static_equilibrium_theta(q0)
    kin, data = TaskKinematics(robot), robot.model.createData()
    for k in range(5):
        tau, f_e = _excitation(robot, q0, k, 1e-3)
        Z[maps.layout.tau] = tau
        for _ in range(10):
            substep(maps, Z, lambda i, q, v, tl: pin.aba(robot.model, data, q, v, tl + kin.jacobian(q).T @ f_e))
    np.testing.assert_allclose(Z[maps.layout.q], ms.q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(Z[maps.layout.dtheta], ms.dtheta, rtol=0, atol=1e-12)


def test_saturation(robots):
    robot = robots["two_link"]   # tau_max = 500 N·m
    big = np.array([900.0, -700.0])
    clipped = ElasticJointPlant(robot, PlantConfig(saturate_torque=True))
    plain = ElasticJointPlant(robot)
    for _ in range(3):
        a, b = clipped.step(big), plain.step(np.clip(big, -500.0, 500.0))
    np.testing.assert_array_equal(a.theta, b.theta)
    assert not np.array_equal(ElasticJointPlant(robot).step(big).theta, a.theta)


@pytest.mark.parametrize("integrator,order,divs", [
    ("rk4", 4, (2, 4, 8)), ("heun", 2, (2, 4, 8)), ("symplectic_euler", 1, (2, 4, 8)),
])
def test_observed_order(robots, integrator, order, divs):
    """Halving dt_s divides the error (vs a RK4 run at control_dt_s/128) by 2^order.
    Measured on two_link, 1 s, 100 Hz inputs incl. a force: rk4 16.0, 15.9; heun 3.93, 3.96;
    symplectic Euler 2.00, 2.00."""
    robot = robots["two_link"]
    cdt, T = 1e-2, 1.0

    def run(method, div):
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=cdt, dt_s=cdt / div, integrator=method))
        q0 = robot.q0 + 0.3
        plant.reset(q0)
        for k in range(int(round(T / cdt))):
            plant.step(*_excitation(robot, q0, k, cdt))
        return np.concatenate([plant.q, plant.theta])

    ref = run("rk4", 128)
    errors = np.array([np.abs(run(integrator, d) - ref).max() for d in divs])
    ratios = errors[:-1] / errors[1:]
    assert np.all(ratios > 0.85 * 2 ** order) and np.all(ratios < 1.15 * 2 ** order), ratios


def test_rk4_order_on_panda(robots):
    """Measured ratio 16.5 (dt 1e-3 → 5e-4, errors 6.3e-10, 3.8e-11 rad); reference at 3.1e-5 s.
    (At dt 2e-3 the ratio is 22, not yet asymptotic; at 2.5e-4 the error is ~2e-12.)"""
    robot = robots["panda"]
    cdt = 2e-3

    def run(div):
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=cdt, dt_s=cdt / div))
        q0 = robot.q0 + 0.2
        plant.reset(q0)
        for k in range(250):
            plant.step(*_excitation(robot, q0, k, cdt))
        return plant.q

    ref = run(64)
    ratio = np.abs(run(2) - ref).max() / np.abs(run(4) - ref).max()
    assert 13.6 < ratio < 18.4, ratio


def test_continuous_joints(robots, tmp_path: Path):
    """A continuous-joint copy of the two-link arm (Pinocchio nq = 4, nv = 2) moves exactly like it."""
    src = robots["two_link"].urdf_path
    urdf = tmp_path / "two_link_cont.urdf"
    urdf.write_text(src.read_text().replace('type="revolute"', 'type="continuous"'))
    cont = load_robot(urdf, task_frame="end_effector", task="xz")
    assert cont.has_continuous_joints and cont.model.nq == 4
    ref = robots["two_link"]
    a, b = ElasticJointPlant(cont), ElasticJointPlant(ref)
    q0 = np.array([2.9, -3.0])   # near ±π, where the angle passes through the branch cut
    a.reset(q0, dq=np.array([3.0, -3.0]))
    b.reset(q0, dq=np.array([3.0, -3.0]))
    q1_min = np.inf
    for k in range(100):
        tau, f_e = _excitation(ref, q0, k, 1e-3)
        ma, mb = a.step(tau, f_e), b.step(tau, f_e)
        q1_min = min(q1_min, ma.q[1])
    np.testing.assert_allclose(ma.q, mb.q, atol=1e-12)
    np.testing.assert_allclose(ma.dtheta, mb.dtheta, atol=1e-10)
    assert q1_min < -math.pi  # joint 2 went past -π and its coordinate was not wrapped (measured -3.157)
    np.testing.assert_allclose(a.energy(), b.energy(), rtol=1e-12)


# -- noise ------------------------------------------------------------------------------------
def test_noise_reproducible_by_seed_and_state_untouched(robots):
    robot = robots["two_link"]
    noise = NoiseConfig(q_rad=1e-3, dq_rad_s=1e-2, theta_rad=2e-3, dtheta_rad_s=2e-2, force_N=0.5, seed=42)

    def run(cfg_noise):
        plant = ElasticJointPlant(robot, PlantConfig(noise=cfg_noise))
        out = [plant.reset(robot.q0)]
        for k in range(30):
            out.append(plant.step(*_excitation(robot, robot.q0, k, 1e-3)))
        return plant, out

    p1, a = run(noise)
    _, b = run(noise)
    _, c = run(NoiseConfig(**{**noise.__dict__, "seed": 43}))
    p0, clean = run(None)
    for ma, mb in zip(a, b):
        for key in ("q", "dq", "theta", "dtheta", "f_e", "tau_o"):
            np.testing.assert_array_equal(getattr(ma, key), getattr(mb, key))
    assert not np.array_equal(a[-1].q, c[-1].q)
    # the true state ignores the noise
    np.testing.assert_array_equal(p1.q, p0.q)
    np.testing.assert_array_equal(p1.dtheta, p0.dtheta)
    assert not np.array_equal(a[-1].q, clean[-1].q)
    # tau_o uses the noisy angles; f_e is the applied force plus noise
    np.testing.assert_allclose(a[-1].tau_o, robot.sea.K * (a[-1].theta - a[-1].q), rtol=1e-15)
    assert 0 < np.abs(a[-1].f_e - clean[-1].f_e).max() < 5 * 0.5
    # reset re-seeds: the same noise again
    m_again = p1.reset(robot.q0)
    np.testing.assert_array_equal(m_again.q, a[0].q)


def test_noise_statistics(robots):
    robot = robots["one_joint"]
    noise = NoiseConfig(q_rad=1e-3, dq_rad_s=2e-2, theta_rad=3e-3, dtheta_rad_s=4e-2, force_N=0.5, seed=1)
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-3, noise=noise))
    q0 = np.array([0.2])
    plant.reset(q0)
    tau = robot.gravity(q0)
    rows = np.array([[*(m := plant.step(tau)).q - plant.q, *(m.dq - plant.dq), *(m.theta - plant.theta),
                      *(m.dtheta - plant.dtheta), *m.f_e] for _ in range(4000)])
    std = rows.std(axis=0)
    np.testing.assert_allclose(std, [1e-3, 2e-2, 3e-3, 4e-2, 0.5], rtol=0.06)
    np.testing.assert_allclose(rows.mean(axis=0) / std, 0.0, atol=0.06)


def test_module_docstring_examples_run():
    """The usage examples of sea_hri.sim.plant and sea_hri.sim.integrators run as written."""
    import sea_hri.sim.integrators
    import sea_hri.sim.plant

    for module in (sea_hri.sim.plant, sea_hri.sim.integrators):
        block = module.__doc__.split("Example::\n", 1)[1].split("\n")[1:]
        lines = []
        for line in block:
            if line.strip() and not line.startswith("    "):
                break
            lines.append(line[4:])
        exec(compile("\n".join(lines), module.__name__, "exec"), {})


# -- the default plant step and the refusal of an unstable one ---------------------------------------
def _stiff_robot(name, **kw):
    sea = {"defaults": {"stiffness_Nm_per_rad": 2000.0, "rotor_inertia_kgm2": 0.5,
                        "rotor_damping_Nms_per_rad": 2.0, "link_damping_Nms_per_rad": 1.0}}
    return load_robot(name, sea_overrides=sea, **kw)


def test_stable_plant_step_divides_the_period_and_names_the_mode():
    from sea_hri.sim.plant import STEP_SAFETY, stable_plant_step

    robot = _stiff_robot("xarm7")
    choice = stable_plant_step(robot, 1e-3)
    # measured: limit 7.35e-4 s (the 613 Hz spring mode of the wrist, joint7), step 1e-3/3
    assert 6e-4 < choice.limit_s < 9e-4
    assert choice.dt_s == pytest.approx(1e-3 / 3)
    assert choice.dt_s <= STEP_SAFETY * choice.limit_s < 1e-3 / 2
    assert "joint7" in choice.mode and "Hz" in choice.mode
    # the shipped two_link (K = 50) is limited by nothing faster than the control period
    assert stable_plant_step(load_robot("two_link"), 1e-3).dt_s == 1e-3


def test_plant_diverges_above_the_limit_and_not_at_the_default():
    from sea_hri.sim.plant import check_plant_step, stable_plant_step

    robot = _stiff_robot("xarm7")
    choice = stable_plant_step(robot, 1e-3)
    with pytest.raises(ConfigError, match=r"unstable with rk4 on xarm7: .*joint7.* use dt_s = 0.000333333"):
        check_plant_step(robot, 1e-3, 1e-3)
    check_plant_step(robot, 1e-3, choice.dt_s)  # accepted

    def final_speed(dt_s):
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=dt_s))
        plant.reset(robot.q0, dq=np.full(robot.n, 0.01))
        hold = robot.gravity(plant.q)
        try:
            for _ in range(100):
                plant.step(hold)
        except (MeasurementError, FloatingPointError):
            return math.inf
        return float(np.max(np.abs(plant.dq)))

    assert final_speed(choice.dt_s) < 1.0
    assert not final_speed(1e-3) < 1e3  # 1 ms (above the 0.735 ms limit) blows up


def test_singular_mass_matrix_names_the_joints():
    from sea_hri.sim.plant import stable_plant_step

    with pytest.raises(ConfigError, match="bravo_finger1_joint"):
        stable_plant_step(_stiff_robot("bravo7_gripper"), 1e-3)
    locked = _stiff_robot("bravo7_gripper", locked_joints=["bravo_finger1_joint", "bravo_finger2_joint"])
    assert stable_plant_step(locked, 1e-3).dt_s > 0


def test_the_issues_xarm7_case_is_limited_by_link_damping_over_inertia():
    from sea_hri.sim.plant import stable_plant_step

    # issue 9: K = 500, D_q = 10 on xarm7 diverged at RK4 1e-4 s, ran at 2e-5 s (D_q/λ_min(M) ≈ 7e4 1/s)
    robot = load_robot(
        "xarm7",
        sea_overrides={"defaults": {"stiffness_Nm_per_rad": 500.0, "rotor_inertia_kgm2": 0.5,
                                    "rotor_damping_Nms_per_rad": 2.0, "link_damping_Nms_per_rad": 10.0}},
    )
    choice = stable_plant_step(robot, 1e-3)
    assert 3e-5 < choice.limit_s < 4.5e-5  # measured 3.75e-5 s: 2.785 / 7.43e4 1/s
    assert "-7.4" in choice.mode and "link damping" in choice.mode and "joint7" in choice.mode
    assert choice.dt_s == pytest.approx(1e-3 / 54)
