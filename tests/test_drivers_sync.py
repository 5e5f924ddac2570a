"""SYNC from python-can's periodic task (real time) against SYNC stepped by the loop (lock-step harness)."""

import math
import time
import uuid

import pytest

import sea_hri.drivers.canopen.driver as driver_mod
from sea_hri.core.errors import ConfigError
from sea_hri.drivers import (
    ArmCalibration,
    CanBusConfig,
    CanopenDriver,
    CanopenDriverConfig,
    DriveConfig,
    EmulatedArm,
    JointCalibration,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
)

P = 0.01  # 100 Hz: the emulated stack in Python keeps it on a shared machine (1 kHz it does not, reliably)


class Still:
    m = 1

    def evaluate(self, t):
        return [0.0], [0.0], [0.0]


def run_with_a_stall(robot, producer, stall_s=0.03, k_stall=20):
    """A real-clock run of 0.5 s whose loop thread stalls ``stall_s`` once (on_cycle sleeps)."""
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(robot, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    cfg = CanopenDriverConfig(
        CanBusConfig("virtual", ch),
        (DriveConfig("joint", 3),),
        period_s=P,
        heartbeat_timeout_s=0.5,
        sync_producer=producer,
    )
    drv = CanopenDriver(cfg)
    # a protocol test, not a watchdog test: no limit on skipped periods or sample age decides it
    sup = SafetySupervisor(SafetyLimits.for_robot(robot, margin_rad=0.1, max_skipped_periods=10**6, max_age_s=1.0), P)
    ctrl = MotorPDController(robot, Still(), kp=20.0, kd=1.0)

    def on_cycle(k, m, out):
        if k == k_stall:
            time.sleep(stall_s)

    try:
        res = RealTimeLoop(drv, ctrl, sup, LoopConfig(P), on_cycle=on_cycle).run(0.5)
        arm.wait_for_period(drv.last_sync_k)  # the emulator's thread takes every SYNC sent
    finally:
        arm.stop()
    assert arm.exception is None
    return res, arm, drv


@pytest.mark.parametrize("echo", [False, True])
def test_periodic_sync_goes_on_while_the_loop_stalls(one_joint, monkeypatch, echo):
    """python-can's task sends one SYNC per period on its own schedule: a 30 ms stall of the loop thread leaves
    no gap in the SYNC counters (the drive saw every period), and the drive is at the last SYNC's period.
    ``echo``: the master learns each SYNC from its own frame heard back (the socketcan path, here on the
    virtual bus), else from the task's callback before each SYNC."""
    if echo:
        monkeypatch.setattr(driver_mod, "OWN_ECHO", ("virtual",))
    res, arm, drv = run_with_a_stall(one_joint, "periodic")
    assert drv._own_echo is echo
    assert drv.periodic_sync and res.stats.skipped_periods >= 2  # the loop did skip periods
    assert arm.sync_count == arm.k + 1  # one SYNC for every period, none skipped
    assert arm.k == drv.last_sync_k
    assert arm.drives[0].node.sdo[0x1019].raw == 240  # the SYNC carries a counter: 0x1019 written


def test_loop_stepped_sync_skips_the_periods_the_loop_skips(one_joint):
    """The same stall with SYNC sent by the loop: the skipped periods have no SYNC (the counter jumps), which is
    what the periodic task is for."""
    res, arm, drv = run_with_a_stall(one_joint, "loop")
    assert not drv.periodic_sync and res.stats.skipped_periods >= 2
    assert arm.k + 1 - arm.sync_count >= 2  # periods without a SYNC
    assert arm.k == drv.last_sync_k


def test_a_lockstep_driver_steps_sync_itself(one_joint):
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), heartbeat_timeout_s=0.5)
    drv = CanopenDriver(cfg, lockstep=arm.lockstep_barrier)
    try:
        assert cfg.sync_producer == "periodic" and not drv.periodic_sync
        drv.open()
        for k in range(1, 6):
            drv.read(k)
        drv.read(9)  # periods 6..8 skipped: no SYNC for them
        assert arm.sync_count == 7 and arm.k == 9
    finally:
        drv.close()
        arm.stop()


def test_bad_sync_producer_is_named():
    with pytest.raises(ConfigError, match="sync_producer"):
        CanopenDriverConfig(CanBusConfig(), (DriveConfig("joint", 3),), sync_producer="thread")


def test_the_periodic_sync_counter_runs_1_to_240(one_joint):
    """Direct reads (no loop) over more than 240 periods: the task's counters wrap at 0x1019 = 240 without a gap."""
    ch = f"test-{uuid.uuid4().hex[:8]}"
    arm = EmulatedArm(one_joint, [3], ArmCalibration([JointCalibration()]), channel=ch).start()
    cfg = CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), period_s=0.002)
    drv = CanopenDriver(cfg)
    try:
        m = drv.open()
        k = 0
        while drv.last_sync_k < 300:
            k = drv.last_sync_k + 1
            m = drv.read(k) or m
            drv.write(m.tau_o)
    finally:
        drv.close()
        # the emulator's thread may still be behind the SYNCs on the bus (a loaded machine: CI once stopped it
        # two short); let it take every SYNC sent before stopping it
        arm.wait_for_period(drv.last_sync_k)
        arm.stop()
    assert arm.sync_count == arm.k + 1 and arm.k == drv.last_sync_k > 300
    assert math.isfinite(m.q[0])


def test_the_drive_config_sets_the_sync_producer(tmp_path):
    from sea_hri.drivers.config import parse_drive_config

    doc = {
        "robot": "one_joint",
        "bus": {"interface": "virtual"},
        "driver": {"sync_producer": "loop"},
        "controller": {"kind": "pd", "trajectory": {"kind": "constant", "x_rad": [0.0]}},
        "drives": [{"joint": "joint", "node_id": 3}],
    }
    assert parse_drive_config(doc, tmp_path / "x.toml").driver.sync_producer == "loop"
    doc["driver"]["sync_producer"] = "bcm"
    with pytest.raises(ConfigError, match="driver.sync_producer"):
        parse_drive_config(doc, tmp_path / "x.toml")
