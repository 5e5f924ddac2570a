"""The measurement a plant or a driver hands to a controller, once per control period."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import MeasurementError


@dataclass(frozen=True)
class Measurement:
    """One timestamped sample of an SEA-driven robot.

    All joint arrays have shape ``(n,)`` with ``n`` the number of actuated joints,
    in the joint order of :attr:`sea_hri.model.robot.SEARobot.joint_names`.

    Attributes:
        t: Time of the sample [s].
        q: Link-side joint angles [rad] (or positions [m] for prismatic joints).
        dq: Link-side joint velocities [rad/s].
        theta: Motor (rotor) positions reflected to the joint [rad].
        dtheta: Motor velocities reflected to the joint [rad/s].
        f_e: Task-space interaction force [N], shape ``(m,)``, where a force
            sensor is present; ``None`` otherwise.
        tau_o: SEA output torque ``K (theta - q)`` [N·m], shape ``(n,)``, where
            measured directly (spring deflection sensor); ``None`` otherwise.
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    f_e: np.ndarray | None = None
    tau_o: np.ndarray | None = None

    def validate(self, n: int, m: int | None = None) -> Measurement:
        """Check shapes and finiteness; return ``self`` or raise :class:`MeasurementError`.

        Args:
            n: Expected number of joints.
            m: Expected task dimension of ``f_e`` (skipped when ``None``).
        """
        if _surely_valid(self, n, m):  # the common case first: a few dot products, no numpy reductions
            return self
        if not np.isfinite(self.t):
            raise MeasurementError(f"measurement time is not finite: {self.t!r}", field="t")
        for name in ("q", "dq", "theta", "dtheta", "tau_o"):
            value = getattr(self, name)
            if value is None:
                if name == "tau_o":
                    continue
                raise MeasurementError(f"measurement field {name!r} is missing", field=name)
            if np.shape(value) != (n,):
                raise MeasurementError(
                    f"measurement field {name!r} has shape {np.shape(value)}, expected ({n},)", field=name
                )
            if not np.all(np.isfinite(value)):
                raise MeasurementError(f"measurement field {name!r} is not finite: {value!r}", field=name)
        if self.f_e is not None:
            if m is not None and np.shape(self.f_e) != (m,):
                raise MeasurementError(
                    f"measurement field 'f_e' has shape {np.shape(self.f_e)}, expected ({m},)", field="f_e"
                )
            if not np.all(np.isfinite(self.f_e)):
                raise MeasurementError(f"measurement field 'f_e' is not finite: {self.f_e!r}", field="f_e")
        return self


_F64 = np.dtype(np.float64)


def _surely_valid(meas: Measurement, n: int, m: int | None) -> bool:
    """True only if :meth:`Measurement.validate` ``(n, m)`` passes: float64 arrays of the right shapes whose
    sums of squares are finite (no numpy reduction; a value above ~1e154 overflows the test, which
    is then left to the element-wise checks). False says nothing: those checks then decide."""
    t, tau_o, f_e = meas.t, meas.tau_o, meas.f_e
    if type(t) is not float or not math.isfinite(t):
        return False
    shape, nd, f64 = (n,), np.ndarray, _F64
    total = 0.0
    for x in (meas.q, meas.dq, meas.theta, meas.dtheta):
        if type(x) is not nd or x.dtype is not f64 or x.shape != shape:
            return False
        total += x.dot(x)
    if tau_o is not None:
        if type(tau_o) is not nd or tau_o.dtype is not f64 or tau_o.shape != shape:
            return False
        total += tau_o.dot(tau_o)
    if f_e is not None:
        if type(f_e) is not nd or f_e.dtype is not f64 or f_e.ndim != 1 or (m is not None and f_e.shape != (m,)):
            return False
        total += f_e.dot(f_e)
    return math.isfinite(total)
