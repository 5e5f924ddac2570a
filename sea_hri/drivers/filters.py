"""Velocity estimation for sensors that measure position only (the joint potentiometer).

:class:`DifferenceFilter` is a first-order low-passed backward difference, per joint:

    v_k = a v_{k−1} + (1 − a) (p_k − p_{k−1}) / T,      a = exp(−2π f_c T)

i.e. the discretisation (matched pole) of ``s · ω_c/(s + ω_c)`` with ``ω_c = 2π f_c``; at low
frequency it is the derivative, with a lag of about ``1/ω_c``.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ConfigError


class DifferenceFilter:
    """Filtered backward difference ``p → p'`` for arrays (n,), preallocated, no allocation per step."""

    def __init__(self, n: int, period_s: float, cutoff_hz: float) -> None:
        if not (period_s > 0 and math.isfinite(period_s)):
            raise ConfigError(f"period_s must be positive, got {period_s!r}")
        if not (cutoff_hz > 0 and math.isfinite(cutoff_hz)):
            raise ConfigError(f"velocity_cutoff_hz must be positive, got {cutoff_hz!r}")
        self.period_s = period_s
        self.a = math.exp(-2.0 * math.pi * cutoff_hz * period_s)
        self._prev = np.zeros(n)
        self._v = np.zeros(n)
        self._tmp = np.zeros(n)
        self._started = False

    def reset(self, p: np.ndarray, v: np.ndarray | None = None) -> None:
        """Start from position ``p`` and velocity ``v`` (default 0)."""
        self._prev[:] = p
        self._v[:] = 0.0 if v is None else v
        self._started = True

    def update(self, p: np.ndarray, steps: int = 1) -> np.ndarray:
        """Feed the sample ``p`` taken ``steps`` periods after the previous one; return ``v`` (a view)."""
        if not self._started:
            self.reset(p)
            return self._v
        np.subtract(p, self._prev, out=self._tmp)
        self._tmp /= self.period_s * steps
        a = self.a**steps
        self._v *= a
        self._v += (1.0 - a) * self._tmp
        self._prev[:] = p
        return self._v
