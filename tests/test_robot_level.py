"""Robot level (11)-(16): exact q''_r (finite differences), θ_d (15)/(18), composite-update sign."""

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control.robot_level import RobotLevel
from sea_hri.model.kinematics import TaskKinematics
from sea_hri.model.regressor import Regressors, true_parameters


@pytest.fixture(scope="module", params=["two_link", "panda"])
def robot(request):
    return load_robot(request.param)


def make_level(robot, k_n=1.5, damping=1e-3, L=1e-3):
    reg = Regressors(robot)
    n = robot.n
    return RobotLevel(reg, robot.sea.K, alpha_q=4.0, K_q=np.full(n, 20.0), L_q=np.full(reg.p, L), dt=1e-3,
                      pinv_damping=damping, null_space_gain=k_n, filter_lambda=10.0)


def smooth_motion(robot):
    """q(t), q'(t), x_ref(t) and derivatives, w(t) and w'(t): smooth test signals."""
    n, m = robot.n, robot.m
    rng = np.random.default_rng(3)
    a, om, ph = rng.uniform(0.1, 0.3, n), rng.uniform(0.5, 2.0, n), rng.uniform(0, 6, n)
    b, nu = rng.uniform(0.01, 0.05, m), rng.uniform(0.5, 1.5, m)
    q0 = robot.q0 if robot.n > 2 else np.array([0.7, 1.2])
    kin = TaskKinematics(robot)
    x0 = kin.position(q0)

    def at(t):
        q = q0 + a * np.sin(om * t + ph)
        dq = a * om * np.cos(om * t + ph)
        xr = x0 + b * np.sin(nu * t)
        dxr = b * nu * np.cos(nu * t)
        ddxr = -b * nu * nu * np.sin(nu * t)
        w = 0.5 + 0.4 * np.sin(1.3 * t)
        dw = 0.4 * 1.3 * np.cos(1.3 * t)
        return q, dq, xr, dxr, ddxr, w, dw

    return at, kin


def test_ddq_r_is_the_exact_time_derivative_of_dq_r(robot):
    """q''_r of (12) with (J⁺)', w', x_ref'', the null-space term: central differences along a motion."""
    at, kin = smooth_motion(robot)
    level = make_level(robot)
    level.q_rest[:] = robot.q0 if robot.n > 2 else 0.0

    def dq_r(t):
        q, dq, xr, dxr, ddxr, w, dw = at(t)
        kin.update(q, dq)
        dqr, ddqr = level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, w, dw)
        return dqr.copy(), ddqr.copy()

    h = 1e-5
    for t in (0.1, 0.8, 2.3):
        _, ddqr = dq_r(t)
        fd = (dq_r(t + h)[0] - dq_r(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(ddqr, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))


def test_theta_d_reduces_to_gravity_compensation_at_w_0(robot):
    """(18): w = 0 gives q'_r = q''_r = 0 and θ_d = q + K⁻¹ g(q) with the true parameters."""
    at, kin = smooth_motion(robot)
    level = make_level(robot)
    q, dq, xr, dxr, ddxr, _, _ = at(0.4)
    level.reset(q, dq, np.zeros(robot.n), true_parameters(robot))
    kin.update(q, dq)
    level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, 0.0, 0.0)
    assert not level.dq_r.any() and not level.ddq_r.any()
    theta_d = level.desired_input(q, dq, 0.0)
    np.testing.assert_allclose(theta_d, q + robot.gravity(q) / robot.sea.K, atol=1e-10)
    np.testing.assert_allclose(level.s_q, dq)


def test_theta_d_formula_15(robot):
    at, kin = smooth_motion(robot)
    level = make_level(robot)
    q, dq, xr, dxr, ddxr, w, dw = at(1.1)
    psi = true_parameters(robot) * 0.8
    level.reset(q, dq, np.zeros(robot.n), psi)
    kin.update(q, dq)
    dqr, ddqr = (v.copy() for v in level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, w, dw))
    theta_d = level.desired_input(q, dq, w)
    Y = Regressors(robot).slotine_li(q, dq, dqr, ddqr)
    s_q = dq - dqr
    np.testing.assert_allclose(theta_d, q - (w * 20.0 * s_q - Y @ psi) / robot.sea.K, atol=1e-12)


def test_null_space_term_does_not_move_the_task(robot):
    if robot.n <= robot.m:
        pytest.skip("no null space")
    at, kin = smooth_motion(robot)
    level = make_level(robot, k_n=2.0, damping=0.0)
    q, dq, xr, dxr, ddxr, _, _ = at(0.3)
    kin.update(q, dq)
    with_ns = level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, 1.0, 0.0)[0].copy()
    level.k_n = 0.0
    without = level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, 1.0, 0.0)[0].copy()
    assert np.linalg.norm(with_ns - without) > 1e-3  # the posture term acts ...
    np.testing.assert_allclose(kin.J @ with_ns, kin.J @ without, atol=1e-10)  # ... in the null space only


def test_composite_update_descends_the_prediction_error():
    """At rest under the true gravity torque, (16) with e_p = Wψ^ − F[τ] reduces |e_p| (sign check)."""
    robot = load_robot("two_link")
    level = make_level(robot, L=1.0)
    q = np.array([0.6, 0.9])
    dq = np.zeros(2)
    tau = robot.gravity(q)
    psi_true = true_parameters(robot)
    level.reset(q, dq, tau, 0.5 * psi_true)
    errors = []
    for _ in range(300):
        level.s_q[:] = 0.0  # isolate the prediction-error term
        level.adapt(q, dq, tau, c_s=0.0, c_p=1.0)
        errors.append(np.linalg.norm(level.e_p))
    assert errors[-1] < 0.05 * errors[0]
    assert np.all(np.diff(errors) <= 1e-12)
    # friction estimates are projected to >= 0
    assert np.all(level.psi[level.friction_columns] >= 0.0)


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_small_damped_inverse(m):
    from sea_hri.control.robot_level import _inverse_spd_small

    rng = np.random.default_rng(m)
    J = rng.standard_normal((m, 7))
    A = J @ J.T
    out = np.zeros((m, m))
    np.testing.assert_allclose(_inverse_spd_small(A, 1e-4, out), np.linalg.inv(A + 1e-4 * np.eye(m)), rtol=1e-10)


@pytest.mark.parametrize("uniform", [False, True], ids=["per-parameter L", "uniform L"])
def test_tracking_term_of_16_has_the_sign_of_the_analysis(uniform):
    """One step of (16) with the composite term off: Δψ^ = −Δt L c_s Y_qᵀ s_q exactly (a flipped
    or dropped ``Y_qᵀ s_q`` fails), on both code paths (a uniform L folds into the product)."""
    robot = load_robot("two_link")
    reg = Regressors(robot)
    L = np.full(reg.p, 1.3) if uniform else np.linspace(0.5, 2.0, reg.p)
    level = RobotLevel(reg, robot.sea.K, 4.0, np.full(2, 20.0), L, 1e-3, 1e-3, 0.0, 10.0, composite=False,
                       project=False)
    at, kin = smooth_motion(robot)
    q, dq, xr, dxr, ddxr, w, dw = at(0.7)
    psi0 = true_parameters(robot)
    level.reset(q, dq, np.zeros(2), psi0)
    kin.update(q, dq)
    level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, w, dw)
    level.desired_input(q, dq, w)
    Y, s_q = level.Y.copy(), level.s_q.copy()
    assert np.linalg.norm(Y.T @ s_q) > 1e-2  # a step that moves the estimate
    level.adapt(q, dq, np.zeros(2), c_s=0.7, c_p=0.0)
    np.testing.assert_allclose(level.psi - psi0, -1e-3 * L * 0.7 * (Y.T @ s_q), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", ["two_link", "panda"])  # closed-form 2×2 inverse / LAPACK dgesv (n = 7)
def test_normalised_prediction_error_decays_at_gamma_p(name):
    """With γ_p > 0 the composite term shrinks e_p by ≈ (1 − γ_p Δt) per step, whatever the scale of L_q."""
    robot = load_robot(name)
    n = robot.n
    q = np.array([0.6, 0.9]) if name == "two_link" else robot.q0
    dq = np.zeros(n)
    tau = robot.gravity(q)
    rates = []
    for L in (1e-6, 1.0):
        reg = Regressors(robot)
        level = RobotLevel(reg, robot.sea.K, 4.0, np.full(n, 20.0), np.full(reg.p, L), 1e-3, 1e-3, 0.0, 10.0,
                           gamma_p=5.0)
        level.reset(q, dq, tau, 0.5 * true_parameters(robot))
        e = []
        for _ in range(200):
            level.s_q[:] = 0.0
            level.adapt(q, dq, tau, c_s=0.0, c_p=1.0)
            e.append(np.linalg.norm(level.e_p))
        rates.append(np.log(e[150] / e[50]) / (100 * 1e-3))
    # −γ_p/(1 + 0.01) with the relative regularisation ε = 1e-2 tr(G)/n, independent of L
    np.testing.assert_allclose(rates, -5.0 / 1.01, rtol=0.03)


def test_printed_prediction_error_sign_ascends():
    """The printed e_p = F[τ] − W ψ^ drives the estimate away: |e_p| grows (item 4b of docs §13)."""
    robot = load_robot("two_link")
    reg = Regressors(robot)
    level = RobotLevel(reg, robot.sea.K, 4.0, np.full(2, 20.0), np.full(reg.p, 1.0), 1e-3, 1e-3, 0.0, 10.0,
                       printed_e_p_sign=True, project=False)
    q, dq = np.array([0.6, 0.9]), np.zeros(2)
    tau = robot.gravity(q)
    level.reset(q, dq, tau, 0.5 * true_parameters(robot))
    e = []
    for _ in range(100):
        level.s_q[:] = 0.0
        level.adapt(q, dq, tau, c_s=0.0, c_p=1.0)
        e.append(np.linalg.norm(level.e_p))
    assert e[-1] > 2.0 * e[1]


def test_singular_damping_and_its_derivative():
    """λ_s² of the pseudoinverse: 0 away from singularities, λ_max² at one, (λ_s²)' by finite differences."""
    from sea_hri.control.robot_level import singular_damping

    robot = load_robot("two_link")
    kin = TaskKinematics(robot)
    kin.update(np.array([0.7, 1.2]), np.zeros(2))
    assert singular_damping(kin.J, kin.dJ, 0.15, 0.15) == (0.0, 0.0)
    kin.update(np.array([0.3, 0.0]), np.zeros(2))  # arm stretched: J has rank 1
    lam2, _ = singular_damping(kin.J, kin.dJ, 0.15, 0.15)
    assert lam2 == pytest.approx(0.15**2, rel=1e-9)
    assert singular_damping(np.zeros((2, 2)), np.ones((2, 2)), 0.15, 0.15) == (0.15**2, 0.0)  # J = 0, no 0/0

    def at(t):
        q, dq = np.array([0.3 + 0.2 * t, 0.05 + 0.1 * np.sin(3 * t)]), np.array([0.2, 0.3 * np.cos(3 * t)])
        kin.update(q, dq)
        return singular_damping(kin.J, kin.dJ, 0.15, 0.15)

    h = 1e-6
    for t in (0.1, 0.4):
        lam2, dlam2 = at(t)
        assert 0.0 < lam2 < 0.15**2
        fd = (at(t + h)[0] - at(t - h)[0]) / (2 * h)
        assert dlam2 == pytest.approx(fd, rel=1e-5, abs=1e-12)


def test_ddq_r_stays_exact_near_a_singularity():
    """q''_r is the exact derivative of q'_r with the singularity damping active (λ varies with q)."""
    robot = load_robot("two_link")
    reg = Regressors(robot)
    level = RobotLevel(reg, robot.sea.K, 4.0, np.full(2, 20.0), np.full(reg.p, 1e-3), 1e-3, 1e-3, 0.0, 10.0,
                       singular_threshold=0.15, singular_damping=0.15)
    kin = TaskKinematics(robot)

    def at(t):
        q = np.array([0.3 + 0.2 * t, 0.08 + 0.05 * np.sin(3 * t)])
        dq = np.array([0.2, 0.15 * np.cos(3 * t)])
        kin.update(q, dq)
        xr = np.array([0.8 - 0.05 * t, 0.1 + 0.02 * t * t])
        dxr, ddxr = np.array([-0.05, 0.04 * t]), np.array([0.0, 0.04])
        w, dw = 0.6 + 0.3 * np.sin(t), 0.3 * np.cos(t)
        dqr, ddqr = level.reference(q, dq, kin.x, kin.J, kin.dJ, xr, dxr, ddxr, w, dw)
        return dqr.copy(), ddqr.copy(), level.lam2_s

    h = 1e-6
    for t in (0.2, 0.6):
        _, ddqr, lam2_s = at(t)
        assert lam2_s > 0.0
        fd = (at(t + h)[0] - at(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(ddqr, fd, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(fd).max()))
