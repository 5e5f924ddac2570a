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
Whether it was applied is reported in :attr:`LoopStats.scheduling`.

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
from dataclasses import dataclass, field

import numpy as np

from ...core.errors import ConfigError
from ..safety.supervisor import SafetySupervisor, StopReason
from .blackbox import BlackBox


@dataclass(frozen=True)
class LoopConfig:
    """Loop timing: ``period_s`` [s], ``clock`` ("real" | "virtual"), busy-wait ``spin_s`` [s],
    ``linger_after_stop_s`` [s] of safe-state cycles after a stop."""

    period_s: float = 1e-3
    clock: str = "real"
    spin_s: float = 2e-4
    linger_after_stop_s: float = 0.02
    switch_interval_s: float = 5e-5
    rt_priority: int | None = None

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
    late_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    compute_s: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def summary(self) -> dict:
        """Percentiles of lateness (jitter) and compute time, in µs, plus counts."""

        def pct(a):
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
            "duration_s": self.duration_s,
            "wall_s": self.wall_s,
            "achieved_rate_hz": rate,
            "wall_rate_hz": self.cycles / self.wall_s if self.wall_s > 0 else math.nan,
            "late": pct(self.late_s),
            "compute": pct(self.compute_s),
        }


@dataclass
class LoopResult:
    """What a run returns: timing ``stats``, the supervisor's final ``state`` and the last command."""

    stats: LoopStats
    stopped: bool
    reason: StopReason
    detail: str
    stop_cycle: int
    last_tau: np.ndarray


def _set_fifo(priority: int, stats: LoopStats):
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


class RealTimeLoop:
    """Runs ``controller`` on ``driver`` through ``supervisor``; see the module docstring.

    Args:
        driver: A :class:`~sea_hri.core.protocols.Driver` (not yet opened).
        controller: ``reset(measurement)``, ``step(measurement) -> tau (n,)``.
        supervisor: The safety supervisor.
        config: Timing.
        blackbox: Optional log, fields :func:`blackbox_fields`.
        on_cycle: ``f(k, measurement | None, tau_out | None)`` after each cycle (tests inject faults here).
    """

    def __init__(
        self,
        driver,
        controller,
        supervisor: SafetySupervisor,
        config: LoopConfig = LoopConfig(),
        blackbox: BlackBox | None = None,
        on_cycle: Callable | None = None,
    ) -> None:
        self.driver, self.controller, self.supervisor = driver, controller, supervisor
        self.config = config
        self.blackbox = blackbox
        self.on_cycle = on_cycle
        self.n = supervisor.n

    def run(self, duration_s: float) -> LoopResult:
        """Open the driver, run for ``duration_s`` [s] of loop time (or until a stop + linger), close."""
        cfg, drv, sup = self.config, self.driver, self.supervisor
        T = cfg.period_s
        n_cycles = int(round(duration_s / T))
        stats = LoopStats(T, cfg.clock)
        late = np.zeros(n_cycles + 1)
        compute = np.zeros(n_cycles + 1)
        nan = np.full(self.n, np.nan)
        last_tau = np.zeros(self.n)
        bb = self.blackbox
        old_switch = sys.getswitchinterval()
        old_sched = None
        if cfg.clock == "real":
            sys.setswitchinterval(cfg.switch_interval_s)
            if cfg.rt_priority is not None:
                old_sched = _set_fifo(cfg.rt_priority, stats)
        try:
            m0 = drv.open()
        except BaseException:
            sys.setswitchinterval(old_switch)
            if old_sched is not None:
                os.sched_setscheduler(0, *old_sched)
            raise
        try:
            try:
                self.controller.reset(m0)
            except Exception as exc:
                sup.reset(m0)
                sup.stop(StopReason.CONTROLLER_ERROR, f"controller reset failed: {exc!r}", 0, 0.0)
            else:
                sup.reset(m0)
            real = cfg.clock == "real"
            clock = time.perf_counter
            t0 = clock()
            stats.t0 = t0
            k, skipped, linger_end, i = 0, 0, None, 0
            while k <= n_cycles:
                deadline = t0 + k * T
                if real:
                    remaining = deadline - clock()
                    if remaining > cfg.spin_s:
                        time.sleep(remaining - cfg.spin_s)
                    while clock() < deadline:
                        pass
                    wake = clock()
                    if wake - deadline >= T:  # woken after the next period began (preempted): skip to it
                        k_now = int(math.floor((wake - t0) / T))
                        stats.overruns += 1
                        n_skip = min(k_now, n_cycles + 1) - k  # periods of the run only
                        stats.skipped_periods += n_skip
                        skipped += n_skip
                        stats.max_consecutive_skipped = max(stats.max_consecutive_skipped, skipped)
                        k = k_now
                        deadline = t0 + k * T
                        if k > n_cycles:
                            break
                    late[i] = wake - deadline
                else:
                    wake = deadline
                t = k * T
                try:
                    m = m0 if k == 0 else drv.read(k)
                except Exception as exc:
                    m = None
                    sup.stop(StopReason.DRIVER_ERROR, f"driver read failed: {exc!r}", k, t)
                ok = sup.check(k, t, m, drv.health, skipped)
                tau = None
                if ok:
                    try:
                        tau = self.controller.step(m)
                    except Exception as exc:
                        sup.stop(StopReason.CONTROLLER_ERROR, f"controller step failed: {exc!r}", k, t)
                out = sup.filter(k, t, tau if ok else None)
                try:
                    if out is None:
                        drv.safe_stop()
                    else:
                        drv.write(out)
                        last_tau[:] = out
                except Exception as exc:
                    sup.stop(StopReason.DRIVER_ERROR, f"driver write failed: {exc!r}", k, t)
                if bb is not None:
                    s = sup.state
                    bb.set("k", k)
                    bb.set("t", t)
                    bb.set("wall", wake - t0)
                    bb.set("late", late[i])
                    bb.set("fresh", m is not None)
                    bb.set("stopped", s.stopped)
                    bb.set("reason", int(s.reason))
                    bb.set("flags", s.flags)
                    bb.set("skipped", skipped)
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
                    bb.set("compute", (clock() - wake) if real else 0.0)
                    bb.write()
                if self.on_cycle is not None:
                    self.on_cycle(k, m, out)
                done = clock()
                compute[i] = done - wake if real else 0.0
                i += 1
                if sup.state.stopped and linger_end is None:
                    linger_end = k + max(1, int(math.ceil(cfg.linger_after_stop_s / T)))
                if linger_end is not None and k >= linger_end:
                    break
                if real and done > t0 + (k + 1) * T:
                    stats.overruns += 1
                    nxt = int(math.floor((done - t0) / T)) + 1
                    skipped = min(nxt, n_cycles + 1) - (k + 1)  # periods of the run only
                    stats.skipped_periods += skipped
                    stats.max_consecutive_skipped = max(stats.max_consecutive_skipped, skipped)
                    k = nxt
                else:
                    skipped = 0
                    k += 1
            stats.wall_s = clock() - t0
            stats.duration_s = stats.wall_s if real else min(k, n_cycles) * T
        finally:
            try:
                drv.close()
            finally:
                sys.setswitchinterval(old_switch)
                if old_sched is not None:
                    os.sched_setscheduler(0, *old_sched)
        stats.cycles = i
        stats.late_s = late[:i] if cfg.clock == "real" else np.zeros(0)
        stats.compute_s = compute[:i] if cfg.clock == "real" else np.zeros(0)
        s = sup.state
        return LoopResult(stats, s.stopped, s.reason, s.detail, s.stop_cycle, last_tau)
