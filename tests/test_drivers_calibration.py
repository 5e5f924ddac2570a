"""Sensor chain of the SEA (paper II-A): encoder -> θ, spring pot -> τ_o, joint pot -> q, torque command."""

import math

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.drivers.calibration import ArmCalibration, JointCalibration


def test_hand_computed_conversions():
    j = JointCalibration()  # lead 2 mm, drum 50 mm, 4096 counts/rev, k_s 20000 N/m, spring pot 20 mm/V
    cal = ArmCalibration([j])
    # one motor revolution moves the nut 2 mm, i.e. the joint by 2 mm / 50 mm = 0.04 rad
    assert cal.theta(np.array([4096]))[0] == pytest.approx(0.04)
    assert j.rho == pytest.approx(0.002 / (2 * math.pi * 0.05))
    # 4096 inc/s = 1 motor rev/s -> 0.04 rad/s at the joint
    assert cal.dtheta(np.array([4096]))[0] == pytest.approx(0.04)
    # spring pot 1 V above zero: 20 mm deflection, 400 N, 20 N·m on the 50 mm drum
    counts_1V = (2.5 + 1.0) / (5.0 / 65536)
    assert cal.tau_o(np.array([counts_1V]))[0] == pytest.approx(20.0)
    assert j.stiffness_Nm_per_rad == pytest.approx(50.0)
    # joint pot: 340 deg over 5 V, zero at 2.5 V
    assert cal.q(np.array([65536 / 5.0 * 3.5]))[0] == pytest.approx(math.radians(340) / 5)
    # 10 N·m at the joint = 10 ρ N·m at the motor = 10 ρ / 0.1 N·m * 1000 per mille
    assert cal.torque_raw(np.array([10.0]))[0] == round(10 * j.rho / 0.1 * 1000)


def test_round_trips_within_one_quantum():
    cal = ArmCalibration(
        [
            JointCalibration(),
            JointCalibration(motor_direction=-1, encoder_offset_counts=1234, spring_gain_m_per_V=-0.02),
        ]
    )
    rng = np.random.default_rng(1)
    for _ in range(50):
        theta = rng.uniform(-1, 1, 2)
        q = rng.uniform(-1, 1, 2)
        tau_o = rng.uniform(-30, 30, 2)
        tau = rng.uniform(-30, 30, 2)
        res_theta = 0.04 / 4096
        assert np.all(np.abs(cal.theta(cal.counts(theta)) - theta) <= res_theta * 1.0001)
        assert np.all(np.abs(cal.q(cal.joint_raw(q)) - q) <= 0.5 * math.radians(340) / 65536 * 1.0001)
        assert np.all(
            np.abs(cal.tau_o(cal.spring_raw(tau_o)) - tau_o) <= 0.5 * 5 / 65536 * 0.02 * 20000 * 0.05 * 1.0001
        )
        back = cal.torque_from_raw(cal.torque_raw(tau))
        assert np.all(np.abs(back - tau) <= 0.5 * cal.torque_resolution() * 1.0001)


def test_motor_direction_flips_theta_and_torque():
    a, b = ArmCalibration([JointCalibration()]), ArmCalibration([JointCalibration(motor_direction=-1)])
    assert b.theta(np.array([100]))[0] == pytest.approx(-a.theta(np.array([100]))[0])
    assert b.torque_raw(np.array([5.0]))[0] == -a.torque_raw(np.array([5.0]))[0]
    # the drive applies what was asked, whatever the direction
    assert b.torque_from_raw(b.torque_raw(np.array([5.0])))[0] == pytest.approx(5.0, abs=0.01)


def test_saturation():
    cal = ArmCalibration([JointCalibration()])
    assert cal.spring_raw(np.array([1e6]))[0] == 65535
    assert cal.joint_raw(np.array([-1e3]))[0] == 0
    assert cal.torque_raw(np.array([1e6]))[0] == 3000
    assert cal.torque_from_raw(np.array([30000]))[0] == pytest.approx(cal.torque_from_raw(np.array([3000]))[0])


def test_bad_values_name_the_key():
    with pytest.raises(ConfigError, match="drum_radius_m"):
        JointCalibration(drum_radius_m=0.0)
    with pytest.raises(ConfigError, match="motor_direction"):
        JointCalibration(motor_direction=2)
    with pytest.raises(ConfigError, match="drives\\[0\\].calibration.lead"):
        JointCalibration.from_mapping({"lead": 1.0}, "drives[0].calibration")
    with pytest.raises(ConfigError, match="joint 'joint'.*50"):
        ArmCalibration([JointCalibration(drum_radius_m=0.06)]).check_stiffness(np.array([50.0]), ["joint"])
    ArmCalibration([JointCalibration()]).check_stiffness(np.array([50.0]), ["joint"])
