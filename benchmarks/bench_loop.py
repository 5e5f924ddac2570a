"""Jitter and overruns of the real-time loop on this machine, and the rate the emulated CANopen stack sustains.

Run: ``python benchmarks/bench_loop.py [--seconds S]``. Prints, for each setup, the wake-up
lateness (jitter = actual − scheduled cycle start) p50 / p99 / max, the compute time per cycle,
overruns and skipped periods (policy: skip to the next period, see sea_hri.drivers.loop):

1. bare loop (a driver and controller that do nothing) at 1 kHz, real clock;
2. SimulatedDriver over the one-joint plant + motor PD stand-in at 1 kHz, real clock;
3. CANopen driver + emulated CiA 402 drive (same process, python-can virtual bus) at 1 kHz and
   at 500 Hz, real clock;
4. the same CANopen stack on the virtual clock (lock-step, no sleeping): cycles per second it sustains.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

import numpy as np

from sea_hri import Measurement, load_robot
from sea_hri.drivers import (ArmCalibration, CanBusConfig, CanopenDriver, CanopenDriverConfig, DriveConfig,
                             DriverHealth, DriverInfo, EmulatedArm, JointCalibration, LoopConfig, MotorPDController,
                             RealTimeLoop, SafetyLimits, SafetySupervisor, SimulatedDriver, SimulatedDriverConfig)
from sea_hri.plant import ElasticJointPlant, PlantConfig
from sea_hri.trajectory import Sinusoid

_count = itertools.count()


class NullDriver:
    """Returns the same measurement every cycle; costs nothing."""

    def __init__(self, period_s: float) -> None:
        self.info = DriverInfo(("joint",), ("q",), period_s=period_s)
        self.health = DriverHealth()
        z = np.zeros(1)
        self.m = Measurement(0.0, z, z, z, z, None, z)

    def open(self):
        return self.m

    def read(self, k):
        return Measurement(k * self.info.period_s, self.m.q, self.m.dq, self.m.theta, self.m.dtheta, None, self.m.tau_o)

    def write(self, tau):
        pass

    def safe_stop(self):
        pass

    def close(self):
        pass


class NullController:
    def reset(self, m):
        pass

    def step(self, m):
        return np.zeros(1)


def limits(robot):
    return SafetyLimits.for_robot(robot, margin_rad=0.1, max_skipped_periods=10**9)


def report(name, res):
    s = res.stats.summary()
    print(f"{name:58s} cycles {s['cycles']:6d}  rate {s['achieved_rate_hz']:7.1f} Hz  "
          f"late p50/p99/max {s['late']['p50_us']:6.1f}/{s['late']['p99_us']:7.1f}/{s['late']['max_us']:8.1f} us  "
          f"compute p50/p99 {s['compute']['p50_us']:6.1f}/{s['compute']['p99_us']:7.1f} us  "
          f"overruns {s['overruns']:5d}  skipped {s['skipped_periods']:5d}"
          + (f"  STOP {res.reason.name}" if res.stopped else ""))
    return s


def canopen_stack(robot, period, clock, seconds, timeout=None):
    ch = f"bench-{next(_count)}"
    cal = ArmCalibration([JointCalibration()])
    arm = EmulatedArm(robot, [3], cal, channel=ch, period_s=period).start()
    drv = CanopenDriver(CanopenDriverConfig(CanBusConfig("virtual", ch), (DriveConfig("joint", 3),), period_s=period,
                                            tpdo_timeout_s=timeout))
    ctrl = MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi))
    loop = RealTimeLoop(drv, ctrl, SafetySupervisor(limits(robot), period), LoopConfig(period_s=period, clock=clock))
    t = time.perf_counter()
    res = loop.run(seconds)
    wall = time.perf_counter() - t
    arm.stop()
    return res, wall, arm


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=3.0)
    a = ap.parse_args()
    T = 1e-3
    robot = load_robot("one_joint")
    print(f"real-time loop, {a.seconds:.1f} s per setup, time.perf_counter, sleep + {LoopConfig().spin_s * 1e6:.0f} us spin")
    report("1. bare loop, 1 kHz", RealTimeLoop(NullDriver(T), NullController(),
                                              SafetySupervisor(limits(robot), T), LoopConfig(T)).run(a.seconds))
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    drv = SimulatedDriver(plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(period_s=T),
                          ArmCalibration([JointCalibration()]))
    report("2. SimulatedDriver + plant + PD, 1 kHz", RealTimeLoop(
        drv, MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi)), SafetySupervisor(limits(robot), T),
        LoopConfig(T)).run(a.seconds))
    for period in (1e-3, 2e-3):
        res, wall, arm = canopen_stack(robot, period, "real", a.seconds)
        report(f"3. CANopen + emulated CiA 402 drive + PD, {1 / period:.0f} Hz", res)
    res, wall, arm = canopen_stack(robot, T, "virtual", a.seconds, timeout=0.05)
    print(f"4. CANopen + emulated drive, virtual clock (lock-step): {res.stats.cycles} cycles in {wall:.2f} s wall "
          f"= {res.stats.cycles / wall:.0f} cycles/s sustained ({res.stats.cycles / wall * T:.2f} x real time at 1 kHz)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
