"""Real-time loop: absolute-time scheduling, jitter measurement, overrun/skip policy, virtual clock."""

import math
import os
import time

import numpy as np
import pytest

from sea_hri import Measurement, load_robot
from sea_hri.control.trajectory import Sinusoid
from sea_hri.core.errors import ConfigError, SafetyStop
from sea_hri.drivers import (
    BlackBox,
    DriverHealth,
    DriverInfo,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
    SimulatedDriver,
    SimulatedDriverConfig,
    StopReason,
    blackbox_fields,
    read_blackbox,
)
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig


@pytest.fixture(scope="module")
def robot():
    return load_robot("one_joint")


class FakeDriver:
    """Constant measurement; ``read`` sleeps ``delays[k]`` seconds (an overrunning cycle)."""

    def __init__(self, period, delays=None):
        self.info = DriverInfo(("joint",), ("q",), period_s=period)
        self.health = DriverHealth()
        self.delays = delays or {}
        self.reads = []
        self.stopped = 0
        z = np.zeros(1)
        self.z = z

    def open(self):
        return Measurement(0.0, self.z, self.z, self.z, self.z, None, self.z)

    def read(self, k):
        self.reads.append((k, time.perf_counter()))
        if len(self.reads) in self.delays:  # delay the n-th read (whatever its k)
            time.sleep(self.delays[len(self.reads)])
        return Measurement(k * self.info.period_s, self.z, self.z, self.z, self.z, None, self.z)

    def write(self, tau):
        pass

    def safe_stop(self):
        self.stopped += 1

    def close(self):
        pass


class Zero:
    def reset(self, m):
        pass

    def step(self, m):
        return np.zeros(1)


def sup(period, **kw):
    return SafetySupervisor(
        SafetyLimits(np.array([-1.0]), np.array([1.0]), np.array([5.0]), np.array([10.0]), np.array([1e4]), **kw),
        period,
    )


def test_real_clock_absolute_schedule():
    T = 2e-3
    drv = FakeDriver(T)
    res = RealTimeLoop(drv, Zero(), sup(T, max_skipped_periods=10**6), LoopConfig(T)).run(0.2)
    st = res.stats
    # every period is either run or counted as skipped: nothing silently absorbed
    assert st.cycles + st.skipped_periods == 101
    assert np.all(st.late_s >= 0) and np.isfinite(st.summary()["late"]["p99_us"])
    for k, t in drv.reads:
        assert t >= st.t0 + k * T  # never early: cycle k starts at or after t0 + kT
    assert not res.stopped and res.safety_stop is None


def test_overrun_is_counted_and_skips_to_the_next_period():
    T = 5e-3
    drv = FakeDriver(T, delays={20: 2.5 * T})
    res = RealTimeLoop(drv, Zero(), sup(T, max_skipped_periods=5), LoopConfig(T)).run(0.2)
    ks = [k for k, _ in drv.reads]
    k20 = ks[19]
    assert res.stats.overruns >= 1 and res.stats.skipped_periods >= 2
    assert ks[20] >= k20 + 3  # that cycle ended after t0 + (k + 2.5) T: k+1, k+2 skipped
    t_next = drv.reads[20][1]
    assert t_next >= res.stats.t0 + ks[20] * T  # and the next one starts on its own period boundary
    assert not res.stopped


def test_too_many_skipped_periods_stop_the_robot():
    T = 5e-3
    drv = FakeDriver(T, delays={10: 4.2 * T})
    res = RealTimeLoop(drv, Zero(), sup(T, max_skipped_periods=2), LoopConfig(T)).run(0.2)
    assert res.stopped and res.reason is StopReason.LOOP_OVERRUN and drv.stopped > 0


def test_controller_exception_stops():
    class Boom(Zero):
        def step(self, m):
            if m.t > 0.01:
                raise RuntimeError("boom")
            return np.zeros(1)

    T = 1e-3
    drv = FakeDriver(T)
    res = RealTimeLoop(drv, Boom(), sup(T), LoopConfig(T, clock="virtual")).run(0.1)
    assert res.reason is StopReason.CONTROLLER_ERROR and "boom" in res.detail and drv.stopped > 0
    stop = res.safety_stop  # the stop as an exception: reason, cycle, and the controller's error as its cause
    assert isinstance(stop, SafetyStop) and stop.reason == "CONTROLLER_ERROR" and stop.cycle == res.stop_cycle
    assert isinstance(stop.__cause__, RuntimeError)
    with pytest.raises(SafetyStop):
        res.raise_for_stop()


def test_virtual_clock_is_deterministic_and_logged(robot, tmp_path):
    def run(path):
        T = 1e-3
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
        drv = SimulatedDriver(
            plant,
            robot.joint_names,
            robot.sea.K,
            SimulatedDriverConfig(T, noise_q_rad=1e-3, drop_probability=0.01, seed=5),
        )
        bb = BlackBox(path, blackbox_fields(1), fsync_period_s=0)
        res = RealTimeLoop(
            drv,
            MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi)),
            SafetySupervisor(SafetyLimits.for_robot(robot), T),
            LoopConfig(T, clock="virtual"),
            bb,
        ).run(0.5)
        bb.close()
        return res, read_blackbox(path)

    r1, l1 = run(tmp_path / "a.bin")
    r2, l2 = run(tmp_path / "b.bin")
    assert l1.records == 501 and not r1.stopped
    np.testing.assert_array_equal(l1["k"][:, 0], np.arange(501))
    np.testing.assert_array_equal(l1["tau_out"], l2["tau_out"])
    assert np.isnan(l1["q"][:, 0]).sum() == (l1["fresh"][:, 0] == 0).sum() > 0  # dropped frames logged as NaN
    assert r1.stats.late_s.size == 0


def test_fifo_scheduling_is_applied_or_reported():
    T = 2e-3
    before = os.sched_getscheduler(0)
    res = RealTimeLoop(FakeDriver(T), Zero(), sup(T, max_skipped_periods=10**6), LoopConfig(T, rt_priority=10)).run(
        0.05
    )
    assert res.stats.scheduling == "SCHED_FIFO 10" or res.stats.scheduling.startswith(
        "SCHED_OTHER (SCHED_FIFO 10 refused"
    )
    assert os.sched_getscheduler(0) == before  # restored after the run


def test_loop_config_validation():
    with pytest.raises(ConfigError, match="clock"):
        LoopConfig(clock="wall")
    with pytest.raises(ConfigError, match="period_s"):
        LoopConfig(period_s=0)
    with pytest.raises(ConfigError, match="rt_priority"):
        LoopConfig(rt_priority=150)


def test_driver_exception_is_a_stop_not_a_crash():
    class Broken(FakeDriver):
        def read(self, k):
            if k == 5:
                raise OSError("adapter unplugged")
            return super().read(k)

    T = 1e-3
    drv = Broken(T)
    res = RealTimeLoop(drv, Zero(), sup(T), LoopConfig(T, clock="virtual")).run(0.05)
    assert res.reason is StopReason.DRIVER_ERROR and "unplugged" in res.detail and res.stop_cycle == 5
    assert drv.stopped > 0


def test_real_clock_runs_with_the_gc_frozen_and_reports_what_was_granted():
    import gc

    T = 2e-3
    seen = []

    class Probe(FakeDriver):
        def read(self, k):
            seen.append(gc.isenabled())
            return super().read(k)

    res = RealTimeLoop(Probe(T), Zero(), sup(T, max_skipped_periods=10**6), LoopConfig(T, cpus=(0,))).run(0.02)
    h = res.stats.hygiene
    assert seen and not any(seen) and gc.isenabled()  # disabled in the cycles, enabled again after
    assert h.startswith("gc frozen") and ("mlockall granted" in h or "mlockall refused" in h)
    assert "affinity CPUs [0]" in h or "affinity refused" in h
    assert res.stats.summary()["hygiene"] == h
    with pytest.raises(ConfigError, match="cpus"):
        LoopConfig(T, cpus=(-1,))
