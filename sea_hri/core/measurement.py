"""The measurement a plant or a driver hands to a controller, once per control period."""

from __future__ import annotations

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
