"""Closed-loop runner: log contents, npz round trip, divergence, callback, force timing."""

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control import HRIController
from sea_hri.core.errors import ConfigError
from sea_hri.interaction.human import RampHoldForce
from sea_hri.sim import ElasticJointPlant, NoiseConfig, PlantConfig
from sea_hri.model.regressor import true_parameters
from sea_hri.sim.simulation import NPZ_KEYS, SimulationLog, simulate
from sea_hri.control.trajectory import paper_circle

Q0 = np.array([0.776, 1.057])


@pytest.fixture(scope="module")
def robot():
    return load_robot("two_link")


class HoldGravity:
    """A trivial controller, τ = g(q); it records the measurements it was given."""

    def __init__(self, robot, blow_up_at=None):
        self.robot, self.blow_up_at, self.seen = robot, blow_up_at, []

    def reset(self, m):
        self.reset_t = m.t

    def step(self, m):
        self.seen.append(m)
        if self.blow_up_at is not None and m.t >= self.blow_up_at:
            return np.full(2, 1e12)
        return self.robot.gravity(m.q)

    @property
    def signals(self):
        return {"w": 1.0, "x_d": np.zeros(2), "theta_d": np.zeros(2), "e_o": np.zeros(2), "extra": 3.0}


def test_log_rows_keys_and_round_trip(robot, tmp_path):
    plant = ElasticJointPlant(robot, PlantConfig())
    m0 = plant.reset(Q0)
    ctl = HRIController(robot, paper_circle(), psi_q0=true_parameters(robot))
    log = simulate(plant, ctl, RampHoldForce(0.1, 0.2, 0.004, (1.0, 0.0)), 0.3, measurement=m0)
    assert log.t.shape == (300,) and log.q.shape == (300, 2) and log.f_e.shape == (300, 2)
    np.testing.assert_allclose(log.t, np.arange(300) * 1e-3, atol=1e-12)
    np.testing.assert_allclose(log.x_d[10], paper_circle().evaluate(0.01)[0])
    assert {"x_ref", "w_raw", "s_q"} <= set(log.signals)
    path = tmp_path / "run.npz"
    log.save_npz(path)
    with np.load(path) as data:
        assert set(data.files) == set(NPZ_KEYS)
    back = SimulationLog.load_npz(path)
    np.testing.assert_array_equal(back.tau, log.tau)
    assert log.f_e[np.searchsorted(log.t, 0.15)][0] == 1.0


def test_force_is_current_and_noise_is_kept(robot):
    plant = ElasticJointPlant(robot, PlantConfig(noise=NoiseConfig(force_N=0.1, seed=3)))
    m0 = plant.reset(Q0)
    ctl = HoldGravity(robot)
    human = RampHoldForce(0.01, 0.05, 0.001, (2.0, 0.0))
    log = simulate(plant, ctl, human, 0.03, measurement=m0)
    seen = np.array([m.f_e for m in ctl.seen])
    # the controller at t_k sees the human's force at t_k plus sensor noise (not the previous one)
    residual = seen - log.f_e
    assert 0.03 < residual[1:].std() < 0.2
    assert log.f_e[15][0] == pytest.approx(2.0)


def test_divergence_is_detected_and_the_log_truncated(robot):
    plant = ElasticJointPlant(robot, PlantConfig())
    m0 = plant.reset(Q0)
    log = simulate(plant, HoldGravity(robot, blow_up_at=0.05), RampHoldForce(1, 2, 0.1, (0.0, 0.0)), 1.0,
                   measurement=m0)
    assert log.diverged and 0.05 <= log.diverged_at_s < 0.3
    assert log.t.size < 300


def test_callback_can_stop_and_bad_duration(robot):
    plant = ElasticJointPlant(robot, PlantConfig())
    plant.reset(Q0)
    calls = []
    log = simulate(plant, HoldGravity(robot), RampHoldForce(1, 2, 0.1, (0.0, 0.0)), 1.0,
                   callback=lambda k, m, tau, sig: calls.append(k) or k == 9)
    assert calls == list(range(10)) and log.t.size == 10 and not log.diverged
    with pytest.raises(ConfigError, match="duration_s"):
        simulate(plant, HoldGravity(robot), RampHoldForce(1, 2, 0.1, (0.0, 0.0)), -1.0)


def test_fast_paths_decide_as_the_element_wise_tests():
    """``beyond_limits`` and ``new_measurement``: the cheap forms give what the plain ones give."""
    from sea_hri.core.measurement import Measurement
    from sea_hri.sim.plant import new_measurement
    from sea_hri.sim.simulation import DIVERGENCE_LIMITS, beyond_limits

    z = np.zeros(3)
    for q, dq, expected in (
        (z, z, False),
        (np.full(3, 999.0), z, False),
        (np.array([0.0, 1e3 + 1e-9, 0.0]), z, True),
        (z, np.array([0.0, -DIVERGENCE_LIMITS[1] * 1.0001, 0.0]), True),
        (np.array([np.nan, 0.0, 0.0]), z, True),
        (z, np.array([0.0, np.inf, 0.0]), True),
        (np.full(3, 1e200), z, True),
        (np.full(3, 600.0), z, False),  # qᵀq > 1e6 but every |q_i| < 1e3: the element-wise test decides
    ):
        with np.errstate(over="ignore"):  # as in simulate()
            assert beyond_limits(q, dq) is expected
    args = (0.5, z, z + 1, z + 2, z + 3, None, z + 4)
    m, ref = new_measurement(*args), Measurement(*args)
    assert type(m) is Measurement and repr(m) == repr(ref) and vars(m).keys() == vars(ref).keys()
    with pytest.raises(AttributeError):
        m.t = 1.0  # still frozen
