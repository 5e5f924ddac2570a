"""Models of the human: the interaction force ``f_e(t, x, x')`` [N] applied at the task frame.

For the joint task (``x = q``), ``f_e`` is a joint torque [N·m].

* :class:`NoHuman`: ``f_e = 0``.
* :class:`RampHoldForce`: paper (64), each component ramps ``0 → F_i`` over ``ramp_s`` from
  ``t1``, holds, and ramps back to 0, ending at ``t2``.
* :class:`SinusoidForce`: ``f_e = A sin(ω t + φ)`` (Figs 8-9: ``A = (2.1, 0)``, ``ω = 0.4``).
* :class:`PiecewiseForce`: a sum of :class:`RampHoldForce` pushes (one-joint experiment V-B).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ..core.errors import ConfigError
from ..core.validation import finite_number, finite_vector


@runtime_checkable
class HumanModel(Protocol):
    """The human's force on the robot."""

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """``f_e`` (m,) [N] at time ``t`` [s], task position ``x`` and velocity ``x'``."""
        ...


def _vector(name: str, value: Sequence[float] | np.ndarray | float) -> np.ndarray:
    return finite_vector(f"human {name}", value)


def _number(name: str, value: float, unit: str) -> float:
    return finite_number(f"human {name}", value, unit)


class NoHuman:
    """No interaction: ``f_e = 0`` (shape of ``x``)."""

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(x))


class RampHoldForce:
    """Paper (64): ramp up over ``[t1, t1 + δ]``, hold, ramp down over ``[t2 − δ, t2]``.

    Args:
        t1: Start of the push [s]. t2: End of the release ramp [s], ``t2 ≥ t1 + 2δ``.
        ramp_s: ``δ`` [s], > 0 (paper: 0.004).
        magnitude: Held force (m,) [N] (paper: (5, 5)).
    """

    def __init__(self, t1: float, t2: float, ramp_s: float, magnitude: Sequence[float] | np.ndarray) -> None:
        self.t1, self.t2 = _number("t1", t1, "s"), _number("t2", t2, "s")
        self.ramp_s = _number("ramp_s", ramp_s, "s")
        if self.ramp_s <= 0:
            raise ConfigError(f"human ramp_s = {ramp_s!r} must be > 0")
        if self.t2 < self.t1 + 2 * self.ramp_s:
            raise ConfigError(f"human t2 = {t2!r} must be >= t1 + 2 ramp_s = {self.t1 + 2 * self.ramp_s!r}")
        self.magnitude = _vector("magnitude", magnitude)

    def profile(self, t: float) -> float:
        """The scalar profile in [0, 1] of (64)."""
        t1, t2, d = self.t1, self.t2, self.ramp_s
        if t <= t1 or t >= t2:
            return 0.0
        if t < t1 + d:
            return (t - t1) / d
        if t <= t2 - d:
            return 1.0
        return (t2 - t) / d

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return self.magnitude * self.profile(t)


class SinusoidForce:
    """``f_e = A sin(ω t + φ)`` [N].

    Args:
        amplitude: ``A`` (m,) [N]. omega: ``ω`` [rad/s]. phase: ``φ`` [rad].
    """

    def __init__(self, amplitude: Sequence[float] | np.ndarray, omega: float, phase: float = 0.0) -> None:
        self.amplitude = _vector("amplitude", amplitude)
        self.omega = _number("omega", omega, "rad/s")
        self.phase = _number("phase", phase, "rad")

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        return self.amplitude * math.sin(self.omega * t + self.phase)


class PiecewiseForce:
    """A sum of ramp-hold pushes, e.g. the repeated pushes of the one-joint experiment.

    Args:
        pushes: :class:`RampHoldForce` pushes (same dimension).
    """

    def __init__(self, pushes: Sequence[RampHoldForce]) -> None:
        self.pushes = tuple(pushes)
        if not self.pushes:
            raise ConfigError("human pushes: give at least one push")
        sizes = {p.magnitude.size for p in self.pushes}
        if len(sizes) != 1:
            raise ConfigError(f"human pushes have different force dimensions {sorted(sizes)}")

    def force(self, t: float, x: np.ndarray, dx: np.ndarray) -> np.ndarray:
        out = np.zeros(self.pushes[0].magnitude.size)
        for p in self.pushes:
            out += p.force(t, x, dx)
        return out


def paper_push() -> RampHoldForce:
    """The push of section V-A (64): (5, 5) N from 8.5 s, 4 ms ramps, over at 11.6 s."""
    return RampHoldForce(t1=8.5, t2=11.6, ramp_s=0.004, magnitude=(5.0, 5.0))
