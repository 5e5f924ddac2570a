"""Measurement.validate: shapes and finiteness, the error naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri.core.errors import MeasurementError
from sea_hri.core.measurement import Measurement


def _m(**changes):
    fields = dict(t=0.0, q=np.zeros(2), dq=np.zeros(2), theta=np.zeros(2), dtheta=np.zeros(2))
    fields.update(changes)
    return Measurement(**fields)


def test_a_good_measurement_validates_to_itself():
    m = _m(f_e=np.zeros(3), tau_o=np.ones(2))
    assert m.validate(2, 3) is m
    assert _m().validate(2) is not None  # f_e and tau_o are optional


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"t": float("nan")}, "t"),
        ({"q": np.zeros(3)}, "q"),
        ({"dq": np.array([0.0, np.inf])}, "dq"),
        ({"theta": None}, "theta"),
        ({"tau_o": np.array([np.nan, 0.0])}, "tau_o"),
        ({"f_e": np.zeros(2)}, "f_e"),
        ({"f_e": np.array([0.0, np.nan, 0.0])}, "f_e"),
    ],
)
def test_bad_fields_are_named(changes, field):
    with pytest.raises(MeasurementError, match=field) as info:
        _m(**changes).validate(2, 3)
    assert info.value.field == field
