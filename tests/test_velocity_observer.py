"""Link velocity observer (sea_hri.control.velocity_observer): q' from a quantised q and the spring torque."""

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control.velocity_observer import LinkVelocityObserver, estimated_model
from sea_hri.core.errors import ConfigError
from sea_hri.drivers.filters import DifferenceFilter
from sea_hri.model.regressor import true_parameters
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig

LSB = 9.05e-5  # rad: a 16-bit ADC on a 340° joint potentiometer


def _run(psi_fraction: float, seconds: float = 3.0):
    """Open loop: the plant under a smooth motor torque; the observer and a 30 Hz filtered difference both read
    the quantised q (and the observer the spring torque). Returns (observer error, difference error) [rad/s]."""
    robot = load_robot("two_link")
    plant = ElasticJointPlant(robot, PlantConfig())
    m = plant.reset(np.array([0.7, 1.2]))
    obs = LinkVelocityObserver(robot, estimated_model(robot, psi_fraction * true_parameters(robot)), 50.0, 1e-3,
                               psi_fraction * robot.sea.D_q)
    diff = DifferenceFilter(2, 1e-3, 30.0)
    quantise = lambda q: np.round(q / LSB) * LSB  # noqa: E731
    K = np.asarray(robot.sea.K)
    obs.reset(quantise(m.q), m.dq, K * (m.theta - m.q))
    diff.reset(quantise(m.q))
    e_obs, e_diff = [], []
    for k in range(int(seconds / 1e-3)):
        t = k * 1e-3
        qq = quantise(plant.q)
        v = obs.correct(qq).copy()
        vd = diff.update(qq).copy()
        if t > 0.5:
            e_obs.append(np.abs(v - plant.dq).max())
            e_diff.append(np.abs(vd - plant.dq).max())
        tau_o = K * (plant.theta - plant.q)
        obs.predict(qq, tau_o)
        tau = robot.gravity(plant.q) + np.array([3.0 * np.sin(2.0 * t), 1.5 * np.sin(3.0 * t + 1.0)])
        plant.step(tau, None)
    return np.array(e_obs), np.array(e_diff)


def test_observer_tracks_the_link_velocity_better_than_a_filtered_difference():
    e_obs, e_diff = _run(1.0)
    # measured: observer max 0.0021 rad/s, filtered difference max 0.019 rad/s
    assert e_obs.max() < 4.5e-3
    assert e_diff.max() > 5.0 * e_obs.max()


def test_observer_with_a_wrong_inertia_estimate_loses_its_advantage():
    e_obs, e_diff = _run(0.5)
    # 50 % inertia, gravity and friction: the disturbance state absorbs the model error only at ω_o, so the
    # advantage is gone (measured: observer max 0.024 rad/s against 0.019 for the filtered difference)
    assert e_obs.max() < 5e-2
    assert e_obs.max() > e_diff.max() / 2.0


def test_bad_inputs():
    robot = load_robot("two_link")
    with pytest.raises(ConfigError, match="positive definite"):
        estimated_model(robot, np.zeros_like(true_parameters(robot)))
    model = estimated_model(robot, true_parameters(robot))
    with pytest.raises(ConfigError, match="link_velocity_bandwidth_rad_s"):
        LinkVelocityObserver(robot, model, 600.0, 1e-3)
