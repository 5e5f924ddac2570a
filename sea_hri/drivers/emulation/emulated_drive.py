"""CiA 402 SEA drives emulated on a CAN bus, with the SEA physics of the plant behind them.

:class:`EmulatedArm` puts one canopen :class:`~canopen.LocalNode` per joint (object dictionary:
the shipped ``od/sea_drive.eds``) on a python-can bus (the ``virtual`` interface by default) and
one :class:`~sea_hri.sim.plant.ElasticJointPlant` for the whole arm behind them: each node exposes
its joint. The nodes speak the protocol a real drive speaks: NMT (pre-operational / operational),
SDO (the configuration the master writes, PDO mapping included, is stored in the node and read
back when the node goes operational), the CiA 402 state machine (:mod:`sea_hri.drivers.canopen.cia402`,
through SDO or RPDO controlwords), cyclic synchronous torque mode and SYNC-driven PDOs.

One SYNC is one drive cycle, for every node at once:

1. the plant is advanced by the periods that were skipped since the previous SYNC (read from
   the SYNC counter; the last torque is held over them, as a drive holds its target);
2. every node samples its sensors (encoder, spring and joint potentiometers, quantised by the
   :class:`~sea_hri.drivers.calibration.ArmCalibration`) and sends its TPDOs;
3. every node latches the last RPDO (controlword, target torque); with an RPDO deadline
   configured (RPDO1 event timer 0x1400:5 [ms], monitoring starts at the first RPDO) a node whose
   RPDO is older than the deadline *in SYNC time* reports EMCY 0x8250 (RPDO timeout) and reacts as
   its abort connection option code 0x6007 says;
4. the plant is advanced one period (0x1006) with the latched torques (see "Torque per state").

So the torque the master sends after SYNC k acts over ``[t_{k+1}, t_{k+2})``. Physics time is
the SYNC count times the period, not the wall clock: runs are deterministic even when Python is
slower than real time. Fault injection: :meth:`inject_fault`, :meth:`cut_bus`, :meth:`drop_tpdos`, and the safe
torque off input (:meth:`set_sto`: power stage cut at once, FAULT with error code and EMCY 0x5400, brake only
where configured).

Loss of the master (CiA 301 heartbeat consumer): a node whose 0x1016:1 names a producer (bits
16-23) and a time (bits 0-15, ms) starts monitoring at the first heartbeat (COB-ID 0x700 + id)
it hears; no heartbeat for that long *of wall time* (a watchdog thread checking every tenth of
the consumer time, at most every 10 ms, as on a drive's own
clock: physics stops with the SYNCs, the drive's monitoring does not) is a heartbeat event:
EMCY 0x8130 and the 0x6007 reaction (0 none, 1 fault, 2 disable voltage, 3 quick stop). A node
that was not configured does **nothing**: it keeps applying its last target torque, as a real
drive in CST does (:attr:`comm_events` lists what each node detected). Node guarding (CiA 301), for a
drive without a heartbeat consumer: with a guard time (0x100C, ms) and a life time factor (0x100D)
written, a node that has heard one guarding request (an RTR on 0x700 + its id; it answers each with
its NMT state and the toggle bit) and then none for guard time x life time factor (wall time, the
same watchdog) reports EMCY 0x8130 (life guard error) and reacts as 0x6007 says.

Torque per state (what a CiA 402 power stage does): OPERATION ENABLED in CST applies the target
torque (clipped at 0x6072); QUICK STOP ACTIVE (and FAULT REACTION ACTIVE with a fault reaction
0x605E != 0) keep the power stage on and hold the motor (:mod:`sea_hri.drivers.safety.safe_state`);
every other state, FAULT included, has the power stage **off**: zero motor torque, the ball screw
back-drives and the link falls, unless the holding brake is applied. The brake (``brake=True``:
the actuator has one) is applied when brake automation is on (0x2010 = 1, vendor-specific) and
the power stage is off, or when the master sets bit 0 of the digital outputs (0x60FE:1, enabled
in the bit mask 0x60FE:2); an applied brake is modelled as the motor hold law (the motor does
not turn). With a quick-stop deceleration written (0x6085, encoder increments/s², the acceleration
unit of the velocity 0x606C) a motor entering QUICK STOP ACTIVE (or FAULT REACTION ACTIVE with
0x605E = 2, the quick-stop ramp) is decelerated at that rate to standstill and then held there (the
hold law tracks the ramp); without it the motor is held where it is at once. (A ramp of the *torque*
towards the hold torque was tried first: a torque-rate limit inside the stiff hold loop made it
oscillate with a growing amplitude, past 100 N·m within 0.3 s, so it is not what a drive can do.)
"""

from __future__ import annotations

import argparse
import signal
import struct
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import canopen
import numpy as np
from canopen.pdo.base import PdoMap, PdoMaps
from canopen.sdo import SdoAbortedError

from ...core.errors import ConfigError, DriverError
from ...model.loading import load_robot
from ...model.robot import SEARobot
from ...sim.plant import ElasticJointPlant, PlantConfig
from ..calibration import ArmCalibration, JointCalibration
from ..canopen.cia402 import CW_DISABLE_VOLTAGE, MODE_CST, DriveStateMachine, State
from ..canopen.error_codes import EMCY_HEARTBEAT, EMCY_RPDO_TIMEOUT, EMCY_STO
from ..canopen.od import EDS_PATH
from ..canopen.profile import DriveProfile, SensorChannels, object_dictionary, shipped_profile
from ..safety.safe_state import DEFAULT_HOLD, HeldMotors, MotorHold

_FMT = {(8, False): "B", (8, True): "b", (16, False): "H", (16, True): "h", (32, False): "I", (32, True): "i"}
_SIGNED = {canopen.objectdictionary.INTEGER8, canopen.objectdictionary.INTEGER16, canopen.objectdictionary.INTEGER32}


_FrameCallback = Callable[[int, bytearray, float], None]
DOUT_BRAKE = 0x1  #: CiA 402 0x60FE:1 bit 0: set brake
_NMT_STATE = {"INITIALISING": 0x00, "STOPPED": 0x04, "OPERATIONAL": 0x05, "PRE-OPERATIONAL": 0x7F}
HEARTBEAT_TICK_S = 0.01  #: longest period of the heartbeat consumers' check [s] (wall time)


@dataclass(frozen=True)
class CommEvent:
    """A node detected the loss of its master.

    Attributes:
        node_id: The node. code: EMCY code (0x8130 heartbeat or life guarding, 0x8250 RPDO deadline).
        k: Period index of the last SYNC the node had heard. wall: ``time.monotonic()`` of the detection [s].
        silent_s: How long the master had been silent when detected [s] (wall time for the heartbeat,
            SYNC time for the RPDO deadline).
        abort_option: The 0x6007 value applied. before, after: CiA 402 state before and after the reaction.
    """

    node_id: int
    code: int
    k: int
    wall: float
    silent_s: float
    abort_option: int
    before: State
    after: State


def _default(node: canopen.LocalNode, index: int) -> int:
    """The EDS default of a plain variable (0 when the object or its default is absent)."""
    obj = node.object_dictionary.get(index)
    return int(obj.default or 0) if isinstance(obj, canopen.objectdictionary.ODVariable) else 0


def _check_mapping(node: canopen.LocalNode, value: int) -> None:
    """A PDO mapping entry written to ``node`` (0x16xx / 0x1Axx, sub >= 1): the object must exist (SDO abort
    0x06020000) and be PDO-mappable (0x06040041), as a real drive checks."""
    if not value:
        return
    index, sub = (value >> 16) & 0xFFFF, (value >> 8) & 0xFF
    obj = node.object_dictionary.get(index)
    if obj is not None and not isinstance(obj, canopen.objectdictionary.ODVariable):
        obj = obj.get(sub) if sub in obj else None
    if obj is None:
        raise SdoAbortedError(0x06020000)
    if not obj.pdo_mappable:
        raise SdoAbortedError(0x06040041)


def _stored(node: canopen.LocalNode, index: int, sub: int) -> int:
    """The value a local node holds at ``index:sub`` (what the master wrote, else the default; 0 if absent)."""
    obj = node.object_dictionary.get(index)
    if not isinstance(obj, (canopen.objectdictionary.ODRecord, canopen.objectdictionary.ODArray)) or sub not in obj:
        return 0
    return int.from_bytes(node.get_data(index, sub), "little")


def _maps(maps: PdoMaps | None) -> list[PdoMap]:
    """The PDO maps of a node's TPDO or RPDO set (none before the node has one)."""
    return [] if maps is None else list(maps.values())


def _layout(node: canopen.LocalNode, pdo_map: PdoMap) -> tuple[int, struct.Struct, list[tuple[int, int]]]:
    """(COB-ID, struct, [(index, subindex), ...]) of a byte-aligned PDO map."""
    fmt = "<"
    indices: list[tuple[int, int]] = []
    for var in pdo_map.map:
        if var.length not in (8, 16, 32) or var.offset is None or var.offset % 8:
            raise DriverError(
                f"node {node.id}: unsupported PDO mapping of 0x{var.index:04X} ({var.length} bits)", node=node.id
            )
        fmt += _FMT[(var.length, var.od.data_type in _SIGNED)]
        indices.append((var.index, var.subindex))
    if pdo_map.cob_id is None:
        raise DriverError(f"node {node.id}: PDO map without a COB-ID", node=node.id)
    return pdo_map.cob_id, struct.Struct(fmt), indices


class _RemoteFrames(can.Listener):
    """python-can listener passing the id of every remote frame (RTR) to ``on_rtr``."""

    def __init__(self, on_rtr: Callable[[int], None]) -> None:
        self.on_rtr = on_rtr

    def on_message_received(self, msg: can.Message) -> None:
        if msg.is_remote_frame:
            self.on_rtr(msg.arbitration_id)


class _Drive:
    """State of one emulated node."""

    def __init__(self, node: canopen.LocalNode, joint: str, profile: DriveProfile) -> None:
        self.node = node
        self.joint = joint
        self.profile = profile
        self.sm = DriveStateMachine()
        self.mode = 0
        self.rx: dict[tuple[int, int], int] = {}  # latest RPDO values by (index, subindex)
        self.rx_fresh = False
        self.last_rx_k: int | None = None  # period index of the last latched RPDO
        self.rpdo_deadline_s = 0.0  # RPDO1 event timer (0x1400:5); 0: no deadline monitoring
        self.rpdo_lost = False
        self.target_raw = 0
        self.abort_option = _default(node, 0x6007)  # 0x6007 abort connection option code
        self.fault_reaction = _default(node, 0x605E)  # 0x605E fault reaction option code
        self.brake_automation = False  # the profile's brake automation object (0x2010 on the shipped drive)
        self.digital_outputs = self.digital_mask = 0  # 0x60FE:1, :2
        self.hb_producer = 0  # 0x1016:1 bits 16-23
        self.hb_timeout_s = 0.0  # 0x1016:1 bits 0-15 [ms]; 0: not monitored
        self.hb_last_wall: float | None = None
        self.hb_lost = False
        self.guard_time_s = 0.0  # 0x100C [ms] -> s; with 0x100D: node guarding (life guarding on this node)
        self.life_time_factor = 0  # 0x100D
        self.guard_last_wall: float | None = None  # last guarding request (RTR) heard
        self.guard_lost = False
        self.guard_toggle = 0  # bit 7 of the guarding reply, toggled by every reply (CiA 301)
        self.max_torque = 32767  # 0x6072 [per mille], written by the master
        self.sto = False  # the safe torque off input is active: power stage cut in hardware
        self.qs_decel_raw = 0  # 0x6085 quick-stop deceleration [inc/s^2]; 0: the motor is held where it is at once
        self.qs_v: float | None = None  # quick-stop ramp: reference motor velocity [rad/s] (None: not ramping)
        self.tpdos: list[tuple[int, struct.Struct, list[tuple[int, int]]]] = []
        self.rpdos: dict[int, tuple[struct.Struct, list[tuple[int, int]]]] = {}
        self.values: dict[tuple[int, int], int] = {}  # sampled raw objects for TPDO / SDO reads


class EmulatedArm:
    """Emulated CANopen SEA drives for every joint of ``robot``; see the module docstring.

    Args:
        robot: The robot; one plant for the whole arm.
        node_ids: CANopen node id of each joint's drive, in joint order.
        calibration: Sensor chain of each joint (raw readings are produced through its inverse).
        channel: python-can channel; interface: python-can interface (``"virtual"``).
        period_s: Drive cycle used before the master writes 0x1006.
        plant_config: Plant integration (its ``control_dt_s`` is overridden by the cycle period).
        q0: Initial joint angles (default ``robot.q0``); the motors start at static equilibrium.
        hold: Motor hold gains (safe state).
        external_force: ``f(t, plant) -> f_e`` (a human) or None.
        brake: The actuators have a holding brake (applied only as configured: 0x2010, 0x60FE).
        on_sample: ``f(sync_number, plant)`` at every SYNC when the sensors are sampled, before the TPDOs
            go out (an emulated force sensor sends its record of the same instant).
        eds: The drives' object dictionary (the shipped ``od/sea_drive.eds``, or ``od/cia402_standard.eds``:
            the standard objects only).
        profile: The drive family emulated (one for all drives, or one per drive; default the shipped drive's,
            :mod:`~sea_hri.drivers.canopen.profile`): where the drive puts the potentiometers, its SYNC echo
            and brake automation, its velocity unit. Its objects the EDS lacks are added to the drive's object
            dictionary; any other object the EDS lacks is an SDO abort (0x06020000), as on a real drive.
    """

    def __init__(
        self,
        robot: SEARobot,
        node_ids: Sequence[int],
        calibration: ArmCalibration,
        *,
        channel: str = "sea-hri",
        interface: str = "virtual",
        period_s: float = 1e-3,
        plant_config: PlantConfig | None = None,
        q0: np.ndarray | None = None,
        hold: MotorHold = DEFAULT_HOLD,
        external_force: Callable[[float, ElasticJointPlant], np.ndarray | None] | None = None,
        eds: str | Path = EDS_PATH,
        brake: bool = True,
        on_sample: Callable[[int, ElasticJointPlant], None] | None = None,
        profile: DriveProfile | Sequence[DriveProfile] | None = None,
    ) -> None:
        if len(node_ids) != robot.n:
            raise ConfigError(f"EmulatedArm: {len(node_ids)} node ids for {robot.n} joints")
        if calibration.n != robot.n:
            raise ConfigError(f"EmulatedArm: calibration has {calibration.n} joints, robot {robot.n}")
        self.robot = robot
        self.cal = calibration
        if profile is None:
            profile = shipped_profile()
        self.profiles = tuple(profile) if isinstance(profile, Sequence) else (profile,) * robot.n
        if len(self.profiles) != robot.n:
            raise ConfigError(f"EmulatedArm: {len(self.profiles)} drive profiles for {robot.n} joints")
        self.sensors = SensorChannels(self.profiles, calibration.joints)
        self._rad_per_inc = np.abs(self.cal.dtheta(np.ones(robot.n)))  # θ [rad] per encoder increment
        self._qs_ff = np.zeros(robot.n)  # quick-stop ramp: damping feed-forward D θ'_ref [N·m]
        self.channel, self.interface = channel, interface
        self.node_ids = tuple(int(i) for i in node_ids)
        self.period_s = period_s
        self._plant_config = plant_config or PlantConfig()
        self._q0 = robot.q0 if q0 is None else np.asarray(q0, dtype=float)
        self.brake = brake
        self.on_sample = on_sample
        self.on_stop: list[Callable[[], None]] = []  #: called by :meth:`stop` (attached emulators)
        self.external_force = external_force
        self.eds = str(eds)
        self.network: canopen.Network | None = None
        self.plant: ElasticJointPlant | None = None
        self.drives: list[_Drive] = []
        self.lock = threading.RLock()
        self._synced = threading.Condition(self.lock)  # notified after every SYNC's drive cycle
        self._tx_frames: dict[int, int] = {}  # SYNC number (1, 2, ...) -> TPDO frames sent for it
        self.sync_count = 0
        self.cycles = 0
        self.k = -1  # period index of the current SYNC (0 at the first)
        self._last_counter: int | None = None
        self._tau = np.zeros(robot.n)
        self._held = HeldMotors(hold, robot.n, held=False)
        self._free = np.ones(robot.n, dtype=bool)  # power stage off and no brake: zero motor torque
        self._cut = False
        self._drop_tpdos = 0
        self._drop_only: int | None = None
        self._pending_faults: list[tuple[int, int]] = []
        self.state_log: list[tuple[int, tuple[str, ...]]] = []  # (sync count, states) on every change
        self.exception: BaseException | None = None
        self.comm_events: list[CommEvent] = []  #: every loss of the master a node detected
        self._guarded: dict[int, _Drive] = {}  # COB-ID 0x700 + id of each node -> the node (node guarding)
        self._hb_subscribed: set[int] = set()
        self._stop_watchdog = threading.Event()
        self._watchdog: threading.Thread | None = None

    # --- life cycle -----------------------------------------------------------------------------
    def start(self) -> EmulatedArm:
        """Connect to the bus and bring up the nodes (NMT pre-operational, CiA 402 SWITCH ON DISABLED)."""
        self.plant = ElasticJointPlant(
            self.robot,
            PlantConfig(
                control_dt_s=self.period_s, dt_s=self._dt_for(self.period_s), integrator=self._plant_config.integrator
            ),
        )
        self.plant.reset(self._q0)
        self._held.theta_hold[:] = self.plant.theta
        self.network = canopen.Network()
        self.network.connect(interface=self.interface, channel=self.channel, receive_own_messages=False)
        for nid, name, prof in zip(self.node_ids, self.robot.joint_names, self.profiles):
            node = canopen.LocalNode(nid, object_dictionary(self.eds, nid, prof))
            self.network.add_node(node)
            d = _Drive(node, name, prof)
            node.add_read_callback(self._make_read_cb(d))
            node.add_write_callback(self._make_write_cb(d))
            node.nmt.state = "PRE-OPERATIONAL"
            self.drives.append(d)
        self.network.subscribe(0, self._on_nmt)
        self.network.subscribe(0x80, self._on_sync)
        # canopen drops remote frames: the guarding requests (RTRs) are taken from python-can directly
        assert self.network.notifier is not None
        self._guarded = {0x700 + int(d.node.id or 0): d for d in self.drives}
        self.network.notifier.add_listener(_RemoteFrames(self._on_guarding_request))
        self._update_hold()
        self._sample()
        self._log_states()
        self._watchdog = threading.Thread(target=self._heartbeat_watchdog, daemon=True, name="emulated-hb-consumer")
        self._watchdog.start()
        return self

    def _heartbeat_watchdog(self) -> None:
        """Heartbeat consumers of every node, on wall time (the drive's own clock)."""
        while not self._stop_watchdog.wait(self._heartbeat_tick()):
            now = time.monotonic()
            with self.lock:
                for d in self.drives:
                    if d.hb_timeout_s > 0 and d.hb_last_wall is not None and not d.hb_lost:
                        if now - d.hb_last_wall > d.hb_timeout_s:
                            d.hb_lost = True
                            self._abort_connection(d, EMCY_HEARTBEAT, now - d.hb_last_wall)
                    life = d.guard_time_s * d.life_time_factor
                    if life > 0 and d.guard_last_wall is not None and not d.guard_lost:
                        if now - d.guard_last_wall > life:  # life guarding event (CiA 301)
                            d.guard_lost = True
                            self._abort_connection(d, EMCY_HEARTBEAT, now - d.guard_last_wall)

    def _heartbeat_tick(self) -> float:
        """Check period of the consumers [s]: a tenth of the shortest consumer time, at most HEARTBEAT_TICK_S."""
        times = [d.hb_timeout_s for d in self.drives if d.hb_timeout_s > 0]
        times += [d.guard_time_s * d.life_time_factor for d in self.drives if d.guard_time_s * d.life_time_factor > 0]
        return min([HEARTBEAT_TICK_S] + [t / 10 for t in times])

    def _abort_connection(self, d: _Drive, code: int, silent_s: float) -> None:
        """The node lost its master (``code``: EMCY 0x8130 heartbeat, 0x8250 RPDO timeout): EMCY, then
        the reaction its abort connection option code (0x6007) configures."""
        before = d.sm.state
        if d.abort_option == 1:
            d.sm.fault(code)
        elif d.abort_option == 2:
            d.sm.controlword(CW_DISABLE_VOLTAGE)
        elif d.abort_option == 3:
            d.sm.quick_stop()
        if not self._cut and self.network is not None:
            d.node.emcy.send(code, 0x10)  # error register bit 4: communication error
        self._update_hold()
        self._log_states()
        self.comm_events.append(
            CommEvent(int(d.node.id or 0), code, self.k, time.monotonic(), silent_s, d.abort_option, before, d.sm.state)
        )

    def stop(self) -> None:
        """Stop the heartbeat watchdog and what is attached (:attr:`on_stop`), disconnect from the bus."""
        for f in self.on_stop:
            f()
        self.on_stop.clear()
        self._stop_watchdog.set()
        if self._watchdog is not None:
            self._watchdog.join()
            self._watchdog = None
        if self.network is not None:
            try:
                self.network.disconnect()
            finally:
                self.network = None

    def __enter__(self) -> EmulatedArm:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _plant(self) -> ElasticJointPlant:
        """The plant (it exists from :meth:`start` on)."""
        if self.plant is None:
            raise DriverError("EmulatedArm: not started")
        return self.plant

    def _net(self) -> canopen.Network:
        """The bus (connected from :meth:`start` to :meth:`stop`)."""
        if self.network is None:
            raise DriverError("EmulatedArm: not connected")
        return self.network

    def _dt_for(self, period: float) -> float:
        dt = min(self._plant_config.dt_s, period)
        steps = max(1, round(period / dt))
        return period / steps

    # --- fault injection ------------------------------------------------------------------------
    def inject_fault(self, joint: str, code: int = 0x2310) -> None:
        """The drive of ``joint`` faults at the next SYNC (0x2310: continuous over-current)."""
        names = list(self.robot.joint_names)
        if joint not in names:
            raise ConfigError(f"unknown joint {joint!r}")
        with self.lock:
            self._pending_faults.append((names.index(joint), code))

    def set_sto(self, active: bool = True, joint: str | None = None) -> None:
        """Open (``active``) or close the safe torque off input of every drive (an STO circuit cuts them all)
        or of ``joint``'s, now (a hardware input: no SYNC needed). Active: the power stage is cut at once (no
        quick-stop ramp, the fault reaction 0x605E cannot apply), the drive enters FAULT with error code 0x5400
        (0x603F, statusword FAULT) and sends EMCY 0x5400; the holding brake engages only where it is configured
        (brake automation, 0x60FE). A fault reset does not clear it while the input is active; closed again, the
        drive stays in FAULT until the master resets it."""
        names = list(self.robot.joint_names)
        if joint is not None and joint not in names:
            raise ConfigError(f"unknown joint {joint!r}")
        with self.lock:
            for j in range(len(names)) if joint is None else [names.index(joint)]:
                d = self.drives[j]
                if active and not d.sto and not self._cut and self.network is not None:
                    d.node.emcy.send(EMCY_STO, 0x01)
                d.sto = active
            self._sto_fault()
            self._update_hold()
            self._log_states()

    def cut_bus(self, cut: bool = True) -> None:
        """Cut (or restore) the wire between master and drives: nothing sent, no RPDO heard.

        SYNC frames still clock the physics (the arm keeps moving while the master is deaf).
        """
        self._cut = cut

    def drop_tpdos(self, cycles: int, joint: str | None = None) -> None:
        """Drop the TPDOs of the next ``cycles`` SYNCs, of every drive or of ``joint``'s only
        (stale measurements at the master; dropping every drive's looks like a lost bus)."""
        names = list(self.robot.joint_names)
        if joint is not None and joint not in names:
            raise ConfigError(f"unknown joint {joint!r}")
        with self.lock:
            self._drop_tpdos = int(cycles)
            self._drop_only = None if joint is None else names.index(joint)

    # --- views ----------------------------------------------------------------------------------
    def states(self) -> tuple[State, ...]:
        """CiA 402 state of each drive."""
        return tuple(d.sm.state for d in self.drives)

    @property
    def hold(self) -> MotorHold:
        """The motor hold gains (safe state)."""
        return self._held.gains

    @property
    def holding(self) -> np.ndarray:
        """Per joint: True when the motor is held (power stage on but not running, or brake applied)."""
        return self._held.held.copy()

    @property
    def free(self) -> np.ndarray:
        """Per joint: True when the motor free-wheels (power stage off and no brake applied)."""
        return self._free.copy()

    @property
    def hold_since(self) -> list[int | None]:
        """Per joint: the period index from which the motor is held (None: running, or held since start-up)."""
        return list(self._held.since)

    # --- callbacks (notifier thread) ------------------------------------------------------------
    def _make_read_cb(self, d: _Drive) -> Callable[[int, int, Any], int | None]:
        def cb(index: int, subindex: int, od: Any) -> int | None:
            if index == 0x6041:
                return d.sm.statusword()
            if index == 0x6061:
                return d.mode
            if index == 0x603F:
                return d.sm.error_code
            return d.values.get((index, subindex))

        return cb

    def _make_write_cb(self, d: _Drive) -> Callable[[int, int, Any, bytes], None]:
        def cb(index: int, subindex: int, od: Any, data: bytes) -> None:
            value = od.decode_raw(data)
            with self.lock:
                if index == 0x6040:
                    d.sm.controlword(value)
                    self._sto_fault()  # no fault reset while the STO input is active
                    self._update_hold()
                    self._log_states()
                elif index == 0x6060:
                    d.mode = value
                elif index == 0x605A:
                    d.sm.quick_stop_option = value
                elif index == 0x6007:
                    d.abort_option = value
                elif index == 0x605E:
                    d.fault_reaction = value
                elif d.profile.brake_automation is not None and (index, subindex) == d.profile.brake_automation[0].key:
                    d.brake_automation = value == d.profile.brake_automation[1]
                    self._update_hold()
                elif (0x1600 <= index <= 0x17FF or 0x1A00 <= index <= 0x1BFF) and subindex >= 1:
                    _check_mapping(d.node, value)
                elif index == 0x60FE:
                    if subindex == 1:
                        d.digital_outputs = value
                    elif subindex == 2:
                        d.digital_mask = value
                    self._update_hold()
                elif index == 0x6071:
                    d.target_raw = value
                elif index == 0x1016 and subindex == 1:
                    producer, ms = (value >> 16) & 0x7F, value & 0xFFFF
                    d.hb_producer, d.hb_timeout_s = producer, ms * 1e-3
                    d.hb_last_wall, d.hb_lost = None, False
                    if ms and producer and producer not in self._hb_subscribed:
                        self._hb_subscribed.add(producer)
                        self._net().subscribe(0x700 + producer, self._make_heartbeat_cb(producer))
                elif index == 0x6072:
                    d.max_torque = value
                elif index == 0x100C:
                    d.guard_time_s = value * 1e-3
                    d.guard_last_wall, d.guard_lost = None, False
                elif index == 0x100D:
                    d.life_time_factor = value
                    d.guard_last_wall, d.guard_lost = None, False
                elif index == 0x6085:
                    d.qs_decel_raw = value
                elif index == 0x1006 and value > 0:
                    self._set_period(value * 1e-6)

        return cb

    def _make_heartbeat_cb(self, producer: int) -> _FrameCallback:
        def cb(can_id: int, data: bytearray, timestamp: float) -> None:
            if self._cut:
                return
            now = time.monotonic()
            with self.lock:
                for d in self.drives:
                    if d.hb_producer == producer and d.hb_timeout_s > 0:
                        d.hb_last_wall, d.hb_lost = now, False

        return cb

    def _on_guarding_request(self, can_id: int) -> None:
        """Node guarding on a node: a guarding request (RTR on 0x700 + id) restarts its life time; the node
        answers with its NMT state and the toggle bit (notifier thread)."""
        d = self._guarded.get(can_id)
        if d is None or self._cut:
            return
        try:
            with self.lock:
                d.guard_last_wall, d.guard_lost = time.monotonic(), False
                reply = bytes([d.guard_toggle | _NMT_STATE.get(d.node.nmt.state, 0x7F)])
                d.guard_toggle ^= 0x80
            if self.network is not None:
                self.network.send_message(can_id, reply)
        except BaseException as exc:
            self.exception = exc

    def _set_period(self, period: float) -> None:
        if abs(period - self.period_s) > 1e-12:
            old = self._plant()
            st = (old.q, old.dq, old.theta, old.dtheta)
            self.period_s = period
            self.plant = ElasticJointPlant(
                self.robot,
                PlantConfig(control_dt_s=period, dt_s=self._dt_for(period), integrator=self._plant_config.integrator),
            )
            self.plant.reset(*st)

    def _on_nmt(self, can_id: int, data: bytearray, timestamp: float) -> None:
        try:
            for d in self.drives:
                if d.node.nmt.state == "INITIALISING":
                    d.node.nmt.state = "PRE-OPERATIONAL"  # a device enters pre-operational by itself
                if d.node.nmt.state == "OPERATIONAL" and not d.tpdos:
                    self._configure_pdos(d)
                elif d.node.nmt.state != "OPERATIONAL" and d.tpdos:
                    for cob in d.rpdos:
                        self._net().unsubscribe(cob)
                    d.tpdos, d.rpdos = [], {}
        except BaseException as exc:
            self.exception = exc

    def _configure_pdos(self, d: _Drive) -> None:
        """Read the PDO configuration the master wrote (SDO -> this node's store) and subscribe."""
        d.node.tpdo.read()
        d.node.rpdo.read()
        d.tpdos = [_layout(d.node, m) for m in _maps(d.node.tpdo.map) if m.enabled and m.map]
        d.rpdo_deadline_s = _stored(d.node, 0x1400, 5) * 1e-3
        d.last_rx_k, d.rpdo_lost = None, False
        for m in _maps(d.node.rpdo.map):
            if m.enabled and m.map:
                cob, st, idx = _layout(d.node, m)
                d.rpdos[cob] = (st, idx)
                self._net().subscribe(cob, self._make_rpdo_cb(d))

    def _make_rpdo_cb(self, d: _Drive) -> _FrameCallback:
        def cb(can_id: int, data: bytearray, timestamp: float) -> None:
            if self._cut:
                return
            st, idx = d.rpdos[can_id]
            if len(data) < st.size:
                return
            with self.lock:
                for i, v in zip(idx, st.unpack_from(data)):
                    d.rx[i] = v
                d.rx_fresh = True

        return cb

    def _on_sync(self, can_id: int, data: bytearray, timestamp: float) -> None:
        try:
            with self.lock:
                self._sync(bytes(data))
        except BaseException as exc:
            self.exception = exc
        finally:
            with self._synced:
                self._synced.notify_all()

    def _wait_cycle(self, reached: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (wall time, at most ``timeout_s``) until ``reached()`` after a drive cycle; whether it was.
        Raises :class:`DriverError` when the emulator failed."""
        with self._synced:
            ok = self._synced.wait_for(lambda: reached() or self.exception is not None, timeout_s)
        if self.exception is not None:
            raise DriverError(f"EmulatedArm failed: {self.exception!r}") from self.exception
        return ok

    def lockstep_barrier(self, sync_number: int, timeout_s: float = 30.0) -> int:
        """Wait until the ``sync_number``-th SYNC (1, 2, ...) has been through the drive cycle; return how
        many TPDO frames the drives sent for it (the master then waits for exactly those: a lock-step
        run gives the same result under any machine load). Raises :class:`DriverError` after
        ``timeout_s`` of wall time (the emulator is dead) or when the emulator failed."""
        if not self._wait_cycle(lambda: self.sync_count >= sync_number, timeout_s):
            raise DriverError(f"EmulatedArm: SYNC {sync_number} not processed after {timeout_s} s")
        with self.lock:  # the drive cycle writes _tx_frames under it
            return self._tx_frames.pop(sync_number, 0)

    def wait_for_period(self, k: int, timeout_s: float = 10.0) -> None:
        """Wait until the drive cycle has reached period ``k`` (:attr:`k`, read from the SYNC counter): the
        emulator's thread takes the SYNCs on the bus after the master sent them, later on a loaded machine.
        Raises :class:`DriverError` after ``timeout_s`` of wall time or when the emulator failed."""
        if not self._wait_cycle(lambda: self.k >= k, timeout_s):
            raise DriverError(f"EmulatedArm: period {k} not reached after {timeout_s} s (at {self.k})")

    # --- the drive cycle ------------------------------------------------------------------------
    def _sync(self, data: bytes) -> None:
        self.sync_count += 1
        elapsed = 1
        if data:
            c = data[0]
            if self._last_counter is not None:
                elapsed = (c - self._last_counter) % 240 or 240
            self._last_counter = c
        self.k = 0 if self.k < 0 else self.k + elapsed
        for _ in range(elapsed - 1):  # periods the master skipped: hold the last torque
            self._step()
        for j, code in self._pending_faults:
            self.drives[j].sm.fault(code)
            if not self._cut:
                self.drives[j].node.emcy.send(code, 0x01)  # EMCY: error code, error register "generic"
        self._pending_faults.clear()

        self._update_hold()
        self._sample()
        for d in self.drives:
            if d.profile.sync_echo is not None:
                d.values[d.profile.sync_echo.key] = self._last_counter or 0
        if self.on_sample is not None:
            self.on_sample(self.sync_count, self._plant())
        sent = 0
        if not self._cut:
            for j, d in enumerate(self.drives):
                if self._drop_tpdos > 0 and self._drop_only in (None, j):
                    continue
                if self.network is not None and d.node.nmt.state == "OPERATIONAL":
                    for cob, st, idx in d.tpdos:
                        self.network.send_message(cob, st.pack(*(d.values.get(i, 0) for i in idx)))
                        sent += 1
        self._tx_frames[self.sync_count] = sent
        if len(self._tx_frames) > 64:  # barriers not asked for (a master without lock-step)
            self._tx_frames.pop(min(self._tx_frames))
        self._drop_tpdos -= 1
        for d in self.drives:  # latch the RPDOs received since the previous SYNC
            if d.rx_fresh:
                d.last_rx_k, d.rpdo_lost = self.k, False
                if (0x6040, 0) in d.rx:
                    d.sm.controlword(d.rx[(0x6040, 0)])
                d.target_raw = d.rx.get((0x6071, 0), d.target_raw)
                d.rx_fresh = False
            elif d.rpdo_deadline_s > 0 and d.last_rx_k is not None and not d.rpdo_lost:
                silent = (self.k - d.last_rx_k) * self.period_s
                if silent >= d.rpdo_deadline_s - 1e-9:  # deadline on the SYNC-clocked drive time
                    d.rpdo_lost = True
                    self._abort_connection(d, EMCY_RPDO_TIMEOUT, silent)
            d.sm.tick()
        self._sto_fault()  # a fault reset while the STO input is active faults again at once
        self._update_hold()
        self._log_states()
        self._step()

    def _sto_fault(self) -> None:
        """Every drive whose STO input is active is in FAULT (no fault reaction: the power stage is already cut)."""
        for d in self.drives:
            if d.sto and d.sm.state is not State.FAULT:
                d.sm.fault(EMCY_STO)
                d.sm.tick()

    def _update_hold(self) -> None:
        """Per joint, from the drive's state: run (target torque), hold (power on, or brake) or free."""
        theta = self._plant().theta
        for j, d in enumerate(self.drives):
            s = d.sm.state
            running = s is State.OPERATION_ENABLED and d.mode == MODE_CST
            power = not d.sto and (
                s in (State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE)
                or (s is State.FAULT_REACTION_ACTIVE and d.fault_reaction != 0)
            )
            brake = self.brake and (
                (d.brake_automation and not power) or bool(d.digital_outputs & d.digital_mask & DOUT_BRAKE)
            )
            hold = brake or (power and not running)
            self._held.set(j, hold, theta[j], self.k)
            self._free[j] = not (running or hold)

    def _quick_stop_ramp(self, dtheta: np.ndarray) -> None:
        """Move the hold angle of every motor stopping on its quick-stop ramp (0x6085) by one period.

        The reference velocity starts at the motor's velocity when the quick stop begins and goes to zero at
        the deceleration ``a`` (0x6085 [inc/s²] → rad/s²): ``v ← sign(v) max(|v| − a T, 0)``,
        ``θ_hold ← θ_hold + T (v_old + v)/2``; the hold law tracks it (``+ D v`` of damping feed-forward).
        """
        T = self.period_s
        D = self._held.gains.damping_Nms_per_rad
        self._qs_ff[:] = 0.0
        for j, d in enumerate(self.drives):
            st = d.sm.state
            ramp = bool(d.qs_decel_raw) and bool(self._held.held[j])
            ramp = ramp and (
                st is State.QUICK_STOP_ACTIVE or (st is State.FAULT_REACTION_ACTIVE and d.fault_reaction == 2)
            )
            if not ramp:
                d.qs_v = None
                continue
            v = float(dtheta[j]) if d.qs_v is None else d.qs_v
            a = d.qs_decel_raw * float(self.sensors.velocity_factor[j] * self._rad_per_inc[j])
            v_new = max(abs(v) - a * T, 0.0) * (1.0 if v >= 0 else -1.0)
            self._held.theta_hold[j] += 0.5 * (v + v_new) * T
            d.qs_v = v_new
            self._qs_ff[j] = D * v_new

    def _step(self) -> None:
        p = self._plant()
        self._quick_stop_ramp(p.dtheta)
        raw = np.array([max(-d.max_torque, min(d.max_torque, d.target_raw)) for d in self.drives], dtype=float)
        tau = self._held.torque(
            self.cal.torque_from_raw(raw),
            p.theta,
            p.dtheta,
            lambda: self.cal.tau_o(self.cal.spring_raw(self.robot.sea.K * (p.theta - p.q))),
        )
        tau = tau + self._qs_ff
        if self._free.any():
            tau = np.where(self._free, 0.0, tau)  # power stage off, no brake: the motor free-wheels
        self._tau[:] = tau
        f_e = self.external_force(p.t, p) if self.external_force is not None else None
        p.step(tau, f_e)
        self.cycles += 1

    def _sample(self) -> None:
        p = self._plant()
        q, theta, dtheta = p.q, p.theta, p.dtheta
        self.sampled = (p.t, q, p.dq, theta, dtheta)  # true state behind the last TPDOs
        counts = self.cal.counts(theta)
        vel = self.cal.velocity_raw(dtheta / self.sensors.velocity_factor)  # in the profile's velocity unit
        spring = self.sensors.spring_raw(self.cal.spring_raw(self.robot.sea.K * (theta - q)))
        joint = self.sensors.joint_raw(self.cal.joint_raw(q))
        torque = self.cal.torque_raw(self._tau)
        for j, d in enumerate(self.drives):
            v, prof = d.values, d.profile
            v[(0x6041, 0)] = d.sm.statusword()
            v[(0x6061, 0)] = d.mode
            v[(0x603F, 0)] = d.sm.error_code
            v[(0x6064, 0)] = int(counts[j])
            v[(0x606C, 0)] = int(vel[j])
            v[prof.spring.key] = int(spring[j])
            v[prof.joint.key] = int(joint[j])
            v[(0x6077, 0)] = int(torque[j])

    def _log_states(self) -> None:
        s = tuple(d.sm.state.value for d in self.drives)
        if not self.state_log or self.state_log[-1][1] != s:
            self.state_log.append((self.sync_count, s))


def main(argv: list[str] | None = None) -> int:
    """Run emulated drives in their own process until SIGTERM / SIGINT (or ``--duration``).

    ``python -m sea_hri.drivers.emulation.emulated_drive --robot one_joint --nodes 3 --interface udp_multicast
    --channel 239.74.163.2`` puts the drives on a bus other processes can reach (python-can's
    ``udp_multicast`` needs ``msgpack``); prints ``ready`` once the nodes answer.
    """
    ap = argparse.ArgumentParser(prog="python -m sea_hri.drivers.emulation.emulated_drive")
    ap.add_argument("--robot", default="one_joint")
    ap.add_argument("--nodes", type=int, nargs="+", default=None, help="node id per joint (default 3, 4, ...)")
    ap.add_argument("--interface", default="udp_multicast")
    ap.add_argument("--channel", default="239.74.163.2")
    ap.add_argument("--duration", type=float, default=None, help="exit after this many seconds")
    a = ap.parse_args(argv)
    robot = load_robot(a.robot)
    nodes = a.nodes or list(range(3, 3 + robot.n))
    arm = EmulatedArm(
        robot, nodes, ArmCalibration([JointCalibration()] * robot.n), channel=a.channel, interface=a.interface
    ).start()
    done = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: done.set())
    print("ready", flush=True)
    done.wait(a.duration)
    arm.stop()
    print(f"emulated {arm.sync_count} SYNCs, states {[s.value for s in arm.states()]}", flush=True)
    return 0 if arm.exception is None else 1


if __name__ == "__main__":
    raise SystemExit(main())
