"""ATI Net F/T force/torque sensor over RDT (Raw Data Transfer, UDP port 49152).

Protocol (ATI manual 9620-05-NET FT, "RDT"), big-endian:

* request, master → sensor, 8 bytes: ``u16 header = 0x1234, u16 command, u32 sample_count``; commands
  0x0002 start high-speed streaming (``sample_count`` 0: until stopped), 0x0000 stop, 0x0042 set the
  sensor's software bias (tare on the sensor);
* record, sensor → master, 36 bytes: ``u32 rdt_sequence, u32 ft_sequence, u32 status, i32 Fx, Fy, Fz,
  Tx, Ty, Tz`` in counts; ``F = counts / counts_per_force`` [N], ``T = counts / counts_per_torque``
  [N·m] (the sensor's calibration, ``cfgcpf`` / ``cfgcpt`` of its web page; 1e6 on most).

:class:`NetFTSensor` streams in a receiver thread and keeps the latest record with its arrival time
(``time.monotonic``); :meth:`NetFTSensor.read` returns it biased, with its age, and flags

* **stale**: the latest record is older than ``stale_after_s`` (sensor unplugged, streaming stopped);
* **overload**: ``|F| > force_limit_N`` or ``|T| > torque_limit_Nm`` on any axis (before the bias: the
  gauges saturate on the raw load), or a non-zero status word (the sensor's own saturation and
  error bits);
* **dropped** records: gaps in ``rdt_sequence`` are counted.

:meth:`NetFTSensor.tare` averages ``n`` fresh records and subtracts them from then on (master-side
bias; ``on_sensor=True`` sends command 0x42 instead). Tested against
:class:`~sea_hri.drivers.emulation.netft_emulator.EmulatedNetFT` on loopback; not run on a sensor.
"""

from __future__ import annotations

import math
import socket
import struct
import threading
import time
from dataclasses import dataclass

import numpy as np

from ...core.errors import ConfigError, DriverError

RDT_PORT = 49152
RDT_HEADER = 0x1234
CMD_STOP, CMD_START, CMD_BIAS = 0x0000, 0x0002, 0x0042
REQUEST = struct.Struct(">HHI")
RECORD = struct.Struct(">III6i")


@dataclass(frozen=True)
class NetFTConfig:
    """The sensor: address, calibration [counts per N, counts per N·m], limits [N, N·m], staleness [s]."""

    host: str = "192.168.1.1"
    port: int = RDT_PORT
    counts_per_force: float = 1e6
    counts_per_torque: float = 1e6
    force_limit_N: float = 500.0
    torque_limit_Nm: float = 10.0
    stale_after_s: float = 0.01
    open_timeout_s: float = 1.0

    def __post_init__(self) -> None:
        for key in ("counts_per_force", "counts_per_torque", "force_limit_N", "torque_limit_Nm", "stale_after_s"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"netft key {key!r} must be > 0, got {value!r}")
        if not 0 < self.port < 65536:
            raise ConfigError(f"netft key 'port' must be 1..65535, got {self.port!r}")


@dataclass(frozen=True)
class FTSample:
    """One reading: ``wrench`` (Fx, Fy, Fz [N], Tx, Ty, Tz [N·m]) biased, ``t`` its arrival
    (``time.monotonic``) [s], ``age_s`` at the read, ``status`` word, ``stale``, ``overload``, ``sequence``."""

    wrench: np.ndarray
    t: float
    age_s: float
    status: int
    stale: bool
    overload: bool
    sequence: int


class NetFTSensor:
    """ATI Net F/T over RDT; see the module docstring."""

    def __init__(self, config: NetFTConfig) -> None:
        self.config = config
        self._scale = np.array([1.0 / config.counts_per_force] * 3 + [1.0 / config.counts_per_torque] * 3)
        self._limit = np.array([config.force_limit_N] * 3 + [config.torque_limit_Nm] * 3)
        self.bias = np.zeros(6)
        self.dropped = 0  #: records lost (gaps in rdt_sequence)
        self.received = 0
        self._raw = np.zeros(6)
        self._t = -math.inf
        self._status = 0
        self._seq: int | None = None
        self._lock = threading.Lock()
        self._new = threading.Condition(self._lock)
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def open(self, *, wait: bool = True) -> FTSample | None:
        """Start streaming and return the first reading (raises :class:`DriverError` if none comes;
        ``wait=False``: return None at once, for a sensor that streams only when clocked)."""
        c = self.config
        try:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.connect((c.host, c.port))
            sock.settimeout(0.05)
        except OSError as exc:
            raise DriverError(f"Net F/T {c.host}:{c.port}: {exc}") from exc
        self._sock = sock
        self._stop.clear()
        self._thread = threading.Thread(target=self._receive, daemon=True, name="netft-rdt")
        self._thread.start()
        self._command(CMD_START)
        if not wait:
            return None
        if not self.wait_for_records(1, c.open_timeout_s):
            self.close()
            raise DriverError(f"Net F/T {c.host}:{c.port}: no RDT record within {c.open_timeout_s} s")
        return self.read()

    def _command(self, command: int, count: int = 0) -> None:
        if self._sock is None:
            raise DriverError("Net F/T: not open")
        try:
            self._sock.send(REQUEST.pack(RDT_HEADER, command, count))
        except OSError as exc:
            raise DriverError(f"Net F/T: cannot send command 0x{command:04X}: {exc}") from exc

    def _receive(self) -> None:
        sock = self._sock
        assert sock is not None
        while not self._stop.is_set():
            try:
                data = sock.recv(64)
            except TimeoutError:
                continue
            except OSError:  # closed, or ICMP port unreachable
                if self._stop.wait(0.01):
                    return
                continue
            if len(data) < RECORD.size:
                continue
            seq, _ft_seq, status, *counts = RECORD.unpack_from(data)
            now = time.monotonic()
            with self._new:
                if self._seq is not None and seq != (self._seq + 1) & 0xFFFFFFFF:
                    self.dropped += (seq - self._seq - 1) & 0xFFFFFFFF
                self._seq = seq
                self._raw[:] = counts
                self._raw *= self._scale
                self._t, self._status = now, status
                self.received += 1
                self._new.notify_all()

    def wait_for_sequence(self, sequence: int, timeout_s: float) -> bool:
        """Wait until the record numbered ``sequence`` (or a later one) has arrived; False after ``timeout_s``."""
        with self._new:
            return self._new.wait_for(lambda: (self._seq or 0) >= sequence, timeout_s)

    def wait_for_records(self, n: int, timeout_s: float) -> bool:
        """Wait until ``n`` more records have arrived; False after ``timeout_s``."""
        with self._new:
            target = self.received + n
            return self._new.wait_for(lambda: self.received >= target, timeout_s)

    def read(self, now: float | None = None) -> FTSample:
        """The latest reading, biased, with its age at ``now`` (``time.monotonic()`` by default)."""
        now = time.monotonic() if now is None else now
        with self._lock:
            raw, t, status, seq = self._raw.copy(), self._t, self._status, self._seq or 0
        age = now - t
        overload = bool(status) or bool((np.abs(raw) > self._limit).any())
        return FTSample(raw - self.bias, t, age, status, age > self.config.stale_after_s, overload, seq)

    def tare(self, n: int = 100, *, on_sensor: bool = False, timeout_s: float = 2.0, wait: bool = True) -> np.ndarray:
        """Zero the sensor under its present load: the mean of ``n`` fresh records becomes the bias
        (``on_sensor``: command 0x42, the sensor biases itself, and the master bias is cleared; ``wait``:
        for two records after it). Returns the master-side bias [N, N·m] (6,)."""
        if on_sensor:
            self._command(CMD_BIAS)
            self.bias = np.zeros(6)
            if wait and not self.wait_for_records(2, timeout_s):
                raise DriverError("Net F/T: no record after the bias command")
            return self.bias
        acc = np.zeros(6)
        for _ in range(n):
            if not self.wait_for_records(1, timeout_s):
                raise DriverError(f"Net F/T: tare got no record within {timeout_s} s")
            with self._lock:
                acc += self._raw
        self.bias = acc / n
        return self.bias

    def close(self) -> None:
        """Stop streaming and the receiver thread."""
        if self._sock is not None:
            try:
                self._command(CMD_STOP)
            except DriverError:
                pass
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None
