"""Jitter and overruns of the real-time loop on this machine, and the rate the emulated CANopen stack sustains.

Run: ``python benchmarks/bench_loop.py [--seconds S]``. Prints, for each setup, the wake-up
lateness (jitter = actual − scheduled cycle start) p50 / p99 / max, the compute time per cycle,
overruns and skipped periods (policy: skip to the next period, see sea_hri.drivers.rt.loop):

0. the machine's floor: a plain ``time.sleep``-until-deadline loop doing nothing, 1 kHz;
1. bare loop (a driver and controller that do nothing) at 1 kHz, real clock;
2. SimulatedDriver over the one-joint plant + motor PD stand-in at 1 kHz, real clock; then the same
   with a black box, written synchronously in the loop (``ring_records = 0``) and through the ring +
   writer thread (the default): the loop's compute time per cycle with each (``--only blackbox`` runs
   just this);
3. CANopen driver + emulated CiA 402 drive (same process, python-can virtual bus), real clock, at
   1000 / 500 / 200 / 100 Hz, with the watchdog relaxed (1 s) and the drive's heartbeat consumer time
   too (0.5 s: the drive shares the master's process and cores) so that the run is not stopped: the
   figure of merit is the number of cycles whose TPDOs did not arrive within 0.6 T ("incomplete";
   with the normal 1.5 T watchdog two in a row stop the robot);
4. the same CANopen stack on the virtual clock (lock-step, no sleeping): cycles per second it sustains;
5. the CANopen master at 1 kHz, real clock, with the emulated drive in its own process on python-can's
   ``udp_multicast`` bus (needs ``msgpack``; skipped without it): the drive no longer shares the GIL.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from sea_hri import Measurement, load_robot
from sea_hri.control.trajectory import Sinusoid
from sea_hri.drivers import (
    ArmCalibration,
    BlackBox,
    CanBusConfig,
    CanopenDriver,
    CanopenDriverConfig,
    DriveConfig,
    DriverHealth,
    DriverInfo,
    EmulatedArm,
    JointCalibration,
    LoopConfig,
    MotorPDController,
    RealTimeLoop,
    SafetyLimits,
    SafetySupervisor,
    SimulatedDriver,
    SimulatedDriverConfig,
    blackbox_fields,
)
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig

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


def limits(robot, **kw):
    return SafetyLimits.for_robot(robot, margin_rad=0.1, max_skipped_periods=10**9, **kw)


def report(name, res):
    s = res.stats.summary()
    print(
        f"{name:58s} cycles {s['cycles']:6d}  rate {s['achieved_rate_hz']:7.1f} Hz  "
        f"late p50/p99/max {s['late']['p50_us']:6.1f}/{s['late']['p99_us']:7.1f}/{s['late']['max_us']:8.1f} us  "
        f"compute p50/p99 {s['compute']['p50_us']:6.1f}/{s['compute']['p99_us']:7.1f} us  "
        f"overruns {s['overruns']:5d}  skipped {s['skipped_periods']:5d}"
        + (f"  STOP {res.reason.name}" if res.stopped else "")
    )
    return s


def canopen_stack(robot, period, clock, seconds, timeout=None, **lim):
    ch = f"bench-{next(_count)}"
    cal = ArmCalibration([JointCalibration()])
    arm = EmulatedArm(robot, [3], cal, channel=ch, period_s=period).start()
    drv = CanopenDriver(
        CanopenDriverConfig(
            CanBusConfig("virtual", ch),
            (DriveConfig("joint", 3),),
            period_s=period,
            tpdo_timeout_s=timeout,
            bus_lost_after_cycles=10**6,
            heartbeat_timeout_s=0.5,  # relaxed like the watchdog: the drive shares the process and its cores
        ),
        lockstep=arm.lockstep_barrier if clock == "virtual" else None,
    )
    # motor PD stand-in; softer below 500 Hz (kp = 200 with one period of latency needs >= 500 Hz)
    kp, kd = (200.0, 10.0) if period <= 2e-3 else (20.0, 1.0)
    ctrl = MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi), kp=kp, kd=kd)
    loop = RealTimeLoop(
        drv, ctrl, SafetySupervisor(limits(robot, **lim), period), LoopConfig(period_s=period, clock=clock)
    )
    t = time.perf_counter()
    res = loop.run(seconds)
    wall = time.perf_counter() - t
    arm.stop()
    return res, wall, drv


def bench_blackbox(robot, T, seconds, directory):
    """Setup 2 with a black box: synchronous ``os.write`` in the loop vs the ring + writer thread."""
    for ring in (0, 4096):
        plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
        drv = SimulatedDriver(
            plant,
            robot.joint_names,
            robot.sea.K,
            SimulatedDriverConfig(period_s=T),
            ArmCalibration([JointCalibration()]),
        )
        with BlackBox(os.path.join(directory, f"bb{ring}.bin"), blackbox_fields(1), ring_records=ring) as bb:
            res = RealTimeLoop(
                drv,
                MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi)),
                SafetySupervisor(limits(robot), T),
                LoopConfig(T),
                bb,
            ).run(seconds)
        name = "synchronous os.write" if ring == 0 else f"ring {ring} + writer thread"
        report(f"2b. + black box, {name}", res)
        print(f"   records {bb.records}, max ring fill {bb.max_fill}, dropped {bb.dropped}")
    fields = blackbox_fields(1)
    for ring in (0, 4096):  # the call itself, in the loop thread: 20000 records, one every 50 us
        with BlackBox(os.path.join(directory, f"w{ring}.bin"), fields, ring_records=ring) as bb:
            dt = np.empty(20000)
            for i in range(dt.size):
                bb.set("k", i)
                t = time.perf_counter()
                bb.write()
                dt[i] = time.perf_counter() - t
                while time.perf_counter() - t < 50e-6:
                    pass
        name = "synchronous os.write" if ring == 0 else f"ring {ring} + writer thread"
        print(
            f"   BlackBox.write() {name:28s} p50/p99/max {np.percentile(dt, 50) * 1e6:6.1f}/"
            f"{np.percentile(dt, 99) * 1e6:6.1f}/{dt.max() * 1e6:7.1f} us  dropped {bb.dropped}"
        )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--only", choices=("blackbox",), default=None, help="run one setup only")
    ap.add_argument(
        "--fifo",
        type=int,
        default=None,
        metavar="PRIO",
        help="run the whole process (every thread) under SCHED_FIFO PRIO (needs CAP_SYS_NICE)",
    )
    a = ap.parse_args()
    if a.fifo is not None:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo))  # threads created later inherit it
    T = 1e-3
    robot = load_robot("one_joint")
    print(
        f"real-time loop, {a.seconds:.1f} s per setup, time.perf_counter, "
        f"sleep + {LoopConfig().spin_s * 1e6:.0f} us spin; "
        f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} (other processes compete for the cores); "
        f"scheduling {'SCHED_FIFO ' + str(a.fifo) if a.fifo is not None else 'SCHED_OTHER'}"
    )
    if a.only == "blackbox":
        with tempfile.TemporaryDirectory() as d:
            bench_blackbox(robot, T, a.seconds, d)
        return 0
    late = []
    t0 = time.perf_counter()
    for k in range(1, int(a.seconds / T) + 1):
        d = t0 + k * T
        r = d - time.perf_counter()
        if r > 0:
            time.sleep(r)
        late.append(time.perf_counter() - d)
    late = np.array(late) * 1e6
    print(
        f"{'0. plain sleep-until-deadline loop, no work, 1 kHz':58s} late p50/p99/max {np.percentile(late, 50):6.1f}/"
        f"{np.percentile(late, 99):7.1f}/{late.max():8.1f} us"
    )
    s1 = report(
        "1. bare loop, 1 kHz",
        RealTimeLoop(NullDriver(T), NullController(), SafetySupervisor(limits(robot), T), LoopConfig(T)).run(a.seconds),
    )
    print(f"   every real-clock run: {s1['hygiene']}")
    plant = ElasticJointPlant(robot, PlantConfig(control_dt_s=T))
    drv = SimulatedDriver(
        plant, robot.joint_names, robot.sea.K, SimulatedDriverConfig(period_s=T), ArmCalibration([JointCalibration()])
    )
    report(
        "2. SimulatedDriver + plant + PD, 1 kHz",
        RealTimeLoop(
            drv,
            MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi)),
            SafetySupervisor(limits(robot), T),
            LoopConfig(T),
        ).run(a.seconds),
    )
    with tempfile.TemporaryDirectory() as d:
        bench_blackbox(robot, T, a.seconds, d)
    for period in (1e-3, 2e-3, 5e-3, 10e-3):
        res, wall, drv = canopen_stack(robot, period, "real", a.seconds, max_age_s=1.0)
        report(f"3. CANopen + emulated CiA 402 drive + PD, {1 / period:.0f} Hz", res)
        print(
            f"   incomplete cycles (TPDOs later than 0.6 T) {drv.stats.incomplete} of {drv.stats.cycles}, "
            f"late frames discarded {drv.stats.late_frames}"
        )
    res, wall, drv = canopen_stack(robot, T, "virtual", a.seconds, timeout=0.05)
    print(
        f"4. CANopen + emulated drive, virtual clock (lock-step): {res.stats.cycles} cycles in {wall:.2f} s wall "
        f"= {res.stats.cycles / wall:.0f} cycles/s sustained ({res.stats.cycles / wall * T:.2f} x real time at 1 kHz)"
    )
    try:
        import msgpack  # noqa: F401  # only probes whether the optional udp_multicast dependency is installed
    except ImportError:
        print("5. skipped: python-can's udp_multicast interface needs msgpack (pip install msgpack)")
        return 0
    group = "239.74.163.7"
    emu = subprocess.Popen(
        [
            sys.executable,
            "-W",
            "ignore::RuntimeWarning",
            "-m",
            "sea_hri.drivers.emulation.emulated_drive",
            "--robot",
            "one_joint",
            "--nodes",
            "3",
            "--interface",
            "udp_multicast",
            "--channel",
            group,
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert emu.stdout.readline().strip() == "ready"
        drv = CanopenDriver(
            CanopenDriverConfig(
                CanBusConfig("udp_multicast", group),
                (DriveConfig("joint", 3),),
                period_s=T,
                bus_lost_after_cycles=10**6,
                heartbeat_timeout_s=0.5,
            )
        )
        ctrl = MotorPDController(robot, Sinusoid(0.0, 0.28, math.pi))
        res = RealTimeLoop(drv, ctrl, SafetySupervisor(limits(robot, max_age_s=1.0), T), LoopConfig(T)).run(a.seconds)
        report("5. CANopen master 1 kHz, emulated drive in another process (UDP)", res)
        print(
            f"   incomplete cycles {drv.stats.incomplete} of {drv.stats.cycles}, "
            f"late frames discarded {drv.stats.late_frames}"
        )
    finally:
        emu.terminate()
        emu.wait(10)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
