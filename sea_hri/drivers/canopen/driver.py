"""CANopen driver for CiA 402 SEA drives in cyclic synchronous torque mode (CST, mode 10).

Built on ``canopen`` (NMT, SDO, PDO configuration) and ``python-can`` (the bus). Start-up
(:meth:`CanopenDriver.open`), per drive:

1. NMT PRE-OPERATIONAL; identify the device over SDO (0x1000 must be a CiA 402 device, 0x6502
   must list CST);
2. SDO configuration: 0x6060 = 10 (CST), 0x1006 = period [µs], 0x60C2 = period [ms, index −3],
   0x605A = 6 (quick stop then stay in QUICK STOP ACTIVE: motor hold), 0x605E = 2 (fault reaction:
   quick stop ramp, not a free-wheeling motor), 0x6007 = 3 (abort connection option: quick stop),
   0x6072 (max torque, per mille) from the calibration; 0x6076 (motor rated torque, mN·m, the unit
   of every torque object) is read and must match the calibration. Not configured yet: anything
   that makes a drive *detect* the loss of its master (no heartbeat 0x1016/0x1017, no node
   guarding, no RPDO deadline), so 0x6007 never fires on a real drive (see
   :mod:`sea_hri.drivers.safety.safe_state`);
3. PDO mapping for the cyclic exchange, all synchronous (transmission type 1):
   RPDO1 (0x200 + id) = controlword 0x6040 (U16) + target torque 0x6071 (I16);
   TPDO1 (0x180 + id) = statusword 0x6041 (U16) + position actual 0x6064 (I32, motor encoder) +
   SYNC counter echo 0x2003 (U8); TPDO2 (0x280 + id) = velocity actual 0x606C (I32) +
   spring potentiometer 0x2001 (U16) + joint potentiometer 0x2002 (U16);
4. NMT OPERATIONAL; the CiA 402 state machine is walked to OPERATION ENABLED over SDO
   (:func:`~sea_hri.drivers.canopen.cia402.enable_step`, fault reset included); 0x6061 must read 10.

Cycle ``k`` (:meth:`read` then :meth:`write`): send SYNC with counter ``k mod 240 + 1``, wait
for both TPDOs of every drive (``tpdo_timeout_s``), convert with the
:class:`~sea_hri.drivers.calibration.ArmCalibration` (q from the joint potentiometer, q' its
filtered difference, θ and θ' from the motor encoder, τ_o from the spring potentiometer), then
send one RPDO per drive. TPDOs are paired with their SYNC by the counter echo in TPDO1 (and
TPDO2 by following the accepted TPDO1 of the same node, CAN keeps a sender's frame order): a
frame that answers an older SYNC (late) is discarded and counted, never taken for fresh data.
Drive faults are read from the statusword and EMCY (0x80 + id); a drive that leaves OPERATION
ENABLED on its own is reported as a fault (code 0xFF00), and so is a statusword that encodes no
CiA 402 state (code 0xFF01). A drive that does not reach OPERATION ENABLED at start-up raises
:class:`~sea_hri.core.errors.DriveFaultError` (node, error code, state). No frame at all for
``bus_lost_after_cycles`` consecutive cycles, or a send error, means the bus is lost; missing
frames of some drives only make the sample stale (the supervisor's watchdog decides).

Units at the interface: ``write(tau)`` takes motor torques reflected to the joint [N·m]; the
measurement is SI (rad, rad/s, N·m) with ``t = k T`` [s]. No force sensor: ``f_e`` is ``None``
(a controller with a force intent needs another sensor driver).
"""

from __future__ import annotations

import math
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import can
import canopen
import numpy as np
from canopen.sdo.exceptions import SdoCommunicationError, SdoError

from ...core.errors import ConfigError, DriveFaultError, DriverError
from ...core.measurement import Measurement
from ...core.protocols import DriverHealth, DriverInfo
from ..calibration import ArmCalibration, JointCalibration
from ..filters import DifferenceFilter
from .cia402 import CW_ENABLE_OPERATION, CW_QUICK_STOP, MODE_CST, State, decode_state, enable_step
from .od import EDS_PATH

_RPDO = struct.Struct("<Hh")
_TPDO1 = struct.Struct("<HiB")
_TPDO2 = struct.Struct("<iHH")
FAULT_NOT_ENABLED = 0xFF00  #: pseudo error code: the drive left OPERATION ENABLED by itself
FAULT_UNKNOWN_STATE = 0xFF01  #: pseudo error code: the statusword encodes no CiA 402 state

_FrameCallback = Callable[[int, bytearray, float], None]


@dataclass(frozen=True)
class CanopenDriverStats:
    """Counters of a :class:`CanopenDriver` since it was made (a snapshot).

    Attributes:
        cycles: Cycles read (SYNCs whose TPDOs were waited for).
        incomplete: Cycles whose TPDOs did not all arrive within the TPDO wait.
        send_errors: Frames python-can refused to send.
        late_frames: TPDOs discarded because they answered an older SYNC.
    """

    cycles: int = 0
    incomplete: int = 0
    send_errors: int = 0
    late_frames: int = 0


@dataclass(frozen=True)
class CanBusConfig:
    """python-can bus: ``interface`` (``"virtual"``, ``"socketcan"``, ...), ``channel``, ``bitrate`` [bit/s]."""

    interface: str = "virtual"
    channel: str = "sea-hri"
    bitrate: int = 1_000_000

    def __post_init__(self) -> None:
        if not self.interface or not isinstance(self.interface, str):
            raise ConfigError("bus key 'interface' must be a python-can interface name")
        if not isinstance(self.bitrate, int) or self.bitrate <= 0:
            raise ConfigError(f"bus key 'bitrate' must be a positive int, got {self.bitrate!r}")


@dataclass(frozen=True)
class DriveConfig:
    """One joint's drive: ``joint`` name, CANopen ``node_id`` (1..127), sensor ``calibration``."""

    joint: str
    node_id: int
    calibration: JointCalibration = field(default_factory=JointCalibration)

    def __post_init__(self) -> None:
        if not isinstance(self.node_id, int) or not 1 <= self.node_id <= 127:
            raise ConfigError(f"drive {self.joint!r}: key 'node_id' must be 1..127, got {self.node_id!r}")


@dataclass(frozen=True)
class CanopenDriverConfig:
    """Everything the CANopen driver needs; times in seconds.

    Attributes:
        bus: The CAN bus.
        drives: One entry per joint, in the robot's joint order.
        period_s: Cycle period (SYNC period) [s].
        tpdo_timeout_s: How long ``read`` waits for the TPDOs after SYNC (default 0.6 period).
        bus_lost_after_cycles: Consecutive cycles with no frame at all before the bus is lost.
        velocity_cutoff_hz: Cut-off of the q' estimate (filtered difference of the joint pot).
        sdo_timeout_s: SDO response timeout during start-up.
        enable_timeout_s: Time allowed to reach OPERATION ENABLED.
    """

    bus: CanBusConfig
    drives: tuple[DriveConfig, ...]
    period_s: float = 1e-3
    tpdo_timeout_s: float | None = None
    bus_lost_after_cycles: int = 2
    velocity_cutoff_hz: float = 30.0
    sdo_timeout_s: float = 0.5
    enable_timeout_s: float = 2.0

    def __post_init__(self) -> None:
        if not self.drives:
            raise ConfigError("driver config: key 'drives' must list at least one drive")
        ids = [d.node_id for d in self.drives]
        if len(set(ids)) != len(ids):
            raise ConfigError(f"driver config: duplicate node_id in drives {ids}")
        names = [d.joint for d in self.drives]
        if len(set(names)) != len(names):
            raise ConfigError(f"driver config: duplicate joint in drives {names}")
        if not (self.period_s > 0 and math.isfinite(self.period_s)) or self.period_s * 1e6 > 2**32 - 1:
            raise ConfigError(f"driver config: key 'period_s' must be positive, got {self.period_s!r}")
        if self.tpdo_timeout_s is not None and not self.tpdo_timeout_s > 0:
            raise ConfigError("driver config: key 'tpdo_timeout_s' must be positive")
        if not isinstance(self.bus_lost_after_cycles, int) or self.bus_lost_after_cycles < 1:
            raise ConfigError("driver config: key 'bus_lost_after_cycles' must be an int >= 1")

    @property
    def timeout_s(self) -> float:
        """Effective TPDO wait [s]."""
        return self.tpdo_timeout_s if self.tpdo_timeout_s is not None else 0.6 * self.period_s


class CanopenDriver:
    """:class:`~sea_hri.core.protocols.Driver` for CiA 402 SEA drives; see the module docstring."""

    def __init__(self, config: CanopenDriverConfig, eds: str | Path = EDS_PATH) -> None:
        self.config = config
        self.eds = str(eds)
        self.n = n = len(config.drives)
        self.cal = ArmCalibration([d.calibration for d in config.drives])
        names = tuple(d.joint for d in config.drives)
        self._node_ids = tuple(d.node_id for d in config.drives)
        self.info = DriverInfo(
            names,
            ("q", "dq", "theta", "dtheta", "tau_o"),
            {"q": "rad", "dq": "rad/s", "theta": "rad", "dtheta": "rad/s", "tau_o": "N·m", "tau": "N·m"},
            {
                "dq": f"filtered difference of the joint potentiometer, cut-off {config.velocity_cutoff_hz} Hz",
                "theta": "motor encoder through screw lead and drum radius",
                "tau_o": "spring potentiometer × spring rate × drum radius",
            },
            config.period_s,
        )
        self.health = DriverHealth()
        self.network: canopen.Network | None = None
        self.nodes: list[canopen.RemoteNode] = []
        self._status = np.zeros(n, dtype=np.int64)
        self._counts = np.zeros(n, dtype=np.int64)
        self._vel = np.zeros(n, dtype=np.int64)
        self._spring = np.zeros(n, dtype=np.int64)
        self._joint = np.zeros(n, dtype=np.int64)
        self._torque = np.zeros(n, dtype=np.int64)
        self._got = np.zeros((n, 2), dtype=bool)
        self._counter = -1  # counter byte of the SYNC of the current cycle
        self._node_ok = np.zeros(n, dtype=bool)  # TPDO1 of this node answered the current SYNC
        self._expected = 2 * n
        self._received = 0
        self._frames_this_cycle = 0
        self._lock = threading.Lock()
        self._all_in = threading.Event()
        self._emcy: dict[int, int] = {}
        self._dq = DifferenceFilter(n, config.period_s, config.velocity_cutoff_hz)
        self._silent_cycles = 0
        self._stopping = False
        self._last_k: int | None = None
        self._n_cycles = self._n_incomplete = self._n_send_errors = self._n_late_frames = 0

    @property
    def stats(self) -> CanopenDriverStats:
        """The counters so far."""
        return CanopenDriverStats(self._n_cycles, self._n_incomplete, self._n_send_errors, self._n_late_frames)

    # --- start-up -------------------------------------------------------------------------------
    def open(self) -> Measurement:
        cfg = self.config
        net = canopen.Network()
        kwargs: dict[str, Any] = {"interface": cfg.bus.interface, "channel": cfg.bus.channel}
        if cfg.bus.interface in ("virtual", "udp_multicast"):  # software buses: no bit rate
            kwargs["receive_own_messages"] = False
        else:
            kwargs["bitrate"] = cfg.bus.bitrate
        try:
            net.connect(**kwargs)
        except (can.CanError, OSError, ValueError) as exc:
            raise DriverError(f"cannot open CAN bus {cfg.bus.interface}:{cfg.bus.channel}: {exc}") from exc
        self.network = net
        node_id: int | None = None  # the node being brought up, for the error
        try:
            for d in cfg.drives:
                node_id = d.node_id
                node = net.add_node(d.node_id, self.eds)
                node.sdo.RESPONSE_TIMEOUT = cfg.sdo_timeout_s
                self.nodes.append(node)
                self._configure(d, node)
            for j, (node, nid) in enumerate(zip(self.nodes, self._node_ids)):
                node_id = nid
                net.subscribe(0x180 + nid, self._make_tpdo_cb(j, 0))
                net.subscribe(0x280 + nid, self._make_tpdo_cb(j, 1))
                net.subscribe(0x80 + nid, self._make_emcy_cb(j))
                node.nmt.state = "OPERATIONAL"
            for j, node in enumerate(self.nodes):
                node_id = self._node_ids[j]
                self._enable(j, node)
        except (SdoError, DriverError) as exc:
            self.nodes = []
            self.close()
            if isinstance(exc, DriverError):
                raise
            raise DriverError(f"SDO error during start-up (node {node_id}): {exc}", node=node_id) from exc
        self.write(np.zeros(self.n))
        m = None
        for _ in range(5):  # first cycle: not time-critical, wait up to 50 ms per try
            m = self.read(0, timeout_s=max(self.config.timeout_s, 0.05))
            if m is not None:
                break
        if m is None:
            self.close()
            raise DriverError(f"no cyclic data from the drives after start-up ({self.health.detail})")
        return m

    def _configure(self, d: DriveConfig, node: canopen.RemoteNode) -> None:
        where = f"drive of joint {d.joint!r} (node {d.node_id})"
        node.nmt.state = "PRE-OPERATIONAL"
        try:
            device_type = node.sdo[0x1000].raw
        except SdoCommunicationError as exc:
            raise DriverError(f"{where} does not answer SDO: {exc}", node=d.node_id) from exc
        if device_type & 0xFFFF != 402:
            raise DriverError(f"{where} is not a CiA 402 drive (0x1000 = 0x{device_type:08X})", node=d.node_id)
        if not node.sdo[0x6502].raw & (1 << 9):
            raise DriverError(f"{where} does not support cyclic synchronous torque mode (0x6502)", node=d.node_id)
        period_us = int(round(self.config.period_s * 1e6))
        node.sdo[0x6060].raw = MODE_CST
        node.sdo[0x1006].raw = period_us
        node.sdo[0x60C2][1].raw = max(1, min(255, int(round(self.config.period_s * 1e3))))
        node.sdo[0x60C2][2].raw = -3
        node.sdo[0x605A].raw = 6
        node.sdo[0x605E].raw = 2  # fault reaction: quick stop ramp, not "disable drive" (free-wheeling motor)
        node.sdo[0x6007].raw = 3
        rated = node.sdo[0x6076].raw * 1e-3
        if abs(rated - d.calibration.motor_rated_torque_Nm) > 5e-3 * d.calibration.motor_rated_torque_Nm:
            raise DriverError(
                f"{where}: motor rated torque 0x6076 = {rated:.6g} N·m but the calibration says "
                f"motor_rated_torque_Nm = {d.calibration.motor_rated_torque_Nm:.6g}",
                node=d.node_id,
            )
        node.sdo[0x6072].raw = int(d.calibration.max_torque_per_mille)
        node.rpdo.read(from_od=True)
        node.tpdo.read(from_od=True)
        rp = node.rpdo[1]
        rp.clear()
        rp.add_variable(0x6040)
        rp.add_variable(0x6071)
        rp.cob_id, rp.trans_type, rp.enabled = 0x200 + d.node_id, 1, True
        node.rpdo[2].cob_id, node.rpdo[2].enabled = 0x300 + d.node_id, False
        for k, objs in ((1, (0x6041, 0x6064, 0x2003)), (2, (0x606C, 0x2001, 0x2002))):
            tp = node.tpdo[k]
            tp.clear()
            for o in objs:
                tp.add_variable(o)
            tp.cob_id, tp.trans_type, tp.enabled = 0x80 + 0x100 * k + d.node_id, 1, True
        node.rpdo.save()
        node.tpdo.save()

    def _enable(self, j: int, node: canopen.RemoteNode) -> None:
        joint, nid = self.config.drives[j].joint, self._node_ids[j]
        deadline = time.monotonic() + self.config.enable_timeout_s
        cw = 0
        while True:
            statusword = node.sdo[0x6041].raw
            state = decode_state(statusword)
            if state is State.OPERATION_ENABLED:
                break
            if state is State.UNKNOWN:
                raise DriveFaultError(
                    f"drive of joint {joint!r} (node {nid}) reports statusword "
                    f"0x{statusword:04X}, which is no CiA 402 state",
                    node=nid,
                    code=self._emcy.get(j, FAULT_UNKNOWN_STATE),
                    state=state.value,
                )
            if time.monotonic() > deadline:
                raise DriveFaultError(
                    f"drive of joint {joint!r} (node {nid}) did not reach OPERATION_ENABLED (stuck in {state.value})",
                    node=nid,
                    code=self._emcy.get(j, 0),
                    state=state.value,
                )
            cw = enable_step(state, cw)
            node.sdo[0x6040].raw = cw
        mode = node.sdo[0x6061].raw
        if mode != MODE_CST:
            raise DriverError(f"drive of joint {joint!r} (node {nid}) runs mode {mode}, not CST ({MODE_CST})", node=nid)

    # --- cyclic ---------------------------------------------------------------------------------
    def _make_tpdo_cb(self, j: int, which: int) -> _FrameCallback:
        st = _TPDO1 if which == 0 else _TPDO2

        def cb(can_id: int, data: bytearray, timestamp: float) -> None:
            if len(data) < st.size:
                return
            a, b, c = st.unpack_from(data)
            with self._lock:
                self._frames_this_cycle += 1
                if which == 0:
                    self._node_ok[j] = c == self._counter
                    if not self._node_ok[j]:
                        self._n_late_frames += 1
                        return
                    self._status[j], self._counts[j] = a, b
                else:
                    if not self._node_ok[j]:
                        self._n_late_frames += 1
                        return
                    self._vel[j], self._spring[j], self._joint[j] = a, b, c
                if not self._got[j, which]:
                    self._got[j, which] = True
                    self._received += 1
                    if self._received == self._expected:
                        self._all_in.set()

        return cb

    def _make_emcy_cb(self, j: int) -> _FrameCallback:
        def cb(can_id: int, data: bytearray, timestamp: float) -> None:
            if len(data) >= 2:
                code = int.from_bytes(bytes(data[:2]), "little")
                if code:
                    self._emcy[j] = code

        return cb

    def _send(self, cob: int, data: bytes) -> bool:
        if self.network is None:
            return False
        try:
            self.network.send_message(cob, data)
            return True
        except (can.CanError, OSError, RuntimeError) as exc:
            self._n_send_errors += 1
            self.health.bus_ok = False
            self.health.detail = f"CAN send failed: {exc}"
            return False

    def read(self, k: int, timeout_s: float | None = None) -> Measurement | None:
        h = self.health
        timeout = self.config.timeout_s if timeout_s is None else timeout_s
        counter = k % 240 + 1
        with self._lock:
            self._got[:] = False
            self._node_ok[:] = False
            self._counter = counter
            self._received = 0
            self._frames_this_cycle = 0
            self._all_in.clear()
        if self.network is None or not self._send(0x80, bytes([counter])):
            h.fresh, h.bus_ok = False, False
            return None
        complete = self._all_in.wait(timeout)
        self._n_cycles += 1
        with self._lock:
            frames = self._frames_this_cycle
            status, counts = self._status.copy(), self._counts.copy()
            vel, spring, joint = self._vel.copy(), self._spring.copy(), self._joint.copy()
        if frames == 0:
            self._silent_cycles += 1
        else:
            self._silent_cycles = 0
        if self._silent_cycles >= self.config.bus_lost_after_cycles:
            h.bus_ok = False
            h.detail = f"no frame from any drive for {self._silent_cycles} cycles"
        if not complete:
            self._n_incomplete += 1
            h.fresh = False
            if h.bus_ok:
                h.detail = f"cycle {k}: TPDOs missing after {timeout * 1e3:.2f} ms"
            return None
        faults: dict[str, int] = {}
        for j, d in enumerate(self.config.drives):
            state = decode_state(int(status[j]))
            if state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
                faults[d.joint] = self._emcy.get(j, 0xFFFF)
            elif state is State.UNKNOWN:
                faults[d.joint] = FAULT_UNKNOWN_STATE
            elif state is not State.OPERATION_ENABLED and not self._stopping:
                faults[d.joint] = FAULT_NOT_ENABLED
        h.faults = faults
        h.fresh = True
        cal = self.cal
        q = cal.q(joint)
        steps = 1 if self._last_k is None else max(1, k - self._last_k)
        if self._last_k is None:
            self._dq.reset(q)
        dq = self._dq.update(q, steps).copy()
        self._last_k = k
        return Measurement(k * self.config.period_s, q, dq, cal.theta(counts), cal.dtheta(vel), None, cal.tau_o(spring))

    def write(self, tau: np.ndarray) -> None:
        if self.network is None:
            return
        raw = self.cal.torque_raw(tau)
        cw = CW_QUICK_STOP if self._stopping else CW_ENABLE_OPERATION
        for j in range(len(self.nodes)):
            self._send(0x200 + self._node_ids[j], _RPDO.pack(cw, 0 if self._stopping else int(raw[j])))

    def safe_stop(self) -> None:
        self._stopping = True
        self.write(np.zeros(self.n))

    def close(self) -> None:
        if self.network is None:
            return
        try:
            if self.nodes:
                self.safe_stop()
                self._send(0x80, bytes([(self._last_k or 0) % 240 + 2]))  # the drives latch the quick stop
        finally:
            try:
                self.network.disconnect()
            except Exception:
                pass
            self.network = None
