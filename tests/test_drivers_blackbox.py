"""Black box: round trip, ring buffer + writer thread (full ring counted, flushed on stop/exception), SIGKILL."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sea_hri import load_robot
from sea_hri.control.trajectory import Sinusoid
from sea_hri.core.errors import ConfigError
from sea_hri.drivers import (
    BlackBox,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
    SimulatedDriver,
    SimulatedDriverConfig,
    blackbox_fields,
    read_blackbox,
)
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig


def _one_joint_rig():
    """The one-joint arm on a SimulatedDriver at 1 kHz: ``(robot, T [s], driver)``."""
    robot = load_robot("one_joint")
    T = 1e-3
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    return robot, T, SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(T))


CHILD = r"""
import math, os, signal, sys
import numpy as np
from sea_hri import load_robot
from sea_hri.drivers import *
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.control.trajectory import Sinusoid
path, mode, ring = sys.argv[1], sys.argv[2], int(sys.argv[3])
robot = load_robot("one_joint")
T = 1e-3
plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
drv = SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(T))
bb = BlackBox(path, blackbox_fields(1), {"mode": mode}, ring_records=ring)
def on_cycle(k, m, out):
    if mode == "self" and k == 300:
        os.kill(os.getpid(), signal.SIGKILL)
    sys.stdout.write(f"{k}\n"); sys.stdout.flush()
sup = SafetySupervisor(SafetyLimits.for_robot(robot, max_skipped_periods=10**6), T)
RealTimeLoop(drv, MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi)), sup,
             LoopConfig(T, clock="virtual" if mode == "self" else "real"), bb, on_cycle).run(60.0)
"""


def test_round_trip(tmp_path):
    p = tmp_path / "bb.bin"
    with BlackBox(p, [("k", 1), ("q", 3)], {"robot": "x"}, fsync_period_s=0.01) as bb:
        for k in range(10):
            bb.set("k", k)
            bb.set("q", [k, -k, 0.5])
            bb.write()
    log = read_blackbox(p)
    assert log.records == 10 and log.partial_bytes == 0 and log.meta == {"robot": "x"}
    np.testing.assert_array_equal(log["q"][:, 1], -np.arange(10))
    with open(p, "ab") as f:  # a torn last record is ignored and reported
        f.write(b"\x00" * 5)
    log = read_blackbox(p)
    assert log.records == 10 and log.partial_bytes == 5
    with pytest.raises(ConfigError):
        BlackBox(tmp_path / "x", [("a", 1), ("a", 2)])


def run_child(path, mode, ring=0):
    return subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), mode, str(ring)], stdout=subprocess.PIPE, text=True
    )


def test_sigkill_inside_the_loop_loses_no_cycle_when_synchronous(tmp_path):
    p = tmp_path / "self.bin"
    proc = run_child(p, "self", ring=0)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    log = read_blackbox(p)
    # cycles 0..300 were written before the kill (cycle 300's record precedes its on_cycle callback)
    assert log.records == 301 and log.partial_bytes == 0
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(301))
    assert np.isfinite(log["tau_out"]).all()


def test_sigkill_with_the_ring_leaves_a_gap_free_prefix(tmp_path):
    # the ring's price: SIGKILL loses what the writer had not drained yet (at most the ring), never a middle record
    p = tmp_path / "ring.bin"
    proc = run_child(p, "self", ring=64)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    log = read_blackbox(p)
    assert log.partial_bytes == 0 and 301 - 64 <= log.records <= 301
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(log.records))


def test_sigkill_from_outside_loses_no_cycle(tmp_path):
    p = tmp_path / "ext.bin"
    proc = run_child(p, "real", ring=0)
    last = -1
    t_end = time.monotonic() + 60
    while last < 400 and time.monotonic() < t_end:
        line = proc.stdout.readline()
        if not line:
            break
        last = int(line)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    assert last >= 400
    log = read_blackbox(p)
    ks = log["k"][:, 0]
    # every cycle the child reported (it prints after writing the record) is in the log, none missing in between
    assert log.records >= last + 1 - (log["skipped"][:, 0].sum())
    assert ks[-1] >= last and log.partial_bytes == 0
    np.testing.assert_array_equal(np.diff(ks), 1 + log["skipped"][1:, 0])


def fill(bb, k):
    bb.set("k", k)
    bb.set("q", [k, 2 * k, 3 * k])
    bb.write()


def test_ring_is_written_by_the_thread_and_flushed_at_close(tmp_path):
    p = tmp_path / "ring.bin"
    bb = BlackBox(p, [("k", 1), ("q", 3)], ring_records=16, drain_period_s=0.001)
    for k in range(10):
        fill(bb, k)
    t_end = time.monotonic() + 30
    while bb.pending and time.monotonic() < t_end:  # the writer thread drains without close()
        time.sleep(0.001)
    assert bb.pending == 0 and read_blackbox(p).records == 10
    for k in range(10, 40):  # wraps the 16-slot ring
        fill(bb, k)
        time.sleep(0.0005 if k % 4 == 0 else 0.0)
    bb.close()
    log = read_blackbox(p)
    assert bb.dropped == 0 and log.records == 40
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(40))
    np.testing.assert_array_equal(log["q"][:, 2], 3 * np.arange(40))


def test_full_ring_drops_and_counts_without_blocking(tmp_path):
    p = tmp_path / "full.bin"
    bb = BlackBox(p, [("k", 1), ("q", 3)], ring_records=8, drain_period_s=1e3)  # the writer never wakes
    for k in range(20):  # a write() that waited for the writer would never return here
        fill(bb, k)
    assert bb.dropped == 12 and bb.max_fill == 8 and bb.records == 8
    bb.close()
    log = read_blackbox(p)
    assert log.records == 8  # the first 8 were kept, the rest counted
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(8))
    with pytest.raises(ConfigError, match="ring_records"):
        BlackBox(tmp_path / "y", [("a", 1)], ring_records=-1)


class Boom(Exception):
    pass


def test_controller_exception_mid_run_loses_nothing(tmp_path):
    """The controller raises at cycle 300 of a loop run; the writer thread never drains on its own (drain period
    1000 s), so every record in the file got there by the flush of close()."""
    robot, T, drv = _one_joint_rig()
    ctl = MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi))
    step = ctl.step
    calls = []

    def failing(m):
        calls.append(1)
        if len(calls) == 300:
            raise Boom("controller fails at cycle 300")
        return step(m)

    ctl.step = failing
    p = tmp_path / "exc.bin"
    bb = BlackBox(p, blackbox_fields(1), ring_records=4096, drain_period_s=1e3)
    sup = SafetySupervisor(SafetyLimits.for_robot(robot), T)
    cfg = LoopConfig(T, clock="virtual", linger_after_stop_s=0.01)
    try:
        result = RealTimeLoop(drv, ctl, sup, cfg, bb).run(5.0)
    finally:
        assert read_blackbox(p).records == 0  # nothing reached the file during the run
        bb.close()
    assert result.stopped and result.reason.name == "CONTROLLER_ERROR"
    log = read_blackbox(p)
    assert log.records == result.stats.cycles == bb.records and bb.dropped == 0
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(log.records))
    assert log["stopped"][-1, 0] == 1 and log["stopped"][298, 0] == 0


def test_exception_escaping_the_loop_is_flushed(tmp_path):
    """An exception out of the loop (here: the on_cycle callback) still leaves every record in the file."""
    robot, T, drv = _one_joint_rig()
    p = tmp_path / "esc.bin"

    def on_cycle(k, m, out):
        if k == 123:
            raise Boom("callback")

    with pytest.raises(Boom):
        with BlackBox(p, blackbox_fields(1), ring_records=4096, drain_period_s=1e3) as bb:
            sup = SafetySupervisor(SafetyLimits.for_robot(robot), T)
            RealTimeLoop(
                drv,
                MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi)),
                sup,
                LoopConfig(T, clock="virtual"),
                bb,
                on_cycle,
            ).run(5.0)
    log = read_blackbox(p)
    assert log.records == 124  # cycles 0..123: cycle 123's record precedes its callback
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(124))
