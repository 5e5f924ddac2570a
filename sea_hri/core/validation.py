"""Validation of user-given numbers at the boundary, with errors that name the value.

The one place where the package checks "a finite number", "a number > 0", "an integer >= k" and
"a vector of finite numbers": configs, scenarios, gains and models call these helpers, once, on
construction (never in a control step). Each error is a :class:`ConfigError` whose message starts
with ``where`` and which carries ``key`` (the dotted config key, where the value came from one).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import ConfigError


def finite_number(where: str, value: object, unit: str = "", *, key: str | None = None) -> float:
    """``value`` as a float, or :class:`ConfigError` naming ``where`` if it is not a finite number.

    Args:
        where: What the value is, e.g. ``"trajectory radius"`` (it starts the message).
        value: The value.
        unit: Its unit, for the message (e.g. ``"s"``).
        key: The dotted config key the error carries.
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating, np.integer))
        or not math.isfinite(value)
    ):
        suffix = f" [{unit}]" if unit else ""
        raise ConfigError(f"{where} = {value!r} must be a finite number{suffix}", key=key)
    return float(value)


def finite_vector(
    where: str, value: Sequence[float] | np.ndarray | float, size: int | None = None, *, key: str | None = None
) -> np.ndarray:
    """``value`` as a 1-D float array of finite entries (a new array).

    Args:
        where: What the value is (it starts the message).
        value: A number or a sequence of numbers.
        size: Required length; a single number is then repeated ``size`` times.
        key: The dotted config key the error carries.

    Raises:
        ConfigError: not numbers, not finite, empty, or of the wrong length.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where} = {value!r} must be numbers", key=key) from exc
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where} = {value!r} must be finite numbers", key=key)
    if size is not None and arr.size == 1 and size > 1:
        arr = np.full(size, float(arr[0]))
    if size is not None and arr.size != size:
        raise ConfigError(f"{where} has {arr.size} entries, expected {size}", key=key)
    return arr


def positive(
    where: str,
    value: object,
    unit: str = "",
    *,
    allow_zero: bool = False,
    allow_inf: bool = False,
    key: str | None = None,
) -> float:
    """``value`` as a float that is > 0 (>= 0 with ``allow_zero``), or :class:`ConfigError` naming ``where``.

    Args:
        where: What the value is, e.g. ``"controller theta_d_ddot_bandwidth_rad_s"`` (it starts the message).
        value: The value: a real number, not a bool.
        unit: Its unit, for the message (e.g. ``"s"``).
        allow_zero: Accept 0.
        allow_inf: Accept +inf.
        key: The dotted config key the error carries.
    """
    suffix = f" [{unit}]" if unit else ""
    bound = ">= 0" if allow_zero else "> 0"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{where} = {value!r} must be a number {bound}{suffix}", key=key)
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf) or v < 0 or (v == 0 and not allow_zero):
        finite = "" if allow_inf else "finite and "
        raise ConfigError(f"{where} = {value!r} must be {finite}{bound}{suffix}", key=key)
    return v


def integer(where: str, value: object, minimum: int = 0, *, key: str | None = None) -> int:
    """``value`` as an int ``>= minimum``, or :class:`ConfigError` naming ``where``.

    A bool or a float (even ``2.0``) is not an integer; a numpy integer is.

    Args:
        where: What the value is (it starts the message).
        value: The value.
        minimum: The smallest value allowed.
        key: The dotted config key the error carries.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ConfigError(f"{where} = {value!r} must be an integer >= {minimum}", key=key)
    return int(value)
