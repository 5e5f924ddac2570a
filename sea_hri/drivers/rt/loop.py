"""Fixed-period real-time loop: driver → supervisor → controller → supervisor → driver, every T.

Scheduling is on absolute time: cycle ``k`` starts at ``t_0 + k T`` (``time.perf_counter``,
CLOCK_MONOTONIC on Linux), reached by ``time.sleep`` until ``spin_s`` before the deadline and a
busy-wait for the rest, so sleeping errors never accumulate. The loop measures, per cycle, its
wake-up lateness (jitter: actual start − scheduled start) and its compute time (read + control +
write + log).

Late-cycle policy ("skip"): a cycle whose work ends after the start of the next period is an
**overrun**, and so is a wake-up after the start of the following period (the process was
preempted). The loop never runs a cycle late to catch up: it resynchronises to the next period
boundary still in the future (or, after a late wake-up, to the period it woke in) and counts the
periods in between as **skipped** (on CANopen no SYNC
is sent for them; the drives hold their last torque over the gap and the emulated physics runs
through it). Overruns and skipped periods are counted and reported; more than
``SafetyLimits.max_skipped_periods`` skipped in a row stops the robot (``LOOP_OVERRUN``).

With the real clock the loop sets ``sys.setswitchinterval(switch_interval_s)`` (default 50 µs,
restored at the end): the GIL is otherwise handed between threads only every 5 ms, and the bus
threads of python-can / canopen (and an in-process emulated drive) would see the loop thread's
frames up to 5 ms late.

``rt_priority = N`` runs the loop thread under ``SCHED_FIFO`` priority N (Linux, needs
CAP_SYS_NICE; threads it creates afterwards, such as the CAN notifier started by
``driver.open()``, inherit it; the kernel's RT throttling keeps 5 % of each core for others).
Whether it was applied is reported in :attr:`LoopStats.scheduling`. With the real clock the
cycles also run inside :class:`~sea_hri.drivers.rt.hygiene.Hygiene` (garbage collector frozen and
disabled, ``mlockall`` tried, CPU affinity when ``cpus`` is given); what was granted is in
:attr:`LoopStats.hygiene`.

``clock = "virtual"`` runs the same cycles without sleeping, with ``t_k = k T`` exactly (tests
and dry runs that must be deterministic); jitter is then not measured (reported as zero).

A dropped frame (``read`` returns ``None``) does not run the controller: the previous command is
repeated and the supervisor's watchdog decides when that is no longer acceptable. After a stop
the loop keeps commanding the safe state and logging for ``linger_after_stop_s``, then ends.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...core.errors import ConfigError, SafetyStop
from ...core.measurement import Measurement
from ...core.protocols import Controller, Driver
from ..safety.supervisor import SafetySupervisor, StopReason
from .blackbox import BlackBox
from .hygiene import Hygiene


@dataclass(frozen=True)
class LoopConfig:
    """Loop timing: ``period_s`` [s], ``clock`` ("real" | "virtual"), busy-wait ``spin_s`` [s],
    ``linger_after_stop_s`` [s] of safe-state cycles after a stop; real clock only: ``rt_priority``
    (SCHED_FIFO), ``cpus`` (CPU affinity), ``lock_memory`` (try ``mlockall``)."""

    period_s: float = 1e-3
    clock: str = "real"
    spin_s: float = 2e-4
    linger_after_stop_s: float = 0.02
    switch_interval_s: float = 5e-5
    rt_priority: int | None = None
    cpus: tuple[int, ...] | None = None
    lock_memory: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.period_s, (int, float)) and math.isfinite(self.period_s) and self.period_s > 0):
            raise ConfigError(f"loop key 'period_s' must be positive, got {self.period_s!r}")
        if self.clock not in ("real", "virtual"):
            raise ConfigError(f"loop key 'clock' must be 'real' or 'virtual', got {self.clock!r}")
        if not (0 <= self.spin_s <= self.period_s):
            raise ConfigError(f"loop key 'spin_s' must be in [0, period_s], got {self.spin_s!r}")
        if not self.linger_after_stop_s >= 0:
            raise ConfigError("loop key 'linger_after_stop_s' must be >= 0")
        if not self.switch_interval_s > 0:
            raise ConfigError("loop key 'switch_interval_s' must be > 0")
        if self.cpus is not None and not (
            self.cpus and all(isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in self.cpus)
        ):
            raise ConfigError(f"loop key 'cpus' must list CPU numbers >= 0, got {self.cpus!r}")
        if self.rt_priority is not None and not (isinstance(self.rt_priority, int) and 1 <= self.rt_priority <= 99):
            raise ConfigError(f"loop key 'rt_priority' must be an int 1..99, got {self.rt_priority!r}")


@dataclass
class LoopStats:
    """Timing figures of one run (seconds)."""

    period_s: float
    clock: str
    cycles: int = 0
    overruns: int = 0
    skipped_periods: int = 0
    max_consecutive_skipped: int = 0
    duration_s: float = 0.0
    wall_s: float = 0.0
    t0: float = 0.0
    scheduling: str = "SCHED_OTHER"
    hygiene: str = "none (virtual clock)"
    late_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    compute_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def summary(self) -> dict[str, Any]:
        """Percentiles of lateness (jitter) and compute time, in µs, plus counts."""

        def pct(a: np.ndarray) -> dict[str, float]:
            if a.size == 0:
                return {"p50_us": math.nan, "p99_us": math.nan, "max_us": math.nan}
            return {
                "p50_us": float(np.percentile(a, 50) * 1e6),
                "p99_us": float(np.percentile(a, 99) * 1e6),
                "max_us": float(a.max() * 1e6),
            }

        rate = self.cycles / self.duration_s if self.duration_s > 0 else math.nan
        return {
            "period_us": self.period_s * 1e6,
            "clock": self.clock,
            "cycles": self.cycles,
            "overruns": self.overruns,
            "skipped_periods": self.skipped_periods,
            "max_consecutive_skipped": self.max_consecutive_skipped,
            "scheduling": self.scheduling,
            "hygiene": self.hygiene,
            "duration_s": self.duration_s,
            "wall_s": self.wall_s,
            "achieved_rate_hz": rate,
            "wall_rate_hz": self.cycles / self.wall_s if self.wall_s > 0 else math.nan,
            "late": pct(self.late_s),
            "compute": pct(self.compute_s),
        }


@dataclass
class LoopResult:
    """What a run returns: timing ``stats``, the supervisor's final state and the last command.

    Attributes:
        stats: Timing figures.
        stopped: The supervisor stopped the run. reason, detail, stop_cycle: why, and in which cycle (-1: no stop).
        last_tau: The last command sent (n,) [N·m].
        cause: The error behind the stop, where there is one (a driver or controller exception,
            :class:`~sea_hri.core.errors.StaleMeasurementError` for the watchdog).
    """

    stats: LoopStats
    stopped: bool
    reason: StopReason
    detail: str
    stop_cycle: int
    last_tau: np.ndarray
    cause: BaseException | None = None

    @property
    def safety_stop(self) -> SafetyStop | None:
        """The stop as a :class:`~sea_hri.core.errors.SafetyStop` (reason name, cycle; ``__cause__``:
        :attr:`cause`), or ``None`` when the run was not stopped."""
        if not self.stopped:
            return None
        stop = SafetyStop(self.reason.name, cycle=self.stop_cycle)
        stop.__cause__ = self.cause
        return stop

    def raise_for_stop(self) -> None:
        """Raise :attr:`safety_stop` when the supervisor stopped the run."""
        stop = self.safety_stop
        if stop is not None:
            raise stop


_Scheduling = tuple[int, os.sched_param]


def _set_fifo(priority: int, stats: LoopStats) -> _Scheduling | None:
    """Switch the calling thread to SCHED_FIFO; return the previous (policy, param) or None if refused."""
    try:
        old = (os.sched_getscheduler(0), os.sched_getparam(0))
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, PermissionError, OSError) as exc:
        stats.scheduling = f"SCHED_OTHER (SCHED_FIFO {priority} refused: {exc})"
        return None
    stats.scheduling = f"SCHED_FIFO {priority}"
    return old


def blackbox_fields(n: int) -> list[tuple[str, int]]:
    """The per-cycle record of the loop: scalars then (n,) arrays (NaN where absent); ``w`` is the
    controller's weight factor (``controller.signals["w"]``) when it has one."""
    return [
        ("k", 1),
        ("t", 1),
        ("wall", 1),
        ("late", 1),
        ("compute", 1),
        ("fresh", 1),
        ("stopped", 1),
        ("reason", 1),
        ("flags", 1),
        ("skipped", 1),
        ("q", n),
        ("dq", n),
        ("theta", n),
        ("dtheta", n),
        ("tau_o", n),
        ("tau_cmd", n),
        ("tau_out", n),
        ("w", 1),
    ]


OnCycle = Callable[[int, Measurement | None, np.ndarray | None], None]


@dataclass
class _Run:
    """The bookkeeping of one run: the cycle ``k`` being run, the periods ``skipped`` before it,
    the number ``i`` of cycles run, the last cycle of the linger after a stop, timing arrays [s]."""

    n_cycles: int
    real: bool
    t0: float
    stats: LoopStats
    late: np.ndarray
    compute: np.ndarray
    last_tau: np.ndarray
    k: int = 0
    skipped: int = 0
    i: int = 0
    linger_end: int | None = None


class RealTimeLoop:
    """Runs ``controller`` on ``driver`` through ``supervisor``; see the module docstring.

    Args:
        driver: A :class:`~sea_hri.core.protocols.Driver` (not yet opened).
        controller: A :class:`~sea_hri.core.protocols.Controller`.
        supervisor: The safety supervisor.
        config: Timing.
        blackbox: Optional log, fields :func:`blackbox_fields` (plus the driver's ``blackbox_fields``, filled
            by its ``record(set)`` every cycle, when the driver has them and the black box was made with them).
        on_cycle: ``f(k, measurement | None, tau_out | None)`` after each cycle (tests inject faults here).
    """

    def __init__(
        self,
        driver: Driver,
        controller: Controller,
        supervisor: SafetySupervisor,
        config: LoopConfig = LoopConfig(),
        blackbox: BlackBox | None = None,
        on_cycle: OnCycle | None = None,
    ) -> None:
        self.driver, self.controller, self.supervisor = driver, controller, supervisor
        self.config = config
        self.blackbox = blackbox
        self.on_cycle = on_cycle
        self.n = supervisor.n
        self._nan = np.full(self.n, np.nan)
        # a driver that logs raw data (CanopenDriver: statuswords, counts, EMCY) when the black box has its fields
        rec = getattr(driver, "record", None)
        names = {name for name, _ in blackbox.fields} if blackbox is not None else set()
        fields = getattr(driver, "blackbox_fields", [])
        self._driver_record = rec if callable(rec) and fields and all(f in names for f, _ in fields) else None

    def run(self, duration_s: float) -> LoopResult:
        """Open the driver, run for ``duration_s`` [s] of loop time (or until a stop + linger), close."""
        cfg, drv, sup = self.config, self.driver, self.supervisor
        T = cfg.period_s
        n_cycles = int(round(duration_s / T))
        stats = LoopStats(T, cfg.clock)
        late = np.zeros(n_cycles + 1)
        compute = np.zeros(n_cycles + 1)
        last_tau = np.zeros(self.n)
        old_switch = sys.getswitchinterval()
        old_sched = None
        # before the driver opens: the set-up (gc.collect, mlockall of the whole process) stalls every thread of
        # the process for tens of ms, which must not happen once the drives consume the master's heartbeat
        hygiene = Hygiene(lock_memory=cfg.lock_memory, cpus=cfg.cpus) if cfg.clock == "real" else None
        with hygiene if hygiene is not None else nullcontext():
            if hygiene is not None:
                stats.hygiene = hygiene.summary()
            if cfg.clock == "real":
                sys.setswitchinterval(cfg.switch_interval_s)
                if cfg.rt_priority is not None:
                    old_sched = _set_fifo(cfg.rt_priority, stats)
            try:
                m0 = drv.open()
            except BaseException:
                _restore_scheduling(old_switch, old_sched)
                raise
            try:
                self._reset(m0)
                t0 = time.perf_counter()
                stats.t0 = t0
                run = _Run(n_cycles, cfg.clock == "real", t0, stats, late, compute, last_tau)
                self._cycles(run, m0)
            finally:
                try:
                    drv.close()
                finally:
                    _restore_scheduling(old_switch, old_sched)
        i = run.i
        stats.cycles = i
        stats.late_s = late[:i] if cfg.clock == "real" else np.zeros(0)
        stats.compute_s = compute[:i] if cfg.clock == "real" else np.zeros(0)
        s = sup.state
        return LoopResult(stats, s.stopped, s.reason, s.detail, s.stop_cycle, last_tau, s.cause)

    def _reset(self, m0: Measurement) -> None:
        """Reset the controller and the supervisor on the first measurement (a failed reset is a stop)."""
        sup = self.supervisor
        try:
            self.controller.reset(m0)
        except Exception as exc:
            sup.reset(m0)
            sup.stop(StopReason.CONTROLLER_ERROR, f"controller reset failed: {exc!r}", 0, 0.0, cause=exc)
        else:
            sup.reset(m0)

    def _cycles(self, run: _Run, m0: Measurement) -> None:
        """Run cycles ``k = 0 .. n_cycles`` on the schedule (or until a stop + linger); fill ``run.stats``."""
        T = self.config.period_s
        clock = time.perf_counter
        while run.k <= run.n_cycles:
            wake = self._wake(run) if run.real else run.t0 + run.k * T
            if wake is None:
                break
            k = run.k
            t = k * T
            m, tau, out = self._control(k, t, m0, run)
            if self.blackbox is not None:
                self._record(self.blackbox, run, t, wake, m, tau, out)
            if self.on_cycle is not None:
                self.on_cycle(k, m, out)
            done = clock()
            run.compute[run.i] = done - wake if run.real else 0.0
            run.i += 1
            if not self._advance(run, done):
                break
        run.stats.wall_s = clock() - run.t0
        run.stats.duration_s = run.stats.wall_s if run.real else min(run.k, run.n_cycles) * T

    def _wake(self, run: _Run) -> float | None:
        """Real clock: sleep, then spin, until the deadline of cycle ``run.k``; return the wake-up time.

        A wake-up after the next period began (preempted) skips to the period it woke in;
        ``None`` when that is past the end of the run. Records the lateness of the cycle.
        """
        cfg, stats = self.config, run.stats
        T = cfg.period_s
        clock = time.perf_counter
        deadline = run.t0 + run.k * T
        remaining = deadline - clock()
        if remaining > cfg.spin_s:
            time.sleep(remaining - cfg.spin_s)
        while clock() < deadline:
            pass
        wake = clock()
        if wake - deadline >= T:  # woken after the next period began (preempted): skip to it
            k_now = int(math.floor((wake - run.t0) / T))
            stats.overruns += 1
            n_skip = min(k_now, run.n_cycles + 1) - run.k  # periods of the run only
            stats.skipped_periods += n_skip
            run.skipped += n_skip
            stats.max_consecutive_skipped = max(stats.max_consecutive_skipped, run.skipped)
            run.k = k_now
            deadline = run.t0 + run.k * T
            if run.k > run.n_cycles:
                return None
        run.late[run.i] = wake - deadline
        return wake

    def _control(
        self, k: int, t: float, m0: Measurement, run: _Run
    ) -> tuple[Measurement | None, np.ndarray | None, np.ndarray | None]:
        """Read, check, control, filter, write: one cycle's (measurement, controller torque, torque sent)."""
        drv, sup = self.driver, self.supervisor
        m: Measurement | None
        try:
            m = m0 if k == 0 else drv.read(k)
        except Exception as exc:
            m = None
            sup.stop(StopReason.DRIVER_ERROR, f"driver read failed: {exc!r}", k, t, cause=exc)
        ok = sup.check(k, t, m, drv.health, run.skipped)
        tau = None
        if ok and m is not None:  # check() is True only with a measurement
            try:
                tau = self.controller.step(m)
            except Exception as exc:
                sup.stop(StopReason.CONTROLLER_ERROR, f"controller step failed: {exc!r}", k, t, cause=exc)
        out = sup.filter(k, t, tau if ok else None)
        try:
            if out is None:
                drv.safe_stop()
            else:
                drv.write(out)
                run.last_tau[:] = out
        except Exception as exc:
            sup.stop(StopReason.DRIVER_ERROR, f"driver write failed: {exc!r}", k, t, cause=exc)
        return m, tau, out

    def _record(
        self,
        bb: BlackBox,
        run: _Run,
        t: float,
        wake: float,
        m: Measurement | None,
        tau: np.ndarray | None,
        out: np.ndarray | None,
    ) -> None:
        """Write the cycle's black-box record (fields :func:`blackbox_fields`)."""
        s = self.supervisor.state
        nan = self._nan
        bb.set("k", run.k)
        bb.set("t", t)
        bb.set("wall", wake - run.t0)
        bb.set("late", run.late[run.i])
        bb.set("fresh", m is not None)
        bb.set("stopped", s.stopped)
        bb.set("reason", int(s.reason))
        bb.set("flags", s.flags)
        bb.set("skipped", run.skipped)
        for name in ("q", "dq", "theta", "dtheta"):
            bb.set(name, getattr(m, name) if m is not None else nan)
        bb.set("tau_o", m.tau_o if m is not None and m.tau_o is not None else nan)
        bb.set("tau_cmd", tau if tau is not None else nan)
        bb.set("tau_out", out if out is not None else nan)
        w = nan[0]
        if tau is not None:
            sig = getattr(self.controller, "signals", None)
            if sig is not None:
                w = sig.get("w", nan[0])
        bb.set("w", w)
        if self._driver_record is not None:
            self._driver_record(bb.set)
        bb.set("compute", (time.perf_counter() - wake) if run.real else 0.0)
        bb.write()

    def _advance(self, run: _Run, done: float) -> bool:
        """Pick the next cycle after cycle ``run.k`` ended at ``done``; False when the run is over.

        After a stop the run lingers ``linger_after_stop_s`` (at least one cycle). Real clock: work
        that ended after the next period began is an overrun, and the periods it covered are skipped.
        """
        cfg, stats = self.config, run.stats
        T = cfg.period_s
        k = run.k
        if self.supervisor.state.stopped and run.linger_end is None:
            run.linger_end = k + max(1, int(math.ceil(cfg.linger_after_stop_s / T)))
        if run.linger_end is not None and k >= run.linger_end:
            return False
        if run.real and done > run.t0 + (k + 1) * T:
            stats.overruns += 1
            nxt = int(math.floor((done - run.t0) / T)) + 1
            run.skipped = min(nxt, run.n_cycles + 1) - (k + 1)  # periods of the run only
            stats.skipped_periods += run.skipped
            stats.max_consecutive_skipped = max(stats.max_consecutive_skipped, run.skipped)
            run.k = nxt
        else:
            run.skipped = 0
            run.k = k + 1
        return True


def _restore_scheduling(switch_interval_s: float, sched: _Scheduling | None) -> None:
    """Put back the interpreter's switch interval and the thread's scheduling policy."""
    sys.setswitchinterval(switch_interval_s)
    if sched is not None:
        os.sched_setscheduler(0, *sched)
