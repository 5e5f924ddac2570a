"""SimulatedDriver: latency, quantisation, noise, dropped frames, motor hold (the safe state) under gravity."""

import math

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.core.errors import ConfigError
from sea_hri.drivers import ArmCalibration, Driver, JointCalibration, SimulatedDriver, SimulatedDriverConfig
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig


@pytest.fixture(scope="module")
def robot():
    return load_robot("one_joint")


def make(robot, q0=0.0, cal=None, **kw):
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=1e-3))
    plant.reset(np.array([q0]))
    return SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(**kw), cal)


def test_protocol_and_info(robot):
    d = make(robot)
    assert isinstance(d, Driver)
    assert d.info.joint_names == ("joint",) and "tau_o" in d.info.fields and d.info.units["tau_o"] == "N·m"


@pytest.mark.parametrize("latency", [0, 1, 2])
def test_command_latency_in_cycles(robot, latency):
    d = make(robot, latency_cycles=latency, dq_source="plant")
    d.open()
    first_motion = None
    for k in range(1, 12):
        m = d.read(k)
        if first_motion is None and abs(m.dtheta[0]) > 1e-6:
            first_motion = k
        d.write(np.array([5.0 if k >= 5 else 0.0]) + d.K * (m.theta - m.q))  # spring-balanced until k = 5
    # torque written in cycle 5 acts over [t_{5+L}, t_{6+L}): first seen in the sample of cycle 6 + L
    assert first_motion == 6 + latency


def test_quantisation_through_the_calibration(robot):
    cal = ArmCalibration([JointCalibration()])
    d = make(robot, q0=0.3, cal=cal)
    m = d.open()
    step = 0.04 / 4096
    assert m.theta[0] / step == pytest.approx(round(m.theta[0] / step), abs=1e-6)
    assert abs(m.theta[0] - d.plant.theta[0]) <= step
    assert abs(m.q[0] - 0.3) <= math.radians(340) / 65536


def test_noise_and_drops_are_seeded(robot):
    def run(seed):
        d = make(robot, q0=0.2, noise_q_rad=0.01, drop_probability=0.2, seed=seed, latency_cycles=0)
        d.open()
        out = []
        for k in range(1, 1001):
            m = d.read(k)
            out.append(np.nan if m is None else m.q[0])
            d.write(d.K * (d.plant.theta - d.plant.q))
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(np.isnan(a), np.isnan(c))
    assert 0.16 < np.isnan(a).mean() < 0.24
    # noise: the true q drifts slowly; the difference of successive samples has std sqrt(2) sigma
    dq = np.diff(a[~np.isnan(a)])
    assert 0.012 < np.std(dq) < 0.016


def test_injected_faults(robot):
    d = make(robot)
    d.open()
    d.inject_drop(2)
    assert d.read(1) is None and d.read(2) is None and not d.health.fresh
    assert d.read(3) is not None
    d.inject_nan()
    assert np.isnan(d.read(4).q[0])
    d.inject_drive_fault("joint", 0x2310)
    d.read(5)
    assert d.health.faults == {"joint": 0x2310} and d.holding
    d.inject_bus_loss()
    assert d.read(6) is None and not d.health.bus_ok
    with pytest.raises(ConfigError):
        d.inject_drive_fault("elbow")


def test_motor_hold_keeps_the_arm_up_where_zero_torque_lets_it_fall(robot):
    """The safe-state choice of sea_hri.drivers.safety.safe_state, checked on the one-joint arm at 0.8 rad."""
    q0 = 0.8
    held = make(robot, q0=q0, latency_cycles=0)
    held.open()
    held.safe_stop()
    free = make(robot, q0=q0, latency_cycles=0)
    free.open()
    q_held, q_free = [], []
    for k in range(1, 1501):
        q_held.append(held.read(k).q[0])
        held.safe_stop()
        q_free.append(free.read(k).q[0])
        free.write(np.zeros(1))
    assert max(abs(np.array(q_held) - q0)) < 0.02  # hangs on the loaded spring, next to where it was
    assert min(q_free) < q0 - 0.5  # zero motor torque: the arm falls
    assert abs(held.plant.theta[0] - held._held.theta_hold[0]) < 1e-3


def test_drive_watchdog_holds_when_commands_stop(robot):
    d = make(robot, q0=0.5, rx_timeout_cycles=2)
    d.open()
    d.write(np.zeros(1))
    assert not d.holding
    d.read(1)
    d.read(2)
    assert not d.holding  # one command (cycle 1) missing: bridged
    d.read(3)
    assert d.holding  # two missing (cycles 1, 2): the drive quick-stops by itself


def test_config_validation():
    with pytest.raises(ConfigError, match="latency_cycles"):
        SimulatedDriverConfig(latency_cycles=5)
    with pytest.raises(ConfigError, match="drop_probability"):
        SimulatedDriverConfig(drop_probability=1.0)
    with pytest.raises(ConfigError, match="dq_source"):
        SimulatedDriverConfig(dq_source="magic")
