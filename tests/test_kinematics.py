"""Task map, Jacobian, its time derivative (finite differences) and the damped pseudoinverse."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri import TaskKinematics, damped_pinv, load_robot
from sea_hri.model.kinematics import damped_pinv_dot_times


def test_jacobian_is_derivative_of_task_map(any_robot, rng):
    kin = TaskKinematics(any_robot)
    for _ in range(3):
        q = any_robot.random_coordinates(rng)
        J = kin.jacobian(q)
        eps = 1e-6
        J_fd = np.column_stack(
            [(kin.position(q + eps * e) - kin.position(q - eps * e)) / (2 * eps) for e in np.eye(any_robot.n)]
        )
        np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_jacobian_time_derivative_against_finite_differences(any_robot, rng):
    kin = TaskKinematics(any_robot)
    for _ in range(3):
        q = any_robot.random_coordinates(rng)
        dq = rng.normal(size=any_robot.n)
        kin.update(q, dq)
        dJ = kin.dJ.copy()
        h = 1e-6
        dJ_fd = (kin.jacobian(q + h * dq) - kin.jacobian(q - h * dq)) / (2 * h)
        np.testing.assert_allclose(dJ, dJ_fd, atol=1e-7)


def test_two_link_task_map_is_the_planar_arm(two_link):
    kin = TaskKinematics(two_link)
    q = np.array([0.3, 0.8])
    x = kin.position(q)
    np.testing.assert_allclose(x, [0.42 * np.cos(0.3) + 0.42 * np.cos(1.1), 0.42 * np.sin(0.3) + 0.42 * np.sin(1.1)])


def test_joint_task_is_identity():
    robot = load_robot("one_joint")
    kin = TaskKinematics(robot)
    kin.update(np.array([0.2]), np.array([1.0]))
    assert kin.x[0] == 0.2 and kin.J[0, 0] == 1.0 and kin.dJ[0, 0] == 0.0


def test_damped_pinv(rng):
    J = rng.normal(size=(3, 7))
    np.testing.assert_allclose(damped_pinv(J, 0.0), np.linalg.pinv(J), atol=1e-12)
    lam = 0.1
    expected = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
    np.testing.assert_allclose(damped_pinv(J, lam), expected, atol=1e-12)
    # at a singularity the damped inverse stays bounded
    Js = np.array([[1.0, 1.0], [1.0, 1.0]])
    assert np.abs(damped_pinv(Js, 1e-2)).max() < 1.0


@pytest.mark.parametrize("lam", [0.0, 0.05])
def test_damped_pinv_derivative_against_finite_differences(rng, lam):
    J0, J1 = rng.normal(size=(2, 3, 7))
    u = rng.normal(size=3)
    J_of = lambda t: J0 + t * J1 + 0.5 * t * t * J0  # noqa: E731
    t, h = 0.3, 1e-6
    J = J_of(t)
    dJ = J1 + t * J0
    got = damped_pinv_dot_times(J, dJ, damped_pinv(J, lam), lam, u)
    fd = (damped_pinv(J_of(t + h), lam) - damped_pinv(J_of(t - h), lam)) @ u / (2 * h)
    np.testing.assert_allclose(got, fd, atol=1e-7)


def test_task_rank_and_the_error_naming_the_frame(two_link):
    """Stretched two-link arm (q = 0): rank 1 of 2, an error naming the frame; elbow bent: rank 2."""
    from sea_hri.core.errors import RobotModelError
    from sea_hri.model.kinematics import check_task_rank, task_rank

    assert task_rank(two_link, np.zeros(2)) == 1
    assert task_rank(two_link, np.array([0.3, 1.0])) == 2
    check_task_rank(two_link, np.array([0.3, 1.0]), "start")
    with pytest.raises(
        RobotModelError, match=r"start: the task Jacobian of frame 'end_effector' \(xz, 2 coordinates\) has rank 1"
    ):
        check_task_rank(two_link, np.zeros(2), "start")
    joint = load_robot("one_joint")
    assert task_rank(joint, np.zeros(1)) == 1
    check_task_rank(joint, np.zeros(1), "start")  # a joint task always passes
