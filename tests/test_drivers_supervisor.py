"""Safety supervisor: limits, every stop reason, and fault-to-safe-state times on the simulated driver."""

import math

import numpy as np
import pytest

from sea_hri import Measurement, load_robot
from sea_hri.control.trajectory import Sinusoid
from sea_hri.core.errors import ConfigError, StaleMeasurementError
from sea_hri.drivers import (
    DriverHealth,
    EStop,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
    SimulatedDriver,
    SimulatedDriverConfig,
    StopReason,
)
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig

T = 1e-3


@pytest.fixture(scope="module")
def robot():
    return load_robot("one_joint")


def limits(**kw):
    base = dict(q_min=[-1.0], q_max=[1.0], dq_max=[5.0], tau_max=[10.0], dtau_max=[1000.0])
    base.update(kw)
    return SafetyLimits(
        **{
            k: np.asarray(v, dtype=float) if k not in ("max_age_s", "max_skipped_periods") else v
            for k, v in base.items()
        }
    )


def meas(t, q=0.0, dq=0.0):
    return Measurement(t, np.array([q]), np.array([dq]), np.array([q]), np.zeros(1), None, np.zeros(1))


def test_torque_and_rate_saturation():
    s = SafetySupervisor(limits(), T)
    s.reset(meas(0.0))
    h = DriverHealth()
    assert s.check(1, T, meas(T), h)
    out = s.filter(1, T, np.array([0.5]))
    assert out[0] == pytest.approx(0.5) and s.state.flags == 0
    out = s.filter(2, 2 * T, np.array([100.0]))  # rate: at most 1000 N·m/s * 1 ms = 1 N·m per cycle
    assert out[0] == pytest.approx(1.5) and s.state.flags & 2
    for k in range(3, 40):
        out = s.filter(k, k * T, np.array([100.0]))
    assert out[0] == pytest.approx(10.0) and s.state.flags & 1  # torque limit
    assert not s.state.stopped and s.state.saturated > 0


@pytest.mark.parametrize(
    "case,reason",
    [
        ("estop", StopReason.ESTOP),
        ("bus", StopReason.BUS_LOST),
        ("fault", StopReason.DRIVE_FAULT),
        ("nan", StopReason.NON_FINITE_MEASUREMENT),
        ("qlim", StopReason.POSITION_LIMIT),
        ("dqlim", StopReason.VELOCITY_LIMIT),
        ("skip", StopReason.LOOP_OVERRUN),
    ],
)
def test_each_stop_reason_stops_in_the_same_cycle(case, reason):
    e = EStop()
    s = SafetySupervisor(limits(), T, e)
    s.reset(meas(0.0))
    h = DriverHealth()
    m = meas(T)
    skipped = 0
    if case == "estop":
        e.trigger("test")
    elif case == "bus":
        h.bus_ok = False
    elif case == "fault":
        h.faults = {"joint": 0x2310}
    elif case == "nan":
        m = Measurement(T, np.array([np.nan]), np.zeros(1), np.zeros(1), np.zeros(1), None, np.zeros(1))
    elif case == "qlim":
        m = meas(T, q=1.2)
    elif case == "dqlim":
        m = meas(T, dq=-6.0)
    elif case == "skip":
        skipped = 3
    assert not s.check(1, T, m, h, skipped)
    assert s.state.stopped and s.state.reason is reason and s.state.stop_cycle == 1
    assert s.filter(1, T, np.zeros(1)) is None
    # latched: a good cycle afterwards does not release it
    assert not s.check(2, 2 * T, meas(2 * T), DriverHealth())


def test_watchdog_bridges_one_frame_and_stops_on_the_second():
    s = SafetySupervisor(limits(), T)
    s.reset(meas(0.0))
    h = DriverHealth()
    assert s.check(1, T, meas(T), h)
    s.filter(1, T, np.array([0.5]))
    assert not s.check(2, 2 * T, None, h) and not s.state.stopped
    assert s.filter(2, 2 * T, None)[0] == pytest.approx(0.5)  # previous command repeated
    assert not s.check(3, 3 * T, None, h)
    assert s.state.reason is StopReason.STALE_MEASUREMENT and s.state.stop_cycle == 3
    cause = s.state.cause  # the watchdog reports the stale sample as a StaleMeasurementError
    assert isinstance(cause, StaleMeasurementError) and cause.max_age_s == s.max_age_s
    assert cause.age_s is not None and cause.age_s > cause.max_age_s


def test_nan_command_stops():
    s = SafetySupervisor(limits(), T)
    s.reset(meas(0.0))
    s.check(1, T, meas(T), DriverHealth())
    assert s.filter(1, T, np.array([np.inf])) is None
    assert s.state.reason is StopReason.NON_FINITE_COMMAND


def test_estop_file(tmp_path):
    e = EStop(tmp_path / "ESTOP")
    assert not e.pressed
    (tmp_path / "ESTOP").touch()
    assert e.pressed and "ESTOP" in e.source


def test_limits_validation(robot):
    with pytest.raises(ConfigError, match="q_max"):
        limits(q_max=[1.0, 2.0])
    with pytest.raises(ConfigError, match="q_min must be < q_max"):
        limits(q_min=[1.0])
    lim = SafetyLimits.for_robot(robot, margin_rad=0.1)
    assert lim.q_max[0] == pytest.approx(1.5708 - 0.1) and lim.tau_max[0] == 40.0


# --- fault-to-safe-state, closed loop on the simulated driver (virtual clock, 1 kHz, latency 1) ------------------


def closed_loop(robot, inject, k_fault=200, cycles=400, q0=0.0, lim=None, controller=None):
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    plant.reset(np.array([q0]))
    drv = SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(period_s=T, latency_cycles=1))
    e = EStop()
    sup = SafetySupervisor(lim or SafetyLimits.for_robot(robot, margin_rad=0.1), T, e)
    ctrl = controller or MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi))

    def on_cycle(k, m, out):
        if k == k_fault - 1:
            inject(drv, e)

    res = RealTimeLoop(drv, ctrl, sup, LoopConfig(T, clock="virtual", linger_after_stop_s=0.01), on_cycle=on_cycle).run(
        cycles * T
    )
    return res, drv


FAULTS = {
    # name: (injection after cycle k_fault - 1, expected reason, max periods fault -> drives holding)
    "watchdog (frames stop)": (lambda d, e: d.inject_drop(1000), StopReason.STALE_MEASUREMENT, 2),
    "nan measurement": (lambda d, e: d.inject_nan(), StopReason.NON_FINITE_MEASUREMENT, 1),
    "drive fault": (lambda d, e: d.inject_drive_fault("joint"), StopReason.DRIVE_FAULT, 1),
    "bus loss": (lambda d, e: d.inject_bus_loss(), StopReason.BUS_LOST, 2),
    "emergency stop": (lambda d, e: e.trigger("test"), StopReason.ESTOP, 1),
}


@pytest.mark.parametrize("name", list(FAULTS))
def test_fault_to_safe_state_time(robot, name):
    inject, reason, max_periods = FAULTS[name]
    k_fault = 200
    res, drv = closed_loop(robot, inject, k_fault)
    assert res.stopped and res.reason is reason, (res.reason, res.detail)
    assert drv.hold_since_cycle is not None
    periods = drv.hold_since_cycle - k_fault
    print(
        f"{name}: fault at cycle {k_fault}, supervisor stop at {res.stop_cycle}, "
        f"motors held from {drv.hold_since_cycle}"
        f" -> {periods} period(s)"
    )
    assert 0 <= periods <= max_periods


@pytest.mark.parametrize("which", ["position", "velocity"])
def test_limit_to_safe_state_time(robot, which):
    """A spring-balanced constant push drives the joint out; the stop comes in the cycle of the first sample
    beyond the limit and the motor is held from the next period (command latency 1)."""
    push = 3.0 if which == "position" else 30.0

    class Push:
        def reset(self, m):
            pass

        def step(self, m):
            return np.array([push]) + robot.sea.K * (m.theta - m.q)

    lim = SafetyLimits.for_robot(robot, margin_rad=0.5, dq_max=6.0 if which == "position" else 2.0)
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    drv = SimulatedDriver(
        plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(period_s=T, latency_cycles=1, dq_source="plant")
    )
    seen = []
    res = RealTimeLoop(
        drv,
        Push(),
        SafetySupervisor(lim, T),
        LoopConfig(T, clock="virtual"),
        on_cycle=lambda k, m, out: seen.append((k, m)),
    ).run(5.0)
    want = StopReason.POSITION_LIMIT if which == "position" else StopReason.VELOCITY_LIMIT
    assert res.reason is want, (res.reason, res.detail)
    first_bad = next(
        k
        for k, m in seen
        if m is not None and ((m.q[0] > lim.q_max[0]) if which == "position" else (abs(m.dq[0]) > lim.dq_max[0]))
    )
    print(
        f"{which} limit: first sample beyond it in cycle {first_bad}, stop in {res.stop_cycle}, "
        f"motor held from {drv.hold_since_cycle}"
    )
    assert res.stop_cycle == first_bad and drv.hold_since_cycle == first_bad + 1


# --- plausibility ----------------------------------------------------------------------------------------------------


def spring_meas(theta, q, tau_o):
    return Measurement(T, np.array([q]), np.zeros(1), np.array([theta]), np.zeros(1), None, np.array([tau_o]))


def test_spring_torque_must_agree_with_the_encoder_and_the_joint_pot():
    """tau_o (spring pot) vs K (theta - q) (encoder and joint pot): K = 50, 0.02 rad of deflection = 1 N m."""
    lim = limits(K=[50.0], tau_o_tolerance_Nm=0.5)
    s = SafetySupervisor(lim, T)
    s.reset(meas(0.0))
    assert s.check(1, T, spring_meas(0.12, 0.1, 1.0 + 0.45), DriverHealth())  # within 0.5 N m
    assert not s.check(2, 2 * T, spring_meas(0.12, 0.1, 1.0 - 0.55), DriverHealth())
    assert s.state.reason is StopReason.SENSOR_IMPLAUSIBLE and s.state.stop_cycle == 2
    assert "joint 0" in s.state.detail and "0.450 N·m" in s.state.detail and "1.000 N·m" in s.state.detail


def test_spring_deflection_limit():
    s = SafetySupervisor(limits(max_deflection_rad=[0.2]), T)
    s.reset(meas(0.0))
    assert s.check(1, T, spring_meas(0.29, 0.1, 0.0), DriverHealth())  # 0.19 rad
    assert not s.check(2, 2 * T, spring_meas(-0.11, 0.1, 0.0), DriverHealth())  # -0.21 rad
    assert s.state.reason is StopReason.DEFLECTION_LIMIT and "-0.2100 rad" in s.state.detail


def test_plausibility_keys_are_validated():
    with pytest.raises(ConfigError, match="needs the spring stiffness K"):
        limits(tau_o_tolerance_Nm=1.0)
    with pytest.raises(ConfigError, match="max_deflection_rad"):
        limits(max_deflection_rad=[0.0])
    with pytest.raises(ConfigError, match="'K'"):
        limits(K=[50.0, 50.0])
