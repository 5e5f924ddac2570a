"""ATI Net F/T driver (RDT over UDP) against the emulated sensor on loopback: conversion, tare, overload,
stale detection, dropped records."""

import time

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError, DriverError
from sea_hri.drivers.emulation.netft_emulator import EmulatedNetFT
from sea_hri.drivers.ftsensor import NetFTConfig, NetFTSensor

LOAD = np.array([1.5, -2.25, 10.0, 0.125, -0.25, 0.0625])  # N, N m


def sensor(emu, **kw):
    host, port = emu.address
    return NetFTSensor(NetFTConfig(host=host, port=port, stale_after_s=0.2, **kw))


def until(cond, timeout_s=3.0):
    t_end = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < t_end:
        time.sleep(0.002)
    return cond()


def test_records_are_converted_with_the_counts_per_unit():
    with EmulatedNetFT(lambda t: LOAD, counts_per_force=1e6, counts_per_torque=1e3) as emu:
        s = sensor(emu, counts_per_torque=1e3)
        try:
            first = s.open()
            assert first.status == 0 and not first.stale and not first.overload
            assert s.wait_for_records(20, 2.0)
            r = s.read()
            np.testing.assert_allclose(r.wrench[:3], LOAD[:3], atol=1e-6)
            np.testing.assert_allclose(r.wrench[3:], LOAD[3:], atol=1e-3)  # 1000 counts per N m
            assert r.sequence >= 20 and s.dropped == 0
        finally:
            s.close()


def test_tare_removes_the_offset_master_side_and_on_the_sensor():
    offset = np.array([3.0, -1.0, 20.0, 0.5, 0.0, -0.2])
    load = {"w": np.zeros(6)}
    with EmulatedNetFT(lambda t: load["w"], offset=offset) as emu:
        s = sensor(emu)
        try:
            s.open()
            np.testing.assert_allclose(s.read().wrench, offset, atol=1e-6)  # untared: the offset is read
            np.testing.assert_allclose(s.tare(20), offset, atol=1e-6)
            load["w"] = LOAD
            assert s.wait_for_records(5, 2.0)
            np.testing.assert_allclose(s.read().wrench, LOAD, atol=1e-6)
            load["w"] = np.zeros(6)
            s.tare(on_sensor=True)  # the sensor biases itself; the master's bias is cleared
            assert s.wait_for_records(5, 2.0)
            np.testing.assert_allclose(s.read().wrench, 0.0, atol=1e-6)
            np.testing.assert_allclose(s.bias, 0.0)
        finally:
            s.close()


def test_overload_from_the_raw_load_and_from_the_status_word():
    load = {"w": LOAD.copy()}
    with EmulatedNetFT(lambda t: load["w"]) as emu:
        s = sensor(emu, force_limit_N=50.0, torque_limit_Nm=1.0)
        try:
            s.open()
            assert not s.read().overload
            load["w"] = LOAD + np.array([0, 0, 45.0, 0, 0, 0])  # Fz = 55 N > 50 N
            assert until(lambda: s.read().overload)
            load["w"] = LOAD.copy()
            assert until(lambda: not s.read().overload)
            emu.status = 0x80000000  # the sensor's error bit
            assert until(lambda: s.read().overload and s.read().status == 0x80000000)
        finally:
            s.close()


def test_stale_when_the_sensor_stops_and_dropped_records_are_counted():
    with EmulatedNetFT(lambda t: LOAD) as emu:
        s = sensor(emu)
        try:
            s.open()
            assert not s.read().stale
            emu.skip(7)
            assert until(lambda: s.dropped == 7)
            emu.pause()
            time.sleep(0.05)  # let the last records in flight arrive
            t_last = s.read().t
            r = s.read(now=t_last + 0.25)
            assert r.stale and r.age_s == pytest.approx(0.25)
            assert not s.read(now=t_last + 0.15).stale  # within stale_after_s = 0.2 s
            emu.pause(False)
            assert until(lambda: not s.read().stale)
        finally:
            s.close()


def test_no_sensor_and_bad_config_are_clear_errors():
    with pytest.raises(DriverError, match="no RDT record"):
        NetFTSensor(NetFTConfig(host="127.0.0.1", port=9, open_timeout_s=0.2)).open()
    with pytest.raises(ConfigError, match="force_limit_N"):
        NetFTConfig(force_limit_N=0.0)
