"""Bus load of the cyclic exchange: frame sizes by hand, and a configuration above the bit rate refused."""

import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.drivers import CanBusConfig, CanopenDriverConfig, DriveConfig
from sea_hri.drivers.canopen.busload import bus_load, frame_bits


def test_frame_bits_by_hand():
    # 8 data bytes: 64 + 47 = 111 bits, + (34 + 64 - 1) // 4 = 24 stuff bits at most
    assert frame_bits(8, worst_case=False) == 111 and frame_bits(8) == 135
    assert frame_bits(0, worst_case=False) == 47 and frame_bits(0) == 47 + 8
    with pytest.raises(ValueError):
        frame_bits(9)


def test_per_drive_bits_are_the_issues_293_nominal():
    one, two = bus_load(1, 1e-3, 1_000_000, 1e9), bus_load(2, 1e-3, 1_000_000, 1e9)
    assert two.nominal_bits_per_period - one.nominal_bits_per_period == pytest.approx(79 + 103 + 111)  # = 293
    assert two.bits_per_period - one.bits_per_period == pytest.approx(95 + 125 + 135)  # = 355 worst case


def drives(n):
    return tuple(DriveConfig(f"j{i}", 3 + i) for i in range(n))


def test_three_drives_at_1_khz_on_1_mbit_are_refused_two_are_not():
    ok = CanopenDriverConfig(CanBusConfig("virtual", "x", 1_000_000), drives(2), period_s=1e-3)
    assert ok.bus_load.worst_case == pytest.approx((2 * 355 + 65 + 65 / 10) / 1000)
    with pytest.raises(ConfigError, match=r"113.7 % of bus.bitrate = 1000000"):
        CanopenDriverConfig(CanBusConfig("virtual", "x", 1_000_000), drives(3), period_s=1e-3)
    # the same three drives every 2 ms fit
    assert CanopenDriverConfig(CanBusConfig("virtual", "x"), drives(3), period_s=2e-3).bus_load.worst_case < 0.6
    with pytest.raises(ConfigError, match="max_bus_load"):
        CanopenDriverConfig(CanBusConfig("virtual", "x"), drives(2), period_s=1e-3, max_bus_load=0.5)
