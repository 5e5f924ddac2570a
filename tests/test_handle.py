"""The human of `sea-hri play`: the capped spring of a dragged handle (sea_hri.interaction.handle)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from sea_hri import ConfigError
from sea_hri.interaction.handle import HandleInput, HandleSpring, HandleSpringConfig
from sea_hri.model.robot import TaskSpec


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now



def test_spring_below_the_cap_is_k_times_the_stretch_toward_the_handle(two_link):
    handle = HandleInput()
    spring = HandleSpring(two_link, handle, HandleSpringConfig(stiffness_N_per_m=400.0, max_force_N=20.0))
    x = np.array([0.3, 0.4])
    handle.set([0.32, 0.7, 0.39])  # 2 cm in +x, 1 cm in -z; y (not in the task) does not pull
    np.testing.assert_allclose(spring.force(0.0, x, np.zeros(2)), [8.0, -4.0], atol=1e-12)
    np.testing.assert_allclose(spring.last_force_N, [8.0, 0.0, -4.0], atol=1e-12)


def test_spring_is_capped_in_its_direction(two_link):
    handle = HandleInput()
    spring = HandleSpring(two_link, handle, HandleSpringConfig(stiffness_N_per_m=400.0, max_force_N=20.0))
    x = np.array([0.3, 0.4])
    handle.set([0.3 - 0.6, 0.0, 0.4 + 0.8])  # 1 m away: 400 N uncapped
    f = spring.force(0.0, x, np.zeros(2))
    assert np.linalg.norm(f) == pytest.approx(20.0)
    np.testing.assert_allclose(f, [-12.0, 16.0], atol=1e-12)


def test_released_never_set_stale_or_bad_input_gives_no_force(two_link):
    clock = Clock()
    handle = HandleInput(clock)
    spring = HandleSpring(two_link, handle, HandleSpringConfig(stale_s=0.5))
    x, dx = np.array([0.3, 0.4]), np.zeros(2)
    assert not spring.force(0.0, x, dx).any()  # never set
    handle.set([0.35, 0.0, 0.4])
    assert spring.force(0.0, x, dx)[0] > 0
    clock.now = 0.49
    assert spring.force(0.0, x, dx)[0] > 0  # still fresh
    clock.now = 0.51
    assert not spring.force(0.0, x, dx).any()  # stale: the browser went away
    handle.set([0.35, 0.0, 0.4])
    handle.set([np.nan, 0.0, 0.4])  # ignored, the last good point stays
    assert spring.force(0.0, x, dx)[0] > 0
    handle.release()
    assert not spring.force(0.0, x, dx).any()
    assert not spring.last_force_N.any()


def test_joint_task_feels_the_joint_torques_of_the_pull(two_link):
    robot = dataclasses.replace(two_link, task=TaskSpec(frame=two_link.task.frame, kind="joint"))
    handle = HandleInput()
    spring = HandleSpring(robot, handle, HandleSpringConfig(stiffness_N_per_m=400.0, max_force_N=20.0))
    q = np.array([0.7, 1.1])
    p = spring.point(q)
    handle.set(p + [0.01, 0.0, 0.02])
    tau = spring.force(0.0, q, np.zeros(2))
    f = np.array([4.0, 0.0, 8.0])
    np.testing.assert_allclose(spring.last_force_N, f, atol=1e-9)
    # virtual work: tau_i = f . dp/dq_i (central differences of the frame position)
    data = robot.model.createData()

    def position(qq):
        pin.framesForwardKinematics(robot.model, data, qq)
        return data.oMf[spring.frame_id].translation.copy()

    h = 1e-6
    expected = [f @ (position(q + h * e) - position(q - h * e)) / (2 * h) for e in np.eye(2)]
    np.testing.assert_allclose(tau, expected, rtol=1e-6, atol=1e-9)


def test_config_is_validated():
    with pytest.raises(ConfigError, match="stiffness_N_per_m"):
        HandleSpringConfig(stiffness_N_per_m=0.0)
    with pytest.raises(ConfigError, match="max_force_N"):
        HandleSpringConfig(max_force_N=float("nan"))
