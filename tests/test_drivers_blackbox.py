"""Crash-safe log: round trip, and nothing lost when the loop process is killed with SIGKILL."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.drivers import BlackBox, read_blackbox

CHILD = r"""
import math, os, signal, sys
import numpy as np
from sea_hri import load_robot
from sea_hri.drivers import *
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.control.trajectory import Sinusoid
path, mode = sys.argv[1], sys.argv[2]
robot = load_robot("one_joint")
T = 1e-3
plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
drv = SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(T))
bb = BlackBox(path, blackbox_fields(1), {"mode": mode})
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


def run_child(path, mode):
    return subprocess.Popen([sys.executable, "-c", CHILD, str(path), mode], stdout=subprocess.PIPE, text=True)


def test_sigkill_inside_the_loop_loses_no_cycle(tmp_path):
    p = tmp_path / "self.bin"
    proc = run_child(p, "self")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    log = read_blackbox(p)
    # cycles 0..300 were written before the kill (cycle 300's record precedes its on_cycle callback)
    assert log.records == 301 and log.partial_bytes == 0
    np.testing.assert_array_equal(log["k"][:, 0], np.arange(301))
    assert np.isfinite(log["tau_out"]).all()


def test_sigkill_from_outside_loses_no_cycle(tmp_path):
    p = tmp_path / "ext.bin"
    proc = run_child(p, "real")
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
