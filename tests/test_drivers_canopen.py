"""CANopen driver end to end against emulated CiA 402 SEA drives on python-can's virtual bus.

The emulated drives are canopen LocalNodes with the shipped EDS and one plant behind them; the
driver talks NMT, SDO, PDO and SYNC to them exactly as to hardware. Loop runs use the virtual
clock (lock-step: Python on 2 shared cores does not keep 1 kHz with the emulator in-process;
see benchmarks/bench_loop.py for the real-clock figures).
"""

import math
import sys
import time
import uuid

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control.trajectory import Sinusoid
from sea_hri.core.errors import DriveFaultError, DriverError
from sea_hri.drivers import (
    ArmCalibration,
    CanBusConfig,
    CanopenDriver,
    CanopenDriverConfig,
    DriveConfig,
    Driver,
    EmulatedArm,
    EStop,
    JointCalibration,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
    State,
    StopReason,
)
from sea_hri.drivers.canopen.od import build_eds

T = 1e-3


def rig(robot, ids=None, q0=None, timeout=0.2, period=T, lockstep=True, rpdo_deadline_periods=2, heartbeat_s=0.5):
    """Emulated arm + driver; ``lockstep``: the driver waits for each SYNC's TPDOs (virtual-clock runs)."""
    ch = f"test-{uuid.uuid4().hex[:8]}"
    ids = ids or list(range(3, 3 + robot.n))
    cal = ArmCalibration([JointCalibration()] * robot.n)
    arm = EmulatedArm(robot, ids, cal, channel=ch, q0=q0).start()
    cfg = CanopenDriverConfig(
        CanBusConfig("virtual", ch),
        tuple(DriveConfig(j, i) for j, i in zip(robot.joint_names, ids)),
        period_s=period,
        tpdo_timeout_s=timeout,
        heartbeat_timeout_s=heartbeat_s,  # lock-step runs: a wall-time budget that no machine load reaches
        rpdo_deadline_periods=rpdo_deadline_periods,
    )
    return arm, CanopenDriver(cfg, lockstep=arm.lockstep_barrier if lockstep else None)


def test_shipped_eds_is_what_the_builder_writes(tmp_path):
    out = tmp_path / "x.eds"
    argv, sys.argv = sys.argv, ["build_eds", str(out)]
    try:
        build_eds.main()
    finally:
        sys.argv = argv
    assert out.read_text() == build_eds.EDS_PATH.read_text()


def test_startup_configures_cst_pdos_and_enables(one_joint):
    arm, drv = rig(one_joint)
    try:
        m = drv.open()
        assert arm.states() == (State.OPERATION_ENABLED,)
        d = arm.drives[0]
        assert d.mode == 10 and d.node.nmt.state == "OPERATIONAL"
        node = d.node
        assert node.sdo[0x1006].raw == 1000 and node.sdo[0x605A].raw == 6 and node.sdo[0x6007].raw == 3
        assert node.sdo[0x6072].raw == 3000 and d.max_torque == 3000 and node.sdo[0x605E].raw == 2
        assert [v.index for v in node.tpdo[1].map] == [0x6041, 0x6064, 0x2003]
        assert [v.index for v in node.tpdo[2].map] == [0x606C, 0x2001, 0x2002]
        assert [v.index for v in node.rpdo[1].map] == [0x6040, 0x6071]
        assert node.tpdo[1].trans_type == 1 and node.rpdo[1].cob_id == 0x203
        assert m.t == 0.0 and drv.health.fresh
        # the first sample is the plant's initial state through the sensor chain
        t, q, dq, theta, dtheta = arm.sampled
        assert abs(m.q[0] - q[0]) < 1e-4 and abs(m.theta[0] - theta[0]) < 1e-5
    finally:
        drv.close()
        arm.stop()


def test_startup_resets_a_faulted_drive(one_joint):
    arm, drv = rig(one_joint)
    arm.drives[0].sm.fault(0x5530)
    arm.drives[0].sm.tick()
    assert arm.states() == (State.FAULT,)
    try:
        drv.open()
        assert arm.states() == (State.OPERATION_ENABLED,) and arm.drives[0].sm.error_code == 0
    finally:
        drv.close()
        arm.stop()


def test_rated_torque_mismatch_is_refused(one_joint):
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    cfg = CanopenDriverConfig(
        CanBusConfig("virtual", ch), (DriveConfig("joint", 3, JointCalibration(motor_rated_torque_Nm=0.2)),)
    )
    try:
        with pytest.raises(DriverError, match="0x6076") as err:
            CanopenDriver(cfg).open()
        assert err.value.node == 3
    finally:
        arm.stop()


def test_a_drive_that_does_not_enable_is_a_drive_fault(one_joint):
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), enable_timeout_s=1e-9)
    try:
        with pytest.raises(DriveFaultError, match="did not reach OPERATION_ENABLED") as err:
            CanopenDriver(cfg).open()
        assert err.value.node == 3 and err.value.state == "SWITCH_ON_DISABLED" and err.value.code == 0
    finally:
        arm.stop()


def test_missing_drive_is_a_clear_error(one_joint):
    cfg = CanopenDriverConfig(
        CanBusConfig("virtual", f"empty-{uuid.uuid4().hex[:6]}"), (DriveConfig("joint", 9),), sdo_timeout_s=0.05
    )
    with pytest.raises(DriverError, match="joint 'joint' \\(node 9\\)") as err:
        CanopenDriver(cfg).open()
    assert err.value.node == 9


def test_cyclic_measurements_follow_the_plant(two_link):
    """Two drives, one plant: each node exposes its joint; readings match the true state within a quantum."""
    arm, drv = rig(two_link, q0=np.array([0.4, 0.9]))
    try:
        drv.open()
        for k in range(1, 300):
            m = drv.read(k)
            t, q, dq, theta, dtheta = arm.sampled
            assert m.t == pytest.approx(t)
            np.testing.assert_allclose(m.q, q, atol=math.radians(340) / 65536)
            np.testing.assert_allclose(m.theta, theta, atol=0.04 / 4096 + 1e-12)
            np.testing.assert_allclose(m.dtheta, dtheta, atol=0.04 / 4096)
            np.testing.assert_allclose(m.tau_o, two_link.sea.K * (theta - q), atol=2e-3)
            drv.write(two_link.gravity(m.q) + 5.0 * np.sin(k * T * 10))
        assert arm.states() == (State.OPERATION_ENABLED,) * 2
        assert abs(arm.plant.dtheta).max() > 0.01  # the torques moved the motors
        assert drv.stats.late_frames == 0
    finally:
        drv.close()
        arm.stop()
    assert arm.states() == (State.QUICK_STOP_ACTIVE,) * 2  # close() leaves the drives holding


# --- faults injected on the emulated bus: time from fault to safe state (virtual clock, 1 kHz) --------------------


def run_with_fault(robot, inject, k_fault=150, cycles=300, controller=None, q0=None, linger=0.005):
    arm, drv = rig(robot, q0=q0, timeout=0.05)
    e = EStop()
    sup = SafetySupervisor(SafetyLimits.for_robot(robot, margin_rad=0.1), T, e)
    ctrl = controller or MotorPDController(robot, Sinusoid(robot.q0, [0.28] * robot.n, math.pi))

    def on_cycle(k, m, out):
        if k == k_fault - 1:
            inject(arm, e)

    try:
        res = RealTimeLoop(
            drv, ctrl, sup, LoopConfig(T, clock="virtual", linger_after_stop_s=linger), on_cycle=on_cycle
        ).run(cycles * T)
    finally:
        arm.stop()
    assert arm.exception is None
    return res, arm


CAN_FAULTS = {
    "drive fault (EMCY + statusword)": (lambda a, e: a.inject_fault("joint1", 0x2310), StopReason.DRIVE_FAULT, 1),
    "stale measurements (joint2's TPDOs dropped)": (
        lambda a, e: a.drop_tpdos(10**6, "joint2"),
        StopReason.STALE_MEASUREMENT,
        2,
    ),
    "loss of the bus (wire cut)": (lambda a, e: a.cut_bus(), StopReason.BUS_LOST, 2),
    "emergency stop": (lambda a, e: e.trigger("test"), StopReason.ESTOP, 1),
}


@pytest.mark.parametrize("name", list(CAN_FAULTS))
def test_fault_to_safe_state_on_the_bus(two_link, name):
    inject, reason, max_periods = CAN_FAULTS[name]
    k_fault = 150
    res, arm = run_with_fault(two_link, inject, k_fault)
    assert res.stopped and res.reason is reason, (res.reason, res.detail)
    held = arm.hold_since
    assert all(h is not None for h in held), held
    worst = max(held) - k_fault
    print(
        f"{name}: fault before SYNC {k_fault}; supervisor stop in cycle {res.stop_cycle}; motors held from "
        f"periods {held} -> {worst} period(s) = {worst * T * 1e3:.0f} ms"
    )
    assert 0 <= worst <= max_periods
    assert all(s in (State.QUICK_STOP_ACTIVE, State.FAULT) for s in arm.states())


def test_nan_command_and_position_limit_on_the_bus(one_joint):
    class Bad:
        def __init__(self, kind):
            self.kind, self.k = kind, 0

        def reset(self, m):
            pass

        def step(self, m):
            self.k += 1
            if self.kind == "nan":
                return np.array([np.nan]) if self.k >= 100 else np.zeros(1) + one_joint.sea.K * (m.theta - m.q)
            return np.array([25.0]) + one_joint.sea.K * (m.theta - m.q)  # drives the joint into its limit

    res, arm = run_with_fault(one_joint, lambda a, e: None, cycles=300, controller=Bad("nan"))
    assert res.reason is StopReason.NON_FINITE_COMMAND and arm.hold_since[0] == res.stop_cycle + 1
    res, arm = run_with_fault(one_joint, lambda a, e: None, cycles=3000, controller=Bad("push"), linger=0.05)
    assert res.reason in (StopReason.POSITION_LIMIT, StopReason.VELOCITY_LIMIT)
    assert arm.hold_since[0] == res.stop_cycle + 1
    assert abs(arm.plant.dtheta[0]) < 0.05  # 50 ms later the held motor has been braked


def test_real_clock_protocol_run_at_100_hz(one_joint):
    """Real clock, default TPDO timeout (0.6 T): the emulated stack in Python keeps 100 Hz on 2 shared
    cores (1 kHz it does not, reliably: see benchmarks/bench_loop.py). The drive's cycle follows 0x1006."""
    P = 0.01
    # a protocol test on the real clock, not a watchdog test: the drives' RPDO deadline and heartbeat, the
    # watchdog and the skip limit are relaxed so that a loaded machine (a CPU hog beside it: compute p99 27 ms
    # once; a CI run at 36 % CPU once let two SYNCs pass without an RPDO, EMCY 0x8250) cannot decide the outcome
    arm, drv = rig(one_joint, timeout=None, period=P, lockstep=False, rpdo_deadline_periods=100, heartbeat_s=5.0)
    sup = SafetySupervisor(
        SafetyLimits.for_robot(one_joint, margin_rad=0.1, max_skipped_periods=10**6, max_age_s=1.0), P
    )
    ctrl = MotorPDController(one_joint, Sinusoid([0.0], [0.28], math.pi), kp=20.0, kd=1.0)  # soft at 100 Hz
    try:
        res = RealTimeLoop(drv, ctrl, sup, LoopConfig(P)).run(0.5)
        arm.wait_for_period(drv.last_sync_k)  # the emulator's thread takes every SYNC sent
    finally:
        arm.stop()
    st = res.stats
    s = st.summary()
    print(
        f"real clock 100 Hz CANopen: {st.cycles} cycles, late p99 {s['late']['p99_us']:.0f} us, "
        f"compute p50/p99 {s['compute']['p50_us']:.0f}/{s['compute']['p99_us']:.0f} us, overruns {st.overruns}"
    )
    assert not res.stopped, (res.reason, res.detail)
    assert st.cycles + st.skipped_periods == 51
    assert arm.period_s == P  # 0x1006 written by the master set the drive cycle
    # physics clocked by the SYNC counter: the SYNCs come from python-can's periodic task, one every period
    # whatever the loop does, and the drive is at the period of the last one (the one close() sends)
    assert drv.periodic_sync and arm.k == drv.last_sync_k and drv.last_sync_k >= drv._last_k + 1
    assert arm.sync_count == arm.k + 1  # no gap in the counters: one SYNC per period


def test_skipped_periods_still_run_the_physics(one_joint):
    """A loop that skips periods sends no SYNC for them: the drive reads the gap from the SYNC counter and
    holds its last torque over it, so physics time = loop time."""
    arm, drv = rig(one_joint, q0=np.array([0.3]))
    try:
        drv.open()
        drv.read(1)
        drv.write(np.zeros(1))
        m = drv.read(5)  # periods 2, 3, 4 skipped
        assert arm.k == 5 and arm.sampled[0] == pytest.approx(5 * T) and m.t == pytest.approx(5 * T)
        m = drv.read(245)  # counter wraps (1..240)
        assert arm.k == 245 and arm.sampled[0] == pytest.approx(245 * T)
        assert isinstance(drv, Driver)
    finally:
        drv.close()
        arm.stop()


def test_velocity_estimate_from_the_joint_pot(one_joint):
    arm, drv = rig(one_joint)
    try:
        drv.open()
        errs = []
        for k in range(1, 1500):
            m = drv.read(k)
            if k > 500:
                errs.append(m.dq[0] - arm.sampled[2][0])
            q_d = 0.3 * math.sin(2.0 * k * T)
            drv.write(
                one_joint.gravity(np.array([q_d]))
                + 200 * (q_d + one_joint.gravity(np.array([q_d])) / 50 - m.theta)
                - 10 * m.dtheta
            )
        errs = np.array(errs)
        print(f"q' estimate error: max {np.abs(errs).max():.4f} rad/s, mean {errs.mean():.5f} rad/s")
        # 30 Hz filtered difference of a 16-bit pot: lag ~5 ms on a 0.6 rad/s motion, no bias
        assert np.abs(errs).max() < 0.03 and abs(errs.mean()) < 0.01
    finally:
        drv.close()
        arm.stop()


def test_send_error_is_bus_loss(one_joint):
    """The CAN adapter fails (python-can raises on send, as on bus-off): BUS_LOST in that cycle; the master's
    heartbeat stops with the bus, and the drive quick-stops by itself after its consumer time (0x1016)."""
    arm, drv = rig(one_joint, timeout=0.05)
    sup = SafetySupervisor(SafetyLimits.for_robot(one_joint, margin_rad=0.1), T)
    ctrl = MotorPDController(one_joint, Sinusoid([0.0], [0.28], math.pi))

    def on_cycle(k, m, out):
        if k == 99:
            drv.network.bus.shutdown()  # every later send raises

    try:
        res = RealTimeLoop(
            drv, ctrl, sup, LoopConfig(T, clock="virtual", linger_after_stop_s=0.0), on_cycle=on_cycle
        ).run(0.3)
        assert res.reason is StopReason.BUS_LOST and res.stop_cycle == 100, (res.reason, res.detail)
        assert "send failed" in res.detail
        assert arm.k == 99  # the last SYNC the drive heard
        t_end = time.monotonic() + 2.0
        while not arm.holding.all() and time.monotonic() < t_end:
            time.sleep(0.01)
        assert arm.holding.all() and arm.states() == (State.QUICK_STOP_ACTIVE,)
        assert [e.code for e in arm.comm_events] == [0x8130]  # heartbeat event, not an RPDO deadline
    finally:
        arm.stop()


@pytest.mark.parametrize("name, q0, bound", [("one_joint", [0.5], 6e-6), ("two_link", [0.4, 0.9], 5e-8)])
def test_bumpless_start_up(name, q0, bound):
    """Drives enter CST with the torque their spring carries (tau_o read over SDO before enabling, the first
    RPDO too): over open() and 20 cycles of that torque the link moves 3.0 urad (one joint) and 0.018 urad (two
    links) where the former zero-torque start moved it 48.9 and 7.7 urad (issue target: < 1 mrad)."""
    robot = load_robot(name)
    arm, drv = rig(robot, q0=np.array(q0))
    try:
        m = drv.open()
        node = arm.drives[0]
        assert node.target_raw != 0  # the feed-forward was written before the enable
        worst = 0.0
        for k in range(1, 21):
            m = drv.read(k)
            drv.write(m.tau_o)
            worst = max(worst, float(np.abs(arm.plant.q - np.array(q0)).max()))
        print(f"{name}: start-up moved the link {worst * 1e6:.3f} urad")
        assert worst < bound
    finally:
        drv.close()
        arm.stop()
