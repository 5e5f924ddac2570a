"""Process set-up for a real-time run: what was asked, what the OS granted, and how to undo it.

:class:`Hygiene` is entered around the cycles of a real-clock run:

* **garbage collector**: ``gc.collect()`` then ``gc.freeze()`` (everything alive moves to a permanent
  generation the collector never scans again) and ``gc.disable()``: no collection pause inside a cycle.
  The loop's hot path frees its temporaries by reference counting; cyclic garbage made during the run
  waits for ``gc.enable()`` at the end.
* **memory locking**: ``mlockall(MCL_CURRENT | MCL_FUTURE)`` through libc (no page fault in a cycle);
  needs CAP_IPC_LOCK or a large enough ``RLIMIT_MEMLOCK``, so it is usually refused for a normal user.
* **CPU affinity** (``cpus``): ``os.sched_setaffinity`` of the process (its threads inherit it).

SCHED_FIFO is asked for by the loop itself (its thread only); see :mod:`sea_hri.drivers.rt.loop`.
Each attempt is reported in :attr:`Hygiene.report` (for ``summary.json`` and the benchmark), granted or
not, with the error.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
from collections.abc import Iterable

MCL_CURRENT, MCL_FUTURE = 1, 2  # <sys/mman.h> on Linux


class Hygiene:
    """Context manager: GC frozen and disabled, ``mlockall`` and CPU affinity tried; see the module docstring.

    Args:
        lock_memory: Try ``mlockall``.
        cpus: CPUs to pin the process to (None: leave the affinity alone).
    """

    def __init__(self, *, lock_memory: bool = True, cpus: Iterable[int] | None = None) -> None:
        self.lock_memory = lock_memory
        self.cpus = None if cpus is None else sorted(set(cpus))
        self.report: dict[str, str] = {}
        self._gc_was_enabled = True
        self._old_affinity: set[int] | None = None
        self._locked = False

    def __enter__(self) -> Hygiene:
        self._gc_was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        self.report["gc"] = f"frozen ({gc.get_freeze_count()} objects), disabled"
        if self.lock_memory:
            self.report["mlockall"] = self._mlockall()
        if self.cpus is not None:
            try:
                self._old_affinity = os.sched_getaffinity(0)
                os.sched_setaffinity(0, self.cpus)
                self.report["affinity"] = f"CPUs {self.cpus}"
            except (AttributeError, OSError, ValueError) as exc:
                self._old_affinity = None
                self.report["affinity"] = f"refused ({exc})"
        return self

    def _mlockall(self) -> str:
        name = ctypes.util.find_library("c")
        if name is None:
            return "refused (no libc)"
        libc = ctypes.CDLL(name, use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            err = ctypes.get_errno()
            return f"refused ({os.strerror(err)})"
        self._locked = True
        return "granted"

    def __exit__(self, *exc: object) -> None:
        if self._locked:
            name = ctypes.util.find_library("c")
            if name is not None:
                ctypes.CDLL(name).munlockall()
            self._locked = False
        if self._old_affinity is not None:
            os.sched_setaffinity(0, self._old_affinity)
            self._old_affinity = None
        gc.unfreeze()
        if self._gc_was_enabled:
            gc.enable()

    def summary(self) -> str:
        """One line: ``gc ...; mlockall ...; affinity ...``."""
        return "; ".join(f"{k} {v}" for k, v in self.report.items())
