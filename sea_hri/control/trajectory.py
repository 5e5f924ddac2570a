"""Desired task trajectories ``x_d(t)`` with exact first and second derivatives.

Every trajectory has a task dimension ``m`` and ``evaluate(t) -> (x_d, x_d', x_d'')``, arrays
of shape ``(m,)`` in task units (m, m/s, m/s² for a position task; rad, rad/s, rad/s² for the
joint task).

* :class:`Circle`: paper (63), ``x_d = (0.2 + 0.2 sin 0.5t, 0.4 + 0.2 cos 0.5t)`` is
  ``Circle(center=(0.2, 0.4), radius=0.2, omega=0.5, u=(1, 0), v=(0, 1), phase=0)``
  (``x_d = c + r (sin(ωt + φ) u + cos(ωt + φ) v)``); in 3-D give two orthonormal axes.
* :class:`Sinusoid`: paper (66), ``q_d = 0.28 sin(πt)``.
* :class:`Constant`.
* :class:`HeldOrientation`: a ``pose`` task's path, a position path (any of the above, m = 3)
  with the orientation held (``x_d = [p_d(t); 0]``, ``φ_d = 0``: the task's held orientation
  ``R_c``, see :mod:`sea_hri.model.kinematics`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from ..core.errors import ConfigError
from ..core.validation import finite_number, finite_vector


@runtime_checkable
class Trajectory(Protocol):
    """A desired task trajectory."""

    m: int

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_d, x_d', x_d'')`` at time ``t`` [s], each ``(m,)``."""
        ...


def _vector(name: str, value: Sequence[float] | np.ndarray | float, m: int | None = None) -> np.ndarray:
    return finite_vector(f"trajectory {name}", value, m)


def _scalar(name: str, value: float) -> float:
    return finite_number(f"trajectory {name}", value)


class Circle:
    """``x_d = c + r (sin(ωt + φ) u + cos(ωt + φ) v)`` [task units].

    Args:
        center: ``c`` (m,).
        radius: ``r`` (> 0).
        omega: ``ω`` [rad/s].
        u, v: Axes of the circle (m,), default the first two unit vectors; they need not be
            orthonormal (an ellipse is fine), but must not be parallel.
        phase: ``φ`` [rad].
    """

    def __init__(
        self,
        center: Sequence[float],
        radius: float,
        omega: float,
        u: Sequence[float] | None = None,
        v: Sequence[float] | None = None,
        phase: float = 0.0,
    ) -> None:
        self.center = _vector("center", center)
        self.m = self.center.size
        if self.m < 2:
            raise ConfigError("trajectory center: a circle needs m >= 2 task coordinates")
        self.radius = _scalar("radius", radius)
        if self.radius <= 0:
            raise ConfigError(f"trajectory radius = {radius!r} must be > 0")
        self.omega = _scalar("omega", omega)
        self.phase = _scalar("phase", phase)
        eye = np.eye(self.m)
        self.u = _vector("u", eye[0] if u is None else u, self.m)
        self.v = _vector("v", eye[1] if v is None else v, self.m)
        cross = np.dot(self.u, self.u) * np.dot(self.v, self.v) - np.dot(self.u, self.v) ** 2
        if cross <= 1e-12:
            raise ConfigError("trajectory axes u and v are parallel or zero")
        self._axes = np.vstack([self.u, self.v])  # (2, m)
        self._coef = np.zeros((3, 2))
        self._out = np.zeros((3, self.m))  # rows x_d, x_d', x_d''
        self._x, self._dx, self._ddx = self._out[0], self._out[1], self._out[2]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_d, x_d', x_d'')`` (arrays owned by the trajectory, overwritten next call)."""
        a = self.omega * t + self.phase
        s, c = math.sin(a), math.cos(a)
        r, w = self.radius, self.omega
        rw, rww = r * w, r * w * w
        C = self._coef
        C[0, 0], C[0, 1] = r * s, r * c
        C[1, 0], C[1, 1] = rw * c, -rw * s
        C[2, 0], C[2, 1] = -rww * s, -rww * c
        C.dot(self._axes, self._out)
        self._x += self.center
        return self._x, self._dx, self._ddx


class Sinusoid:
    """``x_d = offset + amplitude sin(ω t + φ)`` per coordinate.

    Args:
        offset, amplitude: (m,) or scalars (then ``m`` from the other, or 1).
        omega: ``ω`` [rad/s]. phase: ``φ`` [rad].
    """

    def __init__(
        self, offset: Sequence[float] | float, amplitude: Sequence[float] | float, omega: float, phase: float = 0.0
    ) -> None:
        off = _vector("offset", offset)
        amp = _vector("amplitude", amplitude)
        self.m = max(off.size, amp.size)
        self.offset = _vector("offset", off, self.m)
        self.amplitude = _vector("amplitude", amp, self.m)
        self.omega = _scalar("omega", omega)
        self.phase = _scalar("phase", phase)
        self._coef = np.zeros((3, 1))  # (s, ω c, −ω² s) per call

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_d, x_d', x_d'')`` (new arrays: the rows of a block made by this call)."""
        a = self.omega * t + self.phase
        s, c = math.sin(a), math.cos(a)
        w = self.omega
        coef = self._coef
        coef[0, 0], coef[1, 0], coef[2, 0] = s, w * c, -w * w * s
        # offset + A s, A (ω c), A (−ω² s) in one product (the same elementwise operations)
        out = np.multiply(coef, self.amplitude)
        out[0] += self.offset
        return out[0], out[1], out[2]


class Constant:
    """``x_d = x`` constant (zero derivatives)."""

    def __init__(self, x: Sequence[float] | float) -> None:
        self.x = _vector("x", x)
        self.x.setflags(write=False)
        self.m = self.x.size
        self._zero = np.zeros(self.m)
        self._zero.setflags(write=False)

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, 0, 0)`` (read-only arrays)."""
        return self.x, self._zero, self._zero


def paper_circle() -> Circle:
    """The two-link path of section V-A (63): ``(0.2 + 0.2 sin 0.5t, 0.4 + 0.2 cos 0.5t)`` [m]."""
    return Circle(center=(0.2, 0.4), radius=0.2, omega=0.5)


class HeldOrientation:
    """The desired pose of a ``pose`` task: a position path with the orientation held.

    ``x_d = [p_d(t); 0, 0, 0]`` [m; rad]: the orientation coordinates ``φ = log3(R R_cᵀ)`` of the
    pose task are taken about the held orientation ``R_c`` (``TaskSpec.rotation``), so ``φ_d = 0``
    holds ``R_c`` and ``x − x_d = [p − p_d; log3(R R_cᵀ)]`` is the log-map error.

    Args:
        position: The position path ``p_d(t)`` [m], a trajectory with ``m = 3``.
    """

    m = 6

    def __init__(self, position: Trajectory) -> None:
        if not isinstance(position, Trajectory) or position.m != 3:
            raise ConfigError(
                f"a held-orientation pose path needs a 3-D position path, got m = {getattr(position, 'm', None)!r}"
            )
        self.position = position
        self._out = np.zeros((3, 6))  # rows x_d, x_d', x_d''; the orientation columns stay 0
        self._x, self._dx, self._ddx = self._out[0], self._out[1], self._out[2]

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_d, x_d', x_d'')`` (arrays owned by the trajectory, overwritten next call)."""
        p, dp, ddp = self.position.evaluate(t)
        self._x[:3] = p
        self._dx[:3] = dp
        self._ddx[:3] = ddp
        return self._x, self._dx, self._ddx
