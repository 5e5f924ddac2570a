"""Crash-safe per-cycle log ("black box") of the real-time loop.

File format (little-endian): ``b"SEABBOX1"``, a u32 length ``L``, ``L`` bytes of UTF-8 JSON
``{"fields": [[name, width], ...], "meta": {...}}``, then fixed-size records of float64, one per
cycle, the fields laid out in order (``width`` values each).

Durability policy: the file is opened ``O_WRONLY | O_CREAT | O_TRUNC | O_APPEND`` and every record
is written by **one** ``os.write`` of a preallocated buffer at the end of its cycle, before the next
cycle starts. Once ``os.write`` returns the bytes belong to the kernel: a crash, an exception or a
``SIGKILL`` of the process loses nothing written before it. ``os.fsync`` (needed only against a
kernel crash or a power cut) runs in a background thread every ``fsync_period_s`` (default 0.2 s),
never in the loop thread, and once more at :meth:`BlackBox.close`. A reader ignores a trailing
partial record (reported as ``partial_bytes``), which only a power cut in mid-write can leave.
"""

from __future__ import annotations

import json
import os
import struct
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...core.errors import ConfigError

MAGIC = b"SEABBOX1"


class BlackBox:
    """Append-only per-cycle record writer.

    Args:
        path: File to create (truncated if it exists).
        fields: ``(name, width)`` pairs; every record holds ``sum(width)`` float64 values.
        meta: JSON-serialisable run description stored in the header.
        fsync_period_s: Background fsync period [s] (``0`` disables the thread; fsync at close only).
    """

    def __init__(
        self,
        path: str | Path,
        fields: Sequence[tuple[str, int]],
        meta: dict[str, Any] | None = None,
        fsync_period_s: float = 0.2,
    ) -> None:
        self.path = Path(path)
        self.fields = [(str(n), int(w)) for n, w in fields]
        names = [n for n, _ in self.fields]
        if len(set(names)) != len(names) or any(w < 1 for _, w in self.fields):
            raise ConfigError(f"black box fields must be unique with width >= 1: {self.fields}")
        self.width = sum(w for _, w in self.fields)
        self.buffer = np.zeros(self.width, dtype="<f8")
        self.slices: dict[str, slice] = {}
        o = 0
        for n, w in self.fields:
            self.slices[n] = slice(o, o + w)
            o += w
        self.views = {n: self.buffer[s] for n, s in self.slices.items()}
        self._record = self.buffer.data  # the record's bytes (a memoryview of the buffer), what os.write takes
        header = json.dumps({"fields": self.fields, "meta": meta or {}}).encode()
        self.fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        os.write(self.fd, MAGIC + struct.pack("<I", len(header)) + header)
        os.fsync(self.fd)
        self.records = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if fsync_period_s > 0:
            self._thread = threading.Thread(
                target=self._fsync_loop, args=(fsync_period_s,), daemon=True, name="blackbox-fsync"
            )
            self._thread.start()

    def _fsync_loop(self, period: float) -> None:
        while not self._stop.wait(period):
            try:
                os.fsync(self.fd)
            except OSError:
                return

    def set(self, name: str, value: float | bool | np.ndarray) -> None:
        """Put ``value`` (scalar or array of the field's width) into the current record."""
        self.views[name][...] = value

    def write(self) -> None:
        """Append the current record (one ``os.write``)."""
        n = os.write(self.fd, self._record)
        if n != self.buffer.nbytes:  # pragma: no cover - disk full
            raise OSError(f"black box {self.path}: short write ({n} of {self.buffer.nbytes} bytes)")
        self.records += 1

    def close(self) -> None:
        """Stop the fsync thread, fsync and close."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.fd >= 0:
            os.fsync(self.fd)
            os.close(self.fd)
            self.fd = -1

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
