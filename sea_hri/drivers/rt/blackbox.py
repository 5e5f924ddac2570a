"""Per-cycle log ("black box") of the real-time loop, written off the loop's critical path.

File format (little-endian): ``b"SEABBOX1"``, a u32 length ``L``, ``L`` bytes of UTF-8 JSON
``{"fields": [[name, width], ...], "meta": {...}}``, then fixed-size records of float64, one per
cycle, the fields laid out in order (``width`` values each).

Write path (default, ``ring_records > 0``): the loop thread fills the current record
(:meth:`BlackBox.set`) and :meth:`BlackBox.write` copies it into the next slot of a preallocated
ring of ``ring_records`` records (a numpy row copy: no system call, no lock, no allocation of the
record). A writer thread wakes every ``drain_period_s`` (default 2 ms) and appends every filled
slot to the file with ``os.write`` (one call per contiguous run of slots), then frees them. The
loop never waits for the writer: when the ring is full the record is **dropped and counted**
(:attr:`BlackBox.dropped`, reported by the drive command and in ``summary.json``). Single
producer, single consumer: the loop only advances ``head`` after its copy is complete, the writer
only advances ``tail`` after its ``os.write`` returned (CPython's GIL orders these stores).

Durability: :meth:`BlackBox.close` (called on every stop, fault and exception by the drive
command's ``finally``) stops the writer and writes everything still in the ring, then fsyncs:
nothing accepted is lost on an orderly or exceptional end. A ``SIGKILL`` of the process loses the
records still in the ring (at most those of the last ``drain_period_s`` plus the writer's
scheduling delay; bounded by ``ring_records``); the file always holds a gap-free prefix of the
run. ``ring_records = 0`` selects the synchronous path: one ``os.write`` per cycle in the loop
thread, which loses nothing even to ``SIGKILL`` at the price of a system call in the loop.
``os.fsync`` (only needed against a kernel crash or a power cut) runs in the writer thread every
``fsync_period_s`` (default 0.2 s), never in the loop thread. A reader ignores a trailing partial
record (reported as ``partial_bytes``), which only a power cut in mid-write can leave.
"""

from __future__ import annotations

import json
import os
import struct
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...core.errors import ConfigError, DriverError

MAGIC = b"SEABBOX1"


class BlackBox:
    """Append-only per-cycle record writer (ring buffer + writer thread, or synchronous).

    Args:
        path: File to create (truncated if it exists).
        fields: ``(name, width)`` pairs; every record holds ``sum(width)`` float64 values.
        meta: JSON-serialisable run description stored in the header.
        fsync_period_s: fsync period [s] of the writer thread (``0``: fsync at close only).
        ring_records: Records the ring holds (``0``: synchronous ``os.write`` in :meth:`write`).
        drain_period_s: How often [s] the writer thread empties the ring into the file.
    """

    def __init__(
        self,
        path: str | Path,
        fields: Sequence[tuple[str, int]],
        meta: dict[str, Any] | None = None,
        fsync_period_s: float = 0.2,
        ring_records: int = 4096,
        drain_period_s: float = 0.002,
    ) -> None:
        self.path = Path(path)
        self.fields = [(str(n), int(w)) for n, w in fields]
        names = [n for n, _ in self.fields]
        if len(set(names)) != len(names) or any(w < 1 for _, w in self.fields):
            raise ConfigError(f"black box fields must be unique with width >= 1: {self.fields}")
        if int(ring_records) < 0:
            raise ConfigError(f"black box ring_records must be >= 0, got {ring_records}", key="ring_records")
        if not drain_period_s > 0:
            raise ConfigError(f"black box drain_period_s must be > 0, got {drain_period_s}", key="drain_period_s")
        self.width = sum(w for _, w in self.fields)
        self.buffer = np.zeros(self.width, dtype="<f8")
        self.slices: dict[str, slice] = {}
        o = 0
        for n, w in self.fields:
            self.slices[n] = slice(o, o + w)
            o += w
        self.views = {n: self.buffer[s] for n, s in self.slices.items()}
        self._record = self.buffer.data  # the record's bytes (a memoryview of the buffer), what os.write takes
        self.ring_records = int(ring_records)
        self._ring = np.zeros((self.ring_records, self.width), dtype="<f8") if self.ring_records else None
        self._head = 0  # records accepted (the loop thread's counter)
        self._tail = 0  # records written to the file (the writer thread's counter)
        self.dropped = 0
        """Records not logged because the ring was full (the loop never waits)."""
        self.max_fill = 0
        """Most records the ring held at once (how close it came to dropping)."""
        self.error: OSError | None = None
        header = json.dumps({"fields": self.fields, "meta": meta or {}}).encode()
        self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        os.write(self.fd, MAGIC + struct.pack("<I", len(header)) + header)
        os.fsync(self.fd)
        self._fsync_period = float(fsync_period_s)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if self._ring is not None or self._fsync_period > 0:
            period = float(drain_period_s) if self._ring is not None else self._fsync_period
            self._thread = threading.Thread(target=self._writer, args=(period,), daemon=True, name="blackbox-writer")
            self._thread.start()

    @property
    def records(self) -> int:
        """Records accepted so far (in the file or still in the ring)."""
        return self._head

    @property
    def pending(self) -> int:
        """Records in the ring not yet written to the file."""
        return self._head - self._tail

    def _writer(self, period: float) -> None:
        """Writer thread: drain the ring every ``period`` s, fsync every ``fsync_period_s``."""
        last_sync = time.monotonic()
        while not self._stop.wait(period):
            try:
                self._drain()
                if self._fsync_period > 0 and time.monotonic() - last_sync >= self._fsync_period:
                    os.fsync(self.fd)
                    last_sync = time.monotonic()
            except OSError as exc:  # pragma: no cover - disk full / I/O error: reported at close
                self.error = exc
                return

    def _drain(self) -> None:
        """Append the filled slots ``tail .. head`` to the file (at most two ``os.write`` for a wrap)."""
        ring = self._ring
        if ring is None:
            return
        n = self.ring_records
        head, tail = self._head, self._tail
        while tail < head:
            i = tail % n
            j = min(n, i + (head - tail))
            data = ring[i:j].data.cast("B")
            done = 0
            while done < len(data):
                done += os.write(self.fd, data[done:])
            tail += j - i
            self._tail = tail  # free the slots only once their bytes are the kernel's

    def set(self, name: str, value: float | bool | np.ndarray) -> None:
        """Put ``value`` (scalar or array of the field's width) into the current record."""
        self.views[name][...] = value

    def write(self) -> None:
        """Log the current record: copy it into the ring (or ``os.write`` it when synchronous)."""
        ring = self._ring
        if ring is None:
            n = os.write(self.fd, self._record)
            if n != self.buffer.nbytes:  # pragma: no cover - disk full
                raise OSError(f"black box {self.path}: short write ({n} of {self.buffer.nbytes} bytes)")
            self._head += 1
            return
        fill = self._head - self._tail
        if fill >= self.ring_records:
            self.dropped += 1
            return
        ring[self._head % self.ring_records] = self.buffer
        self._head += 1
        if fill >= self.max_fill:
            self.max_fill = fill + 1

    def close(self) -> None:
        """Stop the writer, write everything still in the ring, fsync and close (idempotent).

        Raises:
            DriverError: The writer thread hit an I/O error (the records from then on are not in the file).
        """
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.fd >= 0:
            try:
                if self.error is None:
                    self._drain()
                os.fsync(self.fd)
            finally:
                os.close(self.fd)
                self.fd = -1
        if self.error is not None:
            raise DriverError(f"black box {self.path}: write failed: {self.error}") from self.error

    def __enter__(self) -> BlackBox:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class BlackBoxLog:
    """What :func:`read_blackbox` returns: ``data[name]`` of shape (records, width), ``meta``, ``partial_bytes``."""

    data: dict[str, np.ndarray]
    meta: dict[str, Any]
    records: int
    partial_bytes: int

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]


def read_blackbox(path: str | Path) -> BlackBoxLog:
    """Read a black box file (complete records only)."""
    raw = Path(path).read_bytes()
    if raw[:8] != MAGIC:
        raise ConfigError(f"{path}: not a sea-hri black box (bad magic)")
    (L,) = struct.unpack_from("<I", raw, 8)
    header = json.loads(raw[12 : 12 + L].decode())
    fields = [(n, int(w)) for n, w in header["fields"]]
    width = sum(w for _, w in fields)
    body = raw[12 + L :]
    rec = 8 * width
    count, partial = divmod(len(body), rec)
    arr = np.frombuffer(body[: count * rec], dtype="<f8").reshape(count, width)
    data, o = {}, 0
    for n, w in fields:
        data[n] = arr[:, o : o + w].copy()
        o += w
    return BlackBoxLog(data, header.get("meta", {}), count, partial)
