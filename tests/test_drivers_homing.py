"""Homing: the encoder offset from the potentiometers (theta0 = q + tau_o / K), and the checks that catch a
wrong motor direction, spring sign or joint pot sign (emulated drives whose encoder reads an arbitrary count)."""

import uuid
from dataclasses import replace

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.core.errors import DriverError
from sea_hri.drivers import ArmCalibration, CanBusConfig, CanopenDriver, CanopenDriverConfig, DriveConfig, EmulatedArm
from sea_hri.drivers.calibration import JointCalibration
from sea_hri.drivers.homing import home, homed_calibrations

TRUE_OFFSET = [1234, -777]


def homing(robot, master_cal, q0):
    ch = f"home-{uuid.uuid4().hex[:8]}"
    true = [JointCalibration(encoder_offset_counts=o) for o in TRUE_OFFSET[: robot.n]]
    arm = EmulatedArm(robot, list(range(3, 3 + robot.n)), ArmCalibration(true), channel=ch, q0=np.array(q0)).start()
    cfg = CanopenDriverConfig(
        CanBusConfig("virtual", ch),
        tuple(DriveConfig(j, 3 + i, c) for i, (j, c) in enumerate(zip(robot.joint_names, master_cal))),
        heartbeat_timeout_s=1.0,
    )
    try:
        return home(CanopenDriver(cfg, lockstep=arm.lockstep_barrier), robot, paced=False), arm
    finally:
        arm.stop()


@pytest.mark.parametrize("name, q0", [("one_joint", [0.5]), ("two_link", [0.4, 0.9])])
def test_the_offset_is_found_from_the_potentiometers(name, q0):
    robot = load_robot(name)
    cals = [JointCalibration()] * robot.n  # the master believes offset 0
    results, arm = homing(robot, cals, q0)
    # the readings are quantised: the joint pot (16 bits over 340 deg) and the spring pot bound theta0 to half a
    # quantum of each, i.e. a few encoder counts (1 count = rho 2 pi / 4096 = 9.8 urad)
    c = JointCalibration()
    per_count = c.rho * 2 * np.pi / c.encoder_counts_per_rev
    q_quantum = c.joint_gain_rad_per_V * c.joint_adc_full_scale_V / 2**c.joint_adc_bits
    tau_quantum = c.spring_gain_m_per_V * c.spring_rate_N_per_m * c.drum_radius_m * c.spring_adc_full_scale_V / 2**16
    bound = (q_quantum / 2 + tau_quantum / (2 * robot.sea.K.min())) / per_count + 1
    for r, true in zip(results, TRUE_OFFSET):
        print(
            f"{r.joint}: offset {r.encoder_offset_counts} (true {true}); " + "; ".join(d for _, d in r.checks.values())
        )
        assert r.ok, r.checks
        assert abs(r.encoder_offset_counts - true) <= bound, bound
    homed = homed_calibrations(cals, results)
    assert [c.encoder_offset_counts for c in homed] == [r.encoder_offset_counts for r in results]


def test_a_wrong_motor_direction_fails_the_torque_sign_check():
    robot = load_robot("one_joint")
    results, _ = homing(robot, [JointCalibration(motor_direction=-1)], [0.5])
    r = results[0]
    assert not r.checks["torque sign"][0] and r.checks["direction"][0]  # the motor loop alone cannot see it
    with pytest.raises(DriverError, match="joint: torque sign"):
        homed_calibrations([JointCalibration()], results)


def test_a_wrong_joint_pot_sign_fails_the_spring_zero_check():
    robot = load_robot("one_joint")
    base = JointCalibration()
    results, _ = homing(robot, [replace(base, joint_gain_rad_per_V=-base.joint_gain_rad_per_V)], [0.5])
    assert not results[0].checks["spring zero"][0]
