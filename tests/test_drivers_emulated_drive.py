"""The emulated CiA 402 drive does what a real one does, and only what it was configured to do.

Loss of the master (heartbeat consumer 0x1016, RPDO deadline 0x1400:5, reaction 0x6007), the power stage
per state (FAULT = power off, brake only if configured) and the start-up objects (0x1019, 0x60C2).
"""

import os
import random
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError, DriverError
from sea_hri.drivers import (
    ArmCalibration,
    CanBusConfig,
    CanopenDriver,
    CanopenDriverConfig,
    DriveConfig,
    EmulatedArm,
    JointCalibration,
    State,
)
from sea_hri.drivers.canopen.driver import interpolation_time_period
from sea_hri.drivers.emulation.emulated_drive import EMCY_HEARTBEAT, EMCY_RPDO_TIMEOUT

T = 1e-3
ROOT = Path(__file__).resolve().parents[1]


def rig(robot, q0=None, consumers=None, **driver_kw):
    ch = f"test-{uuid.uuid4().hex[:8]}"
    ids = list(range(3, 3 + robot.n))
    cal = ArmCalibration([JointCalibration()] * robot.n)
    arm = EmulatedArm(robot, ids, cal, channel=ch, q0=q0).start()
    kw = {"tpdo_timeout_s": 0.2, "heartbeat_timeout_s": 0.5} | driver_kw
    consumers = consumers or [True] * robot.n
    drives = tuple(
        DriveConfig(j, i, heartbeat_consumer=c) for j, i, c in zip(robot.joint_names, ids, consumers, strict=True)
    )
    cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), drives, **kw)
    return arm, CanopenDriver(cfg, lockstep=arm.lockstep_barrier)


def sync(drv, k):
    """A SYNC with no RPDO after it: a master whose loop is stuck but whose bus still works."""
    drv._send(0x80, bytes([k % 240 + 1]))
    time.sleep(0.002)


def wait_for(cond, timeout_s=3.0):
    t_end = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < t_end:
        time.sleep(0.005)
    return cond()


# --- start-up objects -----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "period, expected",
    [(1e-3, (1, -3)), (5e-4, (5, -4)), (2.5e-4, (25, -5)), (1e-2, (1, -2)), (0.2, (2, -1)), (4e-3, (4, -3))],
)
def test_interpolation_time_period_is_exact(period, expected):
    v, i = interpolation_time_period(period)
    assert (v, i) == expected and v * 10.0**i == pytest.approx(period, rel=1e-12)


def test_a_period_without_an_exact_0x60C2_is_refused():
    with pytest.raises(ConfigError, match="0x60C2"):
        interpolation_time_period(1e-3 / 3)


def test_startup_writes_heartbeat_consumer_deadline_brake_and_sync_overflow(one_joint):
    arm, drv = rig(one_joint, period_s=5e-4, heartbeat_timeout_s=0.25)
    try:
        drv.open()
        node = arm.drives[0].node
        assert node.sdo[0x1016][1].raw == (127 << 16) | 250  # master node 127, 250 ms
        assert node.sdo[0x1019].raw == 240 and node.sdo[0x1006].raw == 500
        assert (node.sdo[0x60C2][1].raw, node.sdo[0x60C2][2].raw) == (5, -4)  # 0.5 ms, not rounded to 1 ms
        assert node.sdo[0x1400][5].raw == 1  # 2 periods of 0.5 ms = 1 ms RPDO deadline
        assert node.sdo[0x2010].raw == 1 and arm.drives[0].brake_automation
        assert wait_for(lambda: arm.drives[0].hb_last_wall is not None)  # the master's heartbeat is heard
    finally:
        drv.close()
        arm.stop()


@pytest.mark.parametrize(
    "kw, key",
    [
        ({"master_node_id": 3}, "master_node_id"),
        ({"master_node_id": 0}, "master_node_id"),
        ({"heartbeat_timeout_s": 0.015}, "heartbeat_timeout_s"),
        ({"heartbeat_period_s": 0.0}, "heartbeat_period_s"),
        ({"rpdo_deadline_periods": -1}, "rpdo_deadline_periods"),
        ({"quick_stop_deceleration_rad_per_s2": -1.0}, "quick_stop_deceleration_rad_per_s2"),
        ({"guard_time_s": 0.0}, "guard_time_s"),
        ({"guard_time_s": 0.0105}, "guard_time_s"),
        ({"life_time_factor": 0}, "life_time_factor"),
        ({"life_time_factor": 256}, "life_time_factor"),
        ({"quick_stop_deceleration_rad_per_s2": float("nan")}, "quick_stop_deceleration_rad_per_s2"),
    ],
)
def test_bad_supervision_keys_are_named(kw, key):
    with pytest.raises(ConfigError, match=key):
        CanopenDriverConfig(CanBusConfig(), (DriveConfig("joint", 3),), **kw)


# --- loss of the master ---------------------------------------------------------------------------------------------

MASTER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    from sea_hri import load_robot
    from sea_hri.drivers import CanBusConfig, CanopenDriver, CanopenDriverConfig, DriveConfig
    robot = load_robot("two_link")
    cfg = CanopenDriverConfig(
        CanBusConfig("udp_multicast", sys.argv[1]),
        (DriveConfig("joint1", 3), DriveConfig("joint2", 4)),
        period_s=0.01, tpdo_timeout_s=0.5, heartbeat_period_s=0.02, heartbeat_timeout_s=float(sys.argv[2]),
    )
    drv = CanopenDriver(cfg)
    m = drv.open()
    k = 0
    while True:
        k += 1
        m = drv.read(k) or m
        drv.write(m.tau_o + 1.0)  # 1 N m beyond the spring torque: the motors move while the master lives
        if k == 5:
            print("running", flush=True)
        time.sleep(0.01)
    """
)


@pytest.mark.slow
def test_killing_the_master_process_puts_every_drive_in_its_safe_state(two_link):
    """SIGKILL of the master (another process, on a bus both reach): its heartbeat stops, and each drive
    quick-stops by itself within its configured consumer time (0x1016), motor held (0x605A = 6)."""
    timeout = 0.2
    group = f"239.{random.randint(80, 250)}.{random.randint(0, 255)}.{random.randint(1, 254)}"
    arm = EmulatedArm(
        two_link, [3, 4], ArmCalibration([JointCalibration()] * 2), interface="udp_multicast", channel=group
    ).start()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-c", MASTER, group, str(timeout)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    try:
        line = proc.stdout.readline().decode()
        assert line.strip() == "running", (line, proc.stderr.read().decode() if proc.poll() is not None else "")
        time.sleep(0.3)
        assert arm.states() == (State.OPERATION_ENABLED,) * 2 and not arm.comm_events
        t_kill = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        assert wait_for(lambda: len(arm.comm_events) == 2)
        for ev in arm.comm_events:
            delay = ev.wall - t_kill
            print(f"node {ev.node_id}: heartbeat lost {delay * 1e3:.0f} ms after SIGKILL (consumer time 200 ms)")
            assert ev.code == EMCY_HEARTBEAT and ev.abort_option == 3
            assert ev.before is State.OPERATION_ENABLED and ev.after is State.QUICK_STOP_ACTIVE
            assert ev.silent_s >= timeout  # not before the configured time ...
            assert delay <= timeout + 0.1  # ... and within it (+ one heartbeat period and the 10 ms check tick)
        assert arm.states() == (State.QUICK_STOP_ACTIVE,) * 2 and arm.holding.all()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        arm.stop()
    assert arm.exception is None


def test_a_stuck_loop_is_caught_by_the_rpdo_deadline(one_joint):
    """SYNC (and the heartbeat) go on but no RPDO comes: after the RPDO deadline (2 periods, SYNC time) the
    drive reports EMCY 0x8250 and quick-stops (0x6007 = 3)."""
    arm, drv = rig(one_joint, q0=np.array([0.3]))
    try:
        m = drv.open()
        for k in range(1, 20):
            m = drv.read(k)
            drv.write(m.tau_o)
        for k in range(20, 24):  # the RPDO sent after SYNC 19 is latched at SYNC 20; none after
            sync(drv, k)
        ev = arm.comm_events
        assert [(e.code, e.k, e.after) for e in ev] == [(EMCY_RPDO_TIMEOUT, 22, State.QUICK_STOP_ACTIVE)]
        assert arm.hold_since == [22] and arm.holding.all()
    finally:
        drv.close()
        arm.stop()


def test_an_unconfigured_drive_keeps_applying_its_last_torque(one_joint):
    """No heartbeat consumer and no RPDO deadline configured: the master stops (heartbeat, RPDOs) and the
    drive stays in OPERATION ENABLED with the last target torque, as a real drive in CST does."""
    arm, drv = rig(one_joint, q0=np.array([0.3]), rpdo_deadline_periods=0)
    try:
        m = drv.open()
        drv.network[3].sdo[0x1016][1].raw = 0  # what a drive left at its default monitors
        for k in range(1, 20):
            m = drv.read(k)
            drv.write(m.tau_o + 2.0)
        drv._heartbeat.stop()
        for k in range(20, 60):
            sync(drv, k)
        time.sleep(0.6)  # beyond the heartbeat time the driver would have configured
        assert arm.states() == (State.OPERATION_ENABLED,) and not arm.comm_events
        expected = arm.cal.torque_from_raw(arm.cal.torque_raw(np.array([m.tau_o[0] + 2.0])))
        np.testing.assert_allclose(arm._tau, expected)
        assert not arm.holding.any() and not arm.free.any()
    finally:
        drv.close()
        arm.stop()


@pytest.mark.parametrize(
    "option, state", [(1, State.FAULT), (2, State.SWITCH_ON_DISABLED), (3, State.QUICK_STOP_ACTIVE)]
)
def test_the_reaction_is_the_configured_abort_connection_option(one_joint, option, state):
    arm, drv = rig(one_joint, q0=np.array([0.3]))
    try:
        m = drv.open()
        drv.network[3].sdo[0x6007].raw = option
        for k in range(1, 10):
            m = drv.read(k)
            drv.write(m.tau_o)
        for k in range(10, 14):
            sync(drv, k)
        assert arm.states() == (state,) and arm.comm_events[0].abort_option == option
        assert arm.holding.all()  # quick stop holds the motor; otherwise the brake (brake automation) does
    finally:
        drv.close()
        arm.stop()


# --- node guarding: a drive without a heartbeat consumer ------------------------------------------------------------


def test_a_drive_without_a_heartbeat_consumer_is_guarded_and_stops_within_its_life_time(two_link):
    """joint2's drive has no heartbeat consumer (heartbeat_consumer = false): the master writes 0x100C/0x100D
    instead of 0x1016 and sends it a guarding request every guard time; while they come (> 4 life times) the
    drive runs; once the master is gone (its periodic tasks stopped, no frame at all) that drive quick-stops
    after its life time (guard time x life time factor = 60 ms): EMCY 0x8130, QUICK STOP ACTIVE."""
    arm, drv = rig(two_link, consumers=[True, False], guard_time_s=0.02, life_time_factor=3)
    try:
        m = drv.open()
        guarded = arm.drives[1]
        node = guarded.node
        assert node.sdo[0x1016][1].raw == 0 and node.sdo[0x100C].raw == 20 and node.sdo[0x100D].raw == 3
        assert arm.drives[0].node.sdo[0x1016][1].raw != 0 and arm.drives[0].life_time_factor == 0
        assert wait_for(lambda: guarded.guard_last_wall is not None)  # the guarding requests are heard
        t_end = time.monotonic() + 0.3  # 5 life times with the master alive: no event
        k = 1
        while time.monotonic() < t_end:
            m = drv.read(k)
            drv.write(m.tau_o)
            k += 1
        assert not arm.comm_events and arm.states() == (State.OPERATION_ENABLED,) * 2
        for task in [drv._heartbeat, *drv._guarding]:  # the master dies: nothing more on the bus
            task.stop()
        gone = time.monotonic()
        assert wait_for(lambda: any(e.node_id == 4 for e in arm.comm_events), 2.0)
        ev = next(e for e in arm.comm_events if e.node_id == 4)
        assert ev.code == EMCY_HEARTBEAT and ev.after is State.QUICK_STOP_ACTIVE
        assert ev.silent_s > 0.06  # never before the life time
        print(
            f"guarded drive: life guarding event {ev.silent_s * 1e3:.1f} ms after the last request "
            f"(life time 60 ms), {(ev.wall - gone) * 1e3:.1f} ms after the master stopped"
        )
        assert ev.wall - gone < 0.06 + 0.5  # within the life time (plus the watchdog's tick, and a loaded machine)
        assert arm.states()[1] is State.QUICK_STOP_ACTIVE and arm.holding[1]
    finally:
        drv.close()
        arm.stop()


def test_node_guarding_keys_parse():
    from sea_hri.drivers.config import parse_drive_config

    doc = {
        "robot": "one_joint",
        "loop": {"period_s": 0.001},
        "driver": {"guard_time_s": 0.05, "life_time_factor": 4},
        "drives": [{"joint": "joint", "node_id": 3, "heartbeat_consumer": False}],
        "controller": {"kind": "pd", "trajectory": {"kind": "constant", "x_rad": [0.1]}},
    }
    cfg = parse_drive_config(doc).driver
    assert cfg.life_time_s == pytest.approx(0.2) and not cfg.drives[0].heartbeat_consumer
    doc["drives"][0]["heartbeat_consumer"] = "no"
    with pytest.raises(ConfigError, match="heartbeat_consumer"):
        parse_drive_config(doc)


# --- quick stop: the deceleration 0x6085 -----------------------------------------------------------------------------


@pytest.mark.parametrize("decel", [0.0, 40.0])
def test_the_quick_stop_decelerates_the_motor_at_0x6085(one_joint, decel):
    """8 N·m beyond the spring torque for 29 ms (the motor turns at ~4 rad/s), then the master's quick stop.
    With 0x6085 written (40 rad/s²) the motor velocity falls linearly at that rate to standstill and the motor is
    held there (measured: 4.06 rad/s to 0 in ~100 ms, |τ| <= 9.8 N·m); without it the hold acts at once
    (measured: stopped in ~4 ms with a torque peak of -76.6 N·m)."""
    arm, drv = rig(one_joint, q0=np.array([0.3]), quick_stop_deceleration_rad_per_s2=decel)
    try:
        m = drv.open()
        d = arm.drives[0]
        raw = int(ArmCalibration([JointCalibration()]).acceleration_raw(decel)[0]) if decel else 0
        assert d.qs_decel_raw == raw and d.sm.quick_stop_option == 6  # stays in QUICK STOP ACTIVE
        for k in range(1, 30):
            m = drv.read(k)
            drv.write(m.tau_o + 8.0)
        v, tau, states = [], [], []
        for k in range(30, 300):
            drv.read(k)
            drv.safe_stop()
            v.append(float(arm._plant().dtheta[0]))
            tau.append(float(arm._tau[0]))
            states.append(arm.states()[0])
        v, tau = np.array(v), np.array(tau)
        i = states.index(State.QUICK_STOP_ACTIVE)  # the first period of the quick stop
        assert states[-1] is State.QUICK_STOP_ACTIVE and arm.holding.all()
        v0 = v[i - 1]  # the velocity the quick stop found
        assert v0 > 3.0
        stopped = i + int(np.argmax(v[i:] <= 0.0))  # the motor first stands still (its velocity reaches 0)
        print(
            f"quick stop, 0x6085 for {decel:g} rad/s^2: {v0:.2f} rad/s to standstill in "
            f"{(stopped - i) * T * 1e3:.0f} ms, peak |tau| {np.abs(tau[i:]).max():.1f} N m"
        )
        if decel:
            assert (stopped - i) * T == pytest.approx(v0 / decel, rel=0.15)  # ~v0 / a
            mid = slice(i + 20, i + 80)  # on the ramp: slope = -a
            slope = np.polyfit(np.arange(mid.stop - mid.start) * T, v[mid], 1)[0]
            assert slope == pytest.approx(-decel, rel=0.05)
            assert np.abs(tau[i:]).max() < 15.0
        else:
            assert (stopped - i) * T < 0.01  # held at once
            assert np.abs(tau[i:]).max() > 50.0  # at the price of a torque peak
        assert np.abs(v[-50:]).max() < 1e-3  # held at standstill in the end
    finally:
        drv.close()
        arm.stop()


# --- FAULT: the power stage is off -----------------------------------------------------------------------------------


@pytest.mark.parametrize("brake", [True, False])
def test_a_fault_cuts_the_power_stage_and_only_a_configured_brake_holds(one_joint, brake):
    """FAULT turns the power stage off: without the brake (brake automation not written) the motor free-wheels
    and the link falls under gravity; with brake automation the brake holds the motor and the link stays."""
    q0 = np.array([0.5])
    arm, drv = rig(one_joint, q0=q0, brake_automation=brake)
    try:
        m = drv.open()
        for k in range(1, 20):
            m = drv.read(k)
            drv.write(m.tau_o)
        arm.inject_fault("joint", 0x2310)
        q_fault = m.q.copy()
        for k in range(20, 320):  # 0.3 s: the master keeps cycling, the drive stays in FAULT
            m = drv.read(k)
            drv.write(m.tau_o)
        assert arm.states() == (State.FAULT,)
        moved = abs(arm.plant.q[0] - q_fault[0])
        print(f"brake automation {brake}: link moved {moved * 1e3:.2f} mrad in 0.3 s of FAULT")
        if brake:
            assert arm.holding.all() and not arm.free.any()
            assert moved < 2e-3
        else:
            assert arm.free.all() and not arm.holding.any()
            assert moved > 0.05  # falls (the spring unloads through the free-wheeling ball screw)
    finally:
        drv.close()
        arm.stop()


# --- what the driver reads as a fault ---------------------------------------------------------------------------------


def test_an_emcy_is_a_fault_named_by_its_code_even_in_operation_enabled(one_joint):
    arm, drv = rig(one_joint, q0=np.array([0.3]))
    try:
        m = drv.open()
        drv.write(m.tau_o)
        assert drv.read(1) is not None and drv.health.faults == {}
        arm.drives[0].node.emcy.send(0x4310, 0x08)  # excess temperature, the drive still runs
        drv.write(m.tau_o)
        drv.read(2)
        assert arm.states() == (State.OPERATION_ENABLED,) and drv.health.faults == {"joint": 0x4310}
    finally:
        drv.close()
        arm.stop()


def test_a_potentiometer_at_its_adc_rail_is_a_fault(one_joint):
    """The emulated spring pot is wired with its zero at the 5 V rail (a shorted wiper): reads 65535."""
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration(spring_zero_V=5.0)]), channel=ch).start()
    cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), heartbeat_timeout_s=0.5)
    drv = CanopenDriver(cfg, lockstep=arm.lockstep_barrier)
    try:
        drv.open()
        assert drv.health.faults == {"joint": 0xFF10}
    finally:
        drv.close()
        arm.stop()


def test_the_warning_bit_is_reported_not_a_fault(one_joint):
    arm, drv = rig(one_joint, q0=np.array([0.3]))
    try:
        m = drv.open()
        arm.drives[0].sm.warning = True
        for k in range(1, 6):
            drv.write(m.tau_o)
            m = drv.read(k)
        assert drv.warnings == {"joint": 5} and drv.health.faults == {}
        assert "warning bit" in drv.health.detail
    finally:
        drv.close()
        arm.stop()


def test_a_drive_without_an_object_the_driver_configures_is_a_clear_error(one_joint, tmp_path):
    """The master's object dictionary of the drive lacks 0x2010 (a drive with its own brake management)."""
    import re

    from sea_hri.drivers.canopen.od import EDS_PATH

    text = EDS_PATH.read_text()
    text = re.sub(r"\[2010\]\n(?:[^\[]*\n)", "", text)  # the object's section
    text = re.sub(r"\n\d+=0x2010", "", text).replace("SupportedObjects=4\n", "SupportedObjects=3\n", 1)
    eds = tmp_path / "no_brake.eds"
    eds.write_text(text)
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    try:
        cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), heartbeat_timeout_s=0.5)
        with pytest.raises(DriverError, match="0x2010|8208|Brake") as err:
            CanopenDriver(cfg, eds=eds).open()
        assert err.value.node == 3 and "brake_automation = false" in str(err.value)
        drv = CanopenDriver(replace(cfg, brake_automation=False), eds=eds, lockstep=arm.lockstep_barrier)
        drv.open()  # without brake automation the same drive comes up
        drv.close()
        assert not arm.drives[0].brake_automation
    finally:
        arm.stop()


def test_wait_for_period_waits_for_the_emulator_and_times_out_without_syncs(one_joint):
    """``EmulatedArm.wait_for_period``: returns once the drive cycle reached the period, else a DriverError."""
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    try:
        t0 = time.monotonic()
        with pytest.raises(DriverError, match="period 3 not reached after 0.05 s"):
            arm.wait_for_period(3, timeout_s=0.05)  # nobody sends SYNC
        assert time.monotonic() - t0 < 5.0
        cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), period_s=0.002)
        drv = CanopenDriver(cfg, lockstep=arm.lockstep_barrier)
        try:
            drv.open()
            for k in range(1, 4):
                drv.write(drv.read(k).tau_o)
        finally:
            drv.close()
        arm.wait_for_period(3, timeout_s=10.0)
        assert arm.k >= 3
    finally:
        arm.stop()
