"""Regressor identities (6) and (7) against Pinocchio's RNEA, CRBA, Coriolis matrix and gravity."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sea_hri import load_robot
from sea_hri.model.regressor import FilteredRegressor, Regressors, true_parameters
from sea_hri.core.errors import ConfigError

TOL = 1e-9


def _terms(robot, q, dq):
    m, d = robot.model, robot.model.createData()
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(m, d, q, dq).copy()
    g = pin.computeGeneralizedGravity(m, d, q).copy()
    return M, C, g


def test_parameter_vector_layout(any_robot):
    reg = Regressors(any_robot)
    psi = true_parameters(any_robot)
    assert psi.shape == (reg.p,) == (10 * any_robot.n + any_robot.n,)
    np.testing.assert_allclose(psi[-any_robot.n:], any_robot.sea.D_q)


def test_slotine_li_regressor(any_robot, rng):
    """(6): Y_q(q, q', v, a) ψ = M a + C(q, q') v + D_q v + g, to 1e-9."""
    reg = Regressors(any_robot)
    psi = true_parameters(any_robot)
    for _ in range(5):
        q = any_robot.random_coordinates(rng)
        dq, v, a = rng.normal(size=(3, any_robot.n))
        M, C, g = _terms(any_robot, q, dq)
        expected = M @ a + C @ v + any_robot.sea.D_q * v + g
        np.testing.assert_allclose(reg.slotine_li(q, dq, v, a) @ psi, expected, atol=TOL, rtol=0)
        # with v = q', a = q'': the inverse dynamics (RNEA) plus friction
        rnea = pin.rnea(any_robot.model, any_robot.model.createData(), q, dq, a)
        np.testing.assert_allclose(reg.slotine_li(q, dq, dq, a) @ psi, rnea + any_robot.sea.D_q * dq, atol=TOL, rtol=0)
        np.testing.assert_allclose(reg.gravity(q) @ psi, g, atol=TOL, rtol=0)


def test_momentum_and_rest(any_robot, rng):
    """Y_p ψ = M q' and Y_n ψ = −C(q,q')ᵀ q' + D_q q' + g, to 1e-9."""
    reg = Regressors(any_robot)
    psi = true_parameters(any_robot)
    for _ in range(5):
        q = any_robot.random_coordinates(rng)
        dq = rng.normal(size=any_robot.n)
        M, C, g = _terms(any_robot, q, dq)
        Yp, Yn = reg.momentum_and_rest(q, dq)
        np.testing.assert_allclose(Yp @ psi, M @ dq, atol=TOL, rtol=0)
        np.testing.assert_allclose(Yn @ psi, -C.T @ dq + any_robot.sea.D_q * dq + g, atol=TOL, rtol=0)


def test_skew_symmetry_used_by_the_filter(any_robot, rng):
    """M' = C + Cᵀ (Property 2), checked with a finite difference of M along q'."""
    q = any_robot.random_coordinates(rng)
    dq = rng.normal(size=any_robot.n)
    h = 1e-6
    Mp, _, _ = _terms(any_robot, q + h * dq, dq)
    Mm, _, _ = _terms(any_robot, q - h * dq, dq)
    _, C, _ = _terms(any_robot, q, dq)
    np.testing.assert_allclose((Mp - Mm) / (2 * h), C + C.T, atol=1e-7)


@pytest.mark.parametrize("dt", [2e-3, 1e-3])
def test_filtered_regressor_along_a_trajectory(any_robot, dt):
    """(7): W_q ψ = F[M q'' + C q' + D_q q' + g] along a smooth joint trajectory, no q'' used."""
    robot = any_robot
    reg = Regressors(robot)
    psi = true_parameters(robot)
    filt = FilteredRegressor(reg, lam=20.0, dt=dt)
    n = robot.n
    amp, om, phase = 0.4 * np.ones(n), np.linspace(1.0, 2.0, n), np.linspace(0, 1, n)
    q0 = robot.q0
    data = robot.model.createData()

    def state(t):
        q = q0 + amp * np.sin(om * t + phase)
        dq = amp * om * np.cos(om * t + phase)
        ddq = -amp * om**2 * np.sin(om * t + phase)
        tau = pin.rnea(robot.model, data, robot.configuration(q), dq, ddq) + robot.sea.D_q * dq
        return q, dq, tau

    q, dq, tau = state(0.0)
    filt.reset(q, dq, tau)
    errs = []
    for k in range(1, int(2.0 / dt) + 1):
        q, dq, tau = state(k * dt)
        W, Ftau = filt.update(q, dq, tau)
        errs.append(np.abs(W @ psi - Ftau).max() / max(1.0, np.abs(Ftau).max()))
    # the filters start in steady state, exact only at rest: skip the start-up transient
    # (e^{-λt} with 1/λ = 50 ms: 15 time constants)
    worst = max(errs[int(0.75 / dt):])
    assert worst < 6e-8 * (dt / 1e-3) ** 2, worst  # measured: 2.2e-8 at 1 ms, 8.7e-8 at 2 ms (Panda)


def test_filtered_regressor_second_order_in_dt(two_link):
    """The bilinear discretization leaves an O(Δt²) error: halving Δt divides it by ~4."""
    worst = []
    for dt in (4e-3, 2e-3):
        reg = Regressors(two_link)
        psi = true_parameters(two_link)
        filt = FilteredRegressor(reg, lam=20.0, dt=dt)
        data = two_link.model.createData()
        q_of = lambda t: np.array([0.3 + 0.5 * np.sin(2 * t), -0.4 + 0.6 * np.cos(3 * t)])  # noqa: E731
        dq_of = lambda t: np.array([1.0 * np.cos(2 * t), -1.8 * np.sin(3 * t)])  # noqa: E731
        ddq_of = lambda t: np.array([-2.0 * np.sin(2 * t), -5.4 * np.cos(3 * t)])  # noqa: E731
        tau_of = lambda t: pin.rnea(two_link.model, data, q_of(t), dq_of(t), ddq_of(t)) + two_link.sea.D_q * dq_of(t)  # noqa: E731
        filt.reset(q_of(0), dq_of(0), tau_of(0))
        errs = []
        for k in range(1, int(3.0 / dt) + 1):
            t = k * dt
            W, Ftau = filt.update(q_of(t), dq_of(t), tau_of(t))
            if t > 1.0:
                errs.append(np.abs(W @ psi - Ftau).max())
        worst.append(max(errs))
    ratio = worst[0] / worst[1]
    assert 3.0 < ratio < 5.0, (worst, ratio)


def test_filtered_regressor_bad_config(two_link):
    with pytest.raises(ConfigError, match="lam"):
        FilteredRegressor(Regressors(two_link), lam=0.0, dt=1e-3)
    with pytest.raises(ConfigError, match="dt"):
        FilteredRegressor(Regressors(two_link), lam=5.0, dt=-1.0)


def test_base_parameters(any_robot, rng):
    """Y_q[:, base] ψ_b = Y_q ψ at states not used to find the base, and the base is minimal."""
    from sea_hri.model.regressor import BaseParameters

    reg = Regressors(any_robot)
    basis = BaseParameters(reg, seed=1)
    psi = true_parameters(any_robot)
    psi_b = basis.reduce(psi)
    assert basis.r < reg.p
    stacked = []
    for _ in range(5):
        q = any_robot.random_coordinates(rng)
        dq, v, a = rng.normal(size=(3, any_robot.n))
        Y = reg.slotine_li(q, dq, v, a)
        np.testing.assert_allclose(basis.columns(Y) @ psi_b, Y @ psi, atol=TOL, rtol=0)
        stacked.append(basis.columns(Y))
    # the base columns are independent: full column rank over a handful of states
    assert np.linalg.matrix_rank(np.vstack(stacked * 1 + [basis.columns(reg.slotine_li(
        any_robot.random_coordinates(rng), *rng.normal(size=(3, any_robot.n)))) for _ in range(20)])) == basis.r


def test_two_link_base_parameter_count(two_link):
    """A planar 2R arm under gravity has 6 inertial base parameters, plus 2 frictions.

    They are ZZ₁ + m₂l₁², ZZ₂, the first moments of link 2 along and across it, and those of
    link 1 (with m₂l₁ folded in). The paper's ψ_q ∈ R⁵ assumes the centres of mass on the link
    axes (no cross moments) and keeps m₂l₁l_c2 and m₂l_c2 apart although they are proportional.
    """
    from sea_hri.model.regressor import BaseParameters

    assert BaseParameters(Regressors(two_link)).r == 6 + 2


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_filtered_regressor_on_the_elastic_plant(name, request):
    """Along a simulated run of the elastic plant (3)-(4), W_q ψ_q = F[τ_e + K(θ − q)].

    Motor torques and a task force, both time-varying and held per 1 ms period, drive the arm
    far from rest; W_q uses only the sampled q, q'. Measured worst error: 1.2e-4 (two-link) and
    1.5e-4 (Panda) of the largest filtered torque, the zero-order hold of the force being the
    main source.
    """
    from sea_hri.model.kinematics import TaskKinematics
    from sea_hri.sim.plant import ElasticJointPlant, PlantConfig

    robot = request.getfixturevalue(name)
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3, dt_s=1e-4))
    meas = plant.reset(robot.q0)
    filt = FilteredRegressor(Regressors(robot), lam=20.0, dt=1e-3)
    psi = true_parameters(robot)
    kin = TaskKinematics(robot)

    def link_torque(m, f):
        kin.update(m.q, m.dq)
        return robot.sea.K * (m.theta - m.q) + kin.J.T @ f

    f = np.zeros(robot.m)
    tau_hold = robot.sea.K * (meas.theta - meas.q)
    filt.reset(meas.q, meas.dq, link_torque(meas, f))
    worst, scale = 0.0, 0.0
    for k in range(3000):
        t = k * 1e-3
        tau = tau_hold + 3.0 * np.sin(3 * t + np.arange(robot.n))
        f = np.full(robot.m, 2.0 * np.sin(2 * t))
        meas = plant.step(tau, f)
        W, Ftau = filt.update(meas.q, meas.dq, link_torque(meas, f))
        worst = max(worst, np.abs(W @ psi - Ftau).max())
        scale = max(scale, np.abs(Ftau).max())
    assert np.abs(meas.q - robot.q0).max() > 1.0  # the arm really moved
    assert worst < 3e-4 * scale, (worst, scale)


def test_one_joint_robot():
    """A single joint (Pinocchio returns (6,) derivative arrays when nv = 1) works everywhere."""
    from sea_hri import load_robot

    robot = load_robot("one_joint")
    reg = Regressors(robot)
    psi = true_parameters(robot)
    q, dq = np.array([0.4]), np.array([-1.3])
    M, C, g = _terms(robot, q, dq)
    Yp, Yn = reg.momentum_and_rest(q, dq)
    np.testing.assert_allclose(Yp @ psi, M @ dq, atol=TOL, rtol=0)
    np.testing.assert_allclose(Yn @ psi, -C.T @ dq + robot.sea.D_q * dq + g, atol=TOL, rtol=0)
    np.testing.assert_allclose(reg.slotine_li(q, dq, dq, np.array([2.0])) @ psi,
                               M @ [2.0] + C @ dq + robot.sea.D_q * dq + g, atol=TOL, rtol=0)


def test_slotine_li_two_call_form_and_shared_work(any_robot, rng):
    """The two-call ``slotine_li(keep_gravity=False)`` and ``momentum_and_rest`` fed with the kept
    gravity regressor and a TaskKinematics' data give the same identities to 1e-9."""
    from sea_hri.model.kinematics import TaskKinematics

    reg = Regressors(any_robot)
    psi = true_parameters(any_robot)
    kin = TaskKinematics(any_robot)
    for _ in range(5):
        q = any_robot.random_coordinates(rng)
        dq, v, a = rng.normal(size=(3, any_robot.n))
        M, C, g = _terms(any_robot, q, dq)
        expected = M @ a + C @ v + any_robot.sea.D_q * v + g
        np.testing.assert_allclose(reg.slotine_li(q, dq, v, a, keep_gravity=False) @ psi, expected,
                                   atol=TOL, rtol=0)
        assert reg.last_gravity is None
        np.testing.assert_allclose(reg.slotine_li(q, dq, v, a) @ psi, expected, atol=TOL, rtol=0)
        kin.update(q, dq)
        Yp, Yn = reg.momentum_and_rest(q, dq, reg.last_gravity, kin.data)
        np.testing.assert_allclose(Yp @ psi, M @ dq, atol=TOL, rtol=0)
        np.testing.assert_allclose(Yn @ psi, -C.T @ dq + any_robot.sea.D_q * dq + g, atol=TOL, rtol=0)


def test_parameter_scales_follow_the_parameter_classes():
    from sea_hri.model.regressor import parameter_scales

    robot = load_robot("panda")
    reg = Regressors(robot)
    psi = true_parameters(robot)
    sigma = parameter_scales(reg, psi, 1.0)
    body = psi[:10].reshape(10)
    m = body[0]
    ell = max(np.linalg.norm(body[1:4]) / m, np.sqrt(np.abs(body[4:]).max() / m))
    np.testing.assert_allclose(sigma[:10], [m] + [m * ell] * 3 + [m * ell * ell] * 6)
    f0 = reg.p_inertial
    np.testing.assert_allclose(sigma[f0 : f0 + robot.n], np.maximum(np.abs(psi[f0 : f0 + robot.n]), 1.0))
    # a scaled estimate scales the classes with it; a massless body borrows the mean scales
    np.testing.assert_allclose(parameter_scales(reg, 0.5 * psi)[:10], 0.5 * sigma[:10])
    psi0 = psi.copy()
    psi0[10:20] = 0.0
    s0 = parameter_scales(reg, psi0)
    assert np.all(np.isfinite(s0)) and np.all(s0 > 0)
