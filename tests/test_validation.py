"""Boundary validation helpers: they accept what they should and name the value when they refuse."""

from __future__ import annotations

import numpy as np
import pytest

from sea_hri.core.errors import ConfigError
from sea_hri.core.validation import finite_number, finite_vector, integer, positive


def test_finite_number():
    assert finite_number("x", 3) == 3.0 and isinstance(finite_number("x", np.float32(2.5)), float)
    for bad in (float("nan"), float("inf"), True, "1", None):
        with pytest.raises(ConfigError, match=r"^human t1 = .* must be a finite number \[s\]$"):
            finite_number("human t1", bad, "s")


def test_finite_vector():
    np.testing.assert_array_equal(finite_vector("v", [1, 2]), [1.0, 2.0])
    np.testing.assert_array_equal(finite_vector("v", 0.5, size=3), [0.5, 0.5, 0.5])
    with pytest.raises(ConfigError, match="trajectory u has 2 entries, expected 3"):
        finite_vector("trajectory u", [1, 2], size=3)
    for bad in ([], [1.0, np.nan], "abc", [[1], [2, 3]]):
        with pytest.raises(ConfigError, match="^trajectory c = "):
            finite_vector("trajectory c", bad)


def test_positive():
    assert positive("k", 2) == 2.0 and isinstance(positive("k", np.int64(3)), float)
    assert positive("k", 0.0, allow_zero=True) == 0.0
    assert positive("k", float("inf"), allow_inf=True) == float("inf")
    with pytest.raises(ConfigError, match=r"^controller dt = 0 must be finite and > 0 \[s\]$"):
        positive("controller dt", 0, "s")
    with pytest.raises(ConfigError, match=r"^k = -1.0 must be finite and >= 0$"):
        positive("k", -1.0, allow_zero=True)
    with pytest.raises(ConfigError, match=r"^k = inf must be finite and > 0$"):
        positive("k", float("inf"))
    with pytest.raises(ConfigError, match=r"^k = nan must be > 0$"):
        positive("k", float("nan"), allow_inf=True)
    for bad in (True, "1", None, [1.0]):
        with pytest.raises(ConfigError, match=r"^k = .* must be a number > 0$"):
            positive("k", bad)


def test_integer():
    assert integer("n", 3) == 3 and isinstance(integer("n", np.int32(2)), int)
    assert integer("n", -1, minimum=-1) == -1
    for bad in (2.0, True, "2", None, 0):
        with pytest.raises(ConfigError, match=r"^viewer mode_levels = .* must be an integer >= 1$"):
            integer("viewer mode_levels", bad, 1)


def test_errors_carry_the_key_they_are_given():
    for check in (
        lambda: finite_number("a.b", "x", key="a.b"),
        lambda: finite_vector("a.b", [np.nan], key="a.b"),
        lambda: positive("a.b", -1, key="a.b"),
        lambda: integer("a.b", -1, key="a.b"),
    ):
        with pytest.raises(ConfigError) as info:
            check()
        assert info.value.key == "a.b"
    with pytest.raises(ConfigError) as info:
        positive("controller dt", 0)
    assert info.value.key is None
