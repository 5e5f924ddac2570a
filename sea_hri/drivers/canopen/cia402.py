"""The CiA 402 (IEC 61800-7-201) power drive state machine: both sides of it.

Master side: :func:`decode_state` maps a statusword (0x6041) to a :class:`State`;
:func:`enable_step` gives the controlword (0x6040) that moves a drive one transition closer to
OPERATION ENABLED, including the fault reset (bit 7 rising edge). Drive side (used by the emulated
drive): :class:`DriveStateMachine` applies controlwords and faults and produces the statusword.

Statusword patterns (bit 0 ready to switch on, 1 switched on, 2 operation enabled, 3 fault,
4 voltage enabled, 5 quick stop (0 = active), 6 switch on disabled):

====================== ======= =======
state                  mask    value
====================== ======= =======
NOT_READY_TO_SWITCH_ON 0x004F  0x0000
SWITCH_ON_DISABLED     0x004F  0x0040
READY_TO_SWITCH_ON     0x006F  0x0021
SWITCHED_ON            0x006F  0x0023
OPERATION_ENABLED      0x006F  0x0027
QUICK_STOP_ACTIVE      0x006F  0x0007
FAULT_REACTION_ACTIVE  0x004F  0x000F
FAULT                  0x004F  0x0008
====================== ======= =======

A statusword that matches none of these patterns (e.g. 0x0001) is no CiA 402 state: it decodes
to :attr:`State.UNKNOWN`, which the driver reports as a fault.
"""

from __future__ import annotations

from enum import Enum

CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007
CW_ENABLE_OPERATION = 0x000F
CW_DISABLE_VOLTAGE = 0x0000
CW_QUICK_STOP = 0x0002
CW_FAULT_RESET = 0x0080

SW_VOLTAGE_ENABLED = 1 << 4
SW_QUICK_STOP = 1 << 5
SW_REMOTE = 1 << 9
SW_WARNING = 1 << 7

MODE_CST = 10  #: cyclic synchronous torque mode (0x6060)


class State(Enum):
    """CiA 402 drive states, and ``UNKNOWN`` for a statusword that encodes none of them."""

    NOT_READY_TO_SWITCH_ON = "NOT_READY_TO_SWITCH_ON"
    SWITCH_ON_DISABLED = "SWITCH_ON_DISABLED"
    READY_TO_SWITCH_ON = "READY_TO_SWITCH_ON"
    SWITCHED_ON = "SWITCHED_ON"
    OPERATION_ENABLED = "OPERATION_ENABLED"
    QUICK_STOP_ACTIVE = "QUICK_STOP_ACTIVE"
    FAULT_REACTION_ACTIVE = "FAULT_REACTION_ACTIVE"
    FAULT = "FAULT"
    UNKNOWN = "UNKNOWN"


_PATTERNS = (
    (0x004F, 0x0000, State.NOT_READY_TO_SWITCH_ON),
    (0x004F, 0x0040, State.SWITCH_ON_DISABLED),
    (0x006F, 0x0021, State.READY_TO_SWITCH_ON),
    (0x006F, 0x0023, State.SWITCHED_ON),
    (0x006F, 0x0027, State.OPERATION_ENABLED),
    (0x006F, 0x0007, State.QUICK_STOP_ACTIVE),
    (0x004F, 0x000F, State.FAULT_REACTION_ACTIVE),
    (0x004F, 0x0008, State.FAULT),
)
_STATUS_BITS = {
    State.NOT_READY_TO_SWITCH_ON: 0x0000,
    State.SWITCH_ON_DISABLED: 0x0040,
    State.READY_TO_SWITCH_ON: 0x0021 | SW_QUICK_STOP,
    State.SWITCHED_ON: 0x0023 | SW_QUICK_STOP | SW_VOLTAGE_ENABLED,
    State.OPERATION_ENABLED: 0x0027 | SW_QUICK_STOP | SW_VOLTAGE_ENABLED,
    State.QUICK_STOP_ACTIVE: 0x0007 | SW_VOLTAGE_ENABLED,
    State.FAULT_REACTION_ACTIVE: 0x000F,
    State.FAULT: 0x0008,
}


def decode_state(statusword: int) -> State:
    """The :class:`State` encoded in a statusword (0x6041); :attr:`State.UNKNOWN` when it matches no pattern."""
    for mask, value, state in _PATTERNS:
        if statusword & mask == value:
            return state
    return State.UNKNOWN


def enable_step(state: State, last_controlword: int) -> int:
    """Controlword that moves a drive in ``state`` one transition towards OPERATION ENABLED.

    In FAULT the fault-reset bit must see a rising edge: when the previous controlword already had
    bit 7 set this returns 0 first (so the next call sets it again).

    Raises:
        ValueError: ``state`` is :attr:`State.UNKNOWN` (no transition leads out of an unknown state).
    """
    if state in (State.FAULT, State.FAULT_REACTION_ACTIVE):
        return 0x0000 if last_controlword & CW_FAULT_RESET else CW_FAULT_RESET
    if state in (State.SWITCH_ON_DISABLED, State.NOT_READY_TO_SWITCH_ON):
        return CW_SHUTDOWN
    if state is State.READY_TO_SWITCH_ON:
        return CW_SWITCH_ON
    if state in (State.SWITCHED_ON, State.OPERATION_ENABLED):
        return CW_ENABLE_OPERATION
    if state is State.QUICK_STOP_ACTIVE:
        return CW_DISABLE_VOLTAGE
    raise ValueError(f"no CiA 402 transition from state {state.value}")


class DriveStateMachine:
    """Drive-side CiA 402 state machine (the transitions 2-16 of the standard).

    ``quick_stop_option`` (0x605A): 5 or 6 stay in QUICK STOP ACTIVE after stopping; 1-4 go on to
    SWITCH ON DISABLED. Either way the emulated drive holds the motor (see
    :mod:`sea_hri.drivers.safety.safe_state`). A fault goes through FAULT REACTION ACTIVE (one cycle of
    quick stop) to FAULT.
    """

    def __init__(self, quick_stop_option: int = 6) -> None:
        self.state = State.SWITCH_ON_DISABLED
        self.quick_stop_option = quick_stop_option
        self.error_code = 0
        self.warning = False  #: statusword bit 7 (a warning the drive reports without faulting)
        self._last_cw = 0

    @property
    def torque_enabled(self) -> bool:
        """True when the target torque is applied (OPERATION ENABLED)."""
        return self.state is State.OPERATION_ENABLED

    def statusword(self) -> int:
        """Statusword (0x6041) of the current state, remote bit set (and the warning bit 7 when set)."""
        return _STATUS_BITS[self.state] | SW_REMOTE | (SW_WARNING if self.warning else 0)

    def fault(self, code: int) -> None:
        """Enter FAULT REACTION ACTIVE with error code ``code`` (0x603F)."""
        if self.state not in (State.FAULT, State.FAULT_REACTION_ACTIVE):
            self.state = State.FAULT_REACTION_ACTIVE
        self.error_code = code

    def tick(self) -> None:
        """One drive cycle: a finished fault reaction ends in FAULT; with quick stop option 1-4 a
        finished quick stop ends in SWITCH ON DISABLED (transition 12)."""
        if self.state is State.FAULT_REACTION_ACTIVE:
            self.state = State.FAULT
        elif self.state is State.QUICK_STOP_ACTIVE and self.quick_stop_option < 5:
            self.state = State.SWITCH_ON_DISABLED

    def quick_stop(self) -> None:
        """Local quick stop (communication watchdog): OPERATION ENABLED -> QUICK STOP ACTIVE."""
        if self.state is State.OPERATION_ENABLED:
            self.state = State.QUICK_STOP_ACTIVE
        elif self.state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON):
            self.state = State.SWITCH_ON_DISABLED

    def controlword(self, cw: int) -> None:
        """Apply a controlword (0x6040)."""
        last, self._last_cw = self._last_cw, cw
        s = self.state
        if s is State.FAULT:
            if cw & CW_FAULT_RESET and not last & CW_FAULT_RESET:  # transition 15, rising edge
                self.state = State.SWITCH_ON_DISABLED
                self.error_code = 0
            return
        if s is State.FAULT_REACTION_ACTIVE or s is State.NOT_READY_TO_SWITCH_ON:
            return
        enable_voltage = bool(cw & 0x2)
        quick_stop_bit = bool(cw & 0x4)  # 0 = quick stop requested
        switch_on = bool(cw & 0x1)
        enable_op = bool(cw & 0x8)
        if not enable_voltage:  # disable voltage: transitions 7, 9, 10, 12
            self.state = State.SWITCH_ON_DISABLED
            return
        if not quick_stop_bit:  # quick stop: transitions 7, 10, 11
            if s is State.OPERATION_ENABLED:
                self.state = State.QUICK_STOP_ACTIVE
            elif s in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON):
                self.state = State.SWITCH_ON_DISABLED
            elif s is State.QUICK_STOP_ACTIVE and self.quick_stop_option < 5:
                self.state = State.SWITCH_ON_DISABLED
            return
        if s is State.QUICK_STOP_ACTIVE:
            if enable_op and switch_on and self.quick_stop_option >= 5:  # transition 16
                self.state = State.OPERATION_ENABLED
            return
        if not switch_on:  # shutdown: transitions 2, 6, 8
            if s in (State.SWITCH_ON_DISABLED, State.SWITCHED_ON, State.OPERATION_ENABLED):
                self.state = State.READY_TO_SWITCH_ON
            return
        if not enable_op:  # switch on / disable operation: transitions 3, 5
            if s in (State.READY_TO_SWITCH_ON, State.OPERATION_ENABLED):
                self.state = State.SWITCHED_ON
            return
        if s is State.SWITCHED_ON:  # enable operation: transition 4
            self.state = State.OPERATION_ENABLED
        elif s is State.READY_TO_SWITCH_ON:  # 3 + 4 in one command, as drives accept
            self.state = State.OPERATION_ENABLED
