"""CiA 402 state machine: statusword decoding, enable sequence with fault reset, quick stop."""

import pytest

from sea_hri.drivers.canopen.cia402 import (
    CW_DISABLE_VOLTAGE,
    CW_ENABLE_OPERATION,
    CW_FAULT_RESET,
    CW_QUICK_STOP,
    CW_SHUTDOWN,
    DriveStateMachine,
    State,
    decode_state,
    enable_step,
)


@pytest.mark.parametrize(
    "sw,state",
    [
        (0x0000, State.NOT_READY_TO_SWITCH_ON),
        (0x0250, State.SWITCH_ON_DISABLED),
        (0x0231, State.READY_TO_SWITCH_ON),
        (0x0233, State.SWITCHED_ON),
        (0x0237, State.OPERATION_ENABLED),
        (0x0217, State.QUICK_STOP_ACTIVE),
        (0x021F, State.FAULT_REACTION_ACTIVE),
        (0x0218, State.FAULT),
        (0x0008, State.FAULT),
    ],
)
def test_decode(sw, state):
    assert decode_state(sw) is state


def test_every_drive_state_round_trips_through_its_statusword():
    sm = DriveStateMachine()
    for s in State:
        if s is State.UNKNOWN:  # no drive is ever in it: it names a statusword that encodes no state
            continue
        sm.state = s
        assert decode_state(sm.statusword()) is s


@pytest.mark.parametrize("sw", [0x0001, 0x0041, 0x0004, 0x0022])
def test_a_statusword_that_encodes_no_state_is_reported(sw):
    assert decode_state(sw) is State.UNKNOWN
    with pytest.raises(ValueError, match="UNKNOWN"):
        enable_step(State.UNKNOWN, 0)


def walk(sm, max_steps=10):
    cw, steps = 0, 0
    while sm.state is not State.OPERATION_ENABLED:
        cw = enable_step(decode_state(sm.statusword()), cw)
        sm.controlword(cw)
        steps += 1
        assert steps <= max_steps, sm.state
    return steps


def test_enable_sequence_shutdown_switch_on_enable():
    sm = DriveStateMachine()
    assert walk(sm) == 3  # 0x06, 0x07, 0x0F


def test_fault_reset_needs_a_rising_edge():
    sm = DriveStateMachine()
    walk(sm)
    sm.fault(0x2310)
    assert sm.state is State.FAULT_REACTION_ACTIVE and not sm.torque_enabled
    sm.tick()
    assert sm.state is State.FAULT and sm.statusword() & 0x8
    sm.controlword(CW_FAULT_RESET)
    assert sm.state is State.SWITCH_ON_DISABLED and sm.error_code == 0
    sm.fault(0x5530)
    sm.tick()
    sm.controlword(CW_FAULT_RESET)  # bit 7 still high: no edge, stays in FAULT
    assert sm.state is State.FAULT
    assert walk(sm) >= 4  # 0x00 (edge), 0x80, 0x06, 0x07, 0x0F


def test_quick_stop_and_disable_voltage():
    sm = DriveStateMachine(quick_stop_option=6)
    walk(sm)
    sm.controlword(CW_QUICK_STOP)
    assert sm.state is State.QUICK_STOP_ACTIVE
    sm.controlword(CW_QUICK_STOP)
    assert sm.state is State.QUICK_STOP_ACTIVE  # option 6: stays
    sm.controlword(CW_ENABLE_OPERATION)  # transition 16
    assert sm.state is State.OPERATION_ENABLED
    sm.controlword(CW_DISABLE_VOLTAGE)
    assert sm.state is State.SWITCH_ON_DISABLED
    sm.controlword(CW_ENABLE_OPERATION)  # not allowed from SWITCH ON DISABLED
    assert sm.state is State.SWITCH_ON_DISABLED
    sm.controlword(CW_SHUTDOWN)
    assert sm.state is State.READY_TO_SWITCH_ON
    sm2 = DriveStateMachine(quick_stop_option=2)
    walk(sm2)
    sm2.controlword(CW_QUICK_STOP)
    sm2.controlword(CW_QUICK_STOP)
    assert sm2.state is State.SWITCH_ON_DISABLED


def test_local_quick_stop():
    sm = DriveStateMachine()
    walk(sm)
    sm.quick_stop()
    assert sm.state is State.QUICK_STOP_ACTIVE
