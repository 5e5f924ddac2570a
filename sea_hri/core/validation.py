"""Validation of user-given numbers at the boundary, with errors that name the value."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .errors import ConfigError


def finite_number(where: str, value: float, unit: str = "") -> float:
    """``value`` as a float, or :class:`ConfigError` naming ``where`` if it is not a finite number.

    Args:
        where: What the value is, e.g. ``"trajectory radius"`` (it starts the message).
        value: The value.
        unit: Its unit, for the message (e.g. ``"s"``).
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.floating, np.integer))
        or not math.isfinite(value)
    ):
        suffix = f" [{unit}]" if unit else ""
        raise ConfigError(f"{where} = {value!r} must be a finite number{suffix}")
    return float(value)


def finite_vector(where: str, value: Sequence[float] | np.ndarray | float, size: int | None = None) -> np.ndarray:
    """``value`` as a 1-D float array of finite entries (a new array).

    Args:
        where: What the value is (it starts the message).
        value: A number or a sequence of numbers.
        size: Required length; a single number is then repeated ``size`` times.

    Raises:
        ConfigError: not numbers, not finite, empty, or of the wrong length.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{where} = {value!r} must be numbers") from exc
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where} = {value!r} must be finite numbers")
    if size is not None and arr.size == 1 and size > 1:
        arr = np.full(size, float(arr[0]))
    if size is not None and arr.size != size:
        raise ConfigError(f"{where} has {arr.size} entries, expected {size}")
    return arr


def positive(where: str, value: object, unit: str = "", *, allow_zero: bool = False, allow_inf: bool = False) -> float:
    """``value`` as a float that is > 0 (>= 0 with ``allow_zero``), or :class:`ConfigError` naming ``where``.

    Args:
        where: What the value is, e.g. ``"controller theta_d_ddot_bandwidth_rad_s"`` (it starts the message).
        value: The value: a real number, not a bool.
        unit: Its unit, for the message (e.g. ``"s"``).
        allow_zero: Accept 0.
        allow_inf: Accept +inf.
    """
    suffix = f" [{unit}]" if unit else ""
    bound = ">= 0" if allow_zero else "> 0"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{where} = {value!r} must be a number {bound}{suffix}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not allow_inf) or v < 0 or (v == 0 and not allow_zero):
        finite = "" if allow_inf else "finite and "
        raise ConfigError(f"{where} = {value!r} must be {finite}{bound}{suffix}")
    return v
