"""The exception hierarchy: one base class, one class per area, each carrying its fields."""

from __future__ import annotations

import pytest

import sea_hri
from sea_hri.core import errors


def test_every_error_derives_from_the_one_base_class():
    classes = [c for c in vars(errors).values() if isinstance(c, type) and issubclass(c, Exception)]
    assert len(classes) >= 10
    for cls in classes:
        assert issubclass(cls, errors.SeaHriError), cls


def test_errors_carry_their_fields():
    e = errors.DriveFaultError("node 3 in FAULT", node=3, code=0x7500, state="FAULT")
    assert isinstance(e, errors.DriverError) and (e.node, e.code, e.state) == (3, 0x7500, "FAULT")
    assert str(e) == "node 3 in FAULT"
    assert errors.ConfigError("bad", key="human.t1_s").key == "human.t1_s"
    assert errors.ConfigError("bad").key is None
    assert errors.MeasurementError("nan", field="q").field == "q"
    s = errors.StaleMeasurementError("old", age_s=0.004, max_age_s=0.0015)
    assert isinstance(s, errors.MeasurementError) and (s.age_s, s.max_age_s) == (0.004, 0.0015)
    stop = errors.SafetyStop("watchdog", cycle=12)
    assert (stop.reason, stop.cycle, str(stop)) == ("watchdog", 12, "watchdog")
    r = errors.SEAParameterError("K < 0", path="arm.urdf", joint="j1")
    assert isinstance(r, errors.RobotModelError) and (r.path, r.joint) == ("arm.urdf", "j1")


def test_fields_are_keyword_only():
    with pytest.raises(TypeError):
        errors.DriveFaultError("fault", 3)  # type: ignore[misc]


@pytest.mark.parametrize("name", ["SeaHriError", "ConfigError", "DriverError", "SafetyStop", "StaleMeasurementError"])
def test_top_level_exports(name):
    assert getattr(sea_hri, name) is getattr(errors, name)
