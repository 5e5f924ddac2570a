"""The task force ``f_e`` a controller takes, from a 6-axis force/torque sensor reading.

``f_e = (R F)[axes]`` [N]: ``F`` the sensor's force (Fx, Fy, Fz) biased, ``R`` the fixed rotation from the
sensor frame to the frame of the task coordinates (the base frame of the robot's task), ``axes`` the
components the task has (a planar arm's ``x, y``: ``(0, 1)``). Only a sensor whose frame is fixed with
respect to that frame is supported: a sensor on the tool of a moving arm needs ``R(q)`` (not implemented).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...core.errors import ConfigError
from .netft import FTSample, NetFTSensor


@dataclass(frozen=True)
class TaskForceConfig:
    """``axes``: task components of ``R F`` (0 x, 1 y, 2 z); ``rotation``: R, 3x3 rows (default identity)."""

    axes: tuple[int, ...] = (0, 1)
    rotation: tuple[tuple[float, ...], ...] = field(default=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))

    def __post_init__(self) -> None:
        if not self.axes or any(a not in (0, 1, 2) for a in self.axes) or len(set(self.axes)) != len(self.axes):
            raise ConfigError(f"force_sensor key 'axes' must be distinct values of 0, 1, 2, got {self.axes!r}")
        R = np.asarray(self.rotation, dtype=float)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ConfigError("force_sensor key 'rotation' must be a 3x3 rotation matrix")


class TaskForce:
    """A sensor and its :class:`TaskForceConfig`: :meth:`read` gives ``(f_e, sample)``."""

    def __init__(self, sensor: NetFTSensor, config: TaskForceConfig = TaskForceConfig()) -> None:
        self.sensor = sensor
        self.config = config
        self.m = len(config.axes)
        self._R = np.asarray(config.rotation, dtype=float)
        self._axes = list(config.axes)

    def read(self) -> tuple[np.ndarray, FTSample]:
        """``f_e`` (m,) [N] of the latest sample, and the sample (age, stale, overload)."""
        s = self.sensor.read()
        return (self._R @ s.wrench[:3])[self._axes], s

    def wrench_for(self, f_e: np.ndarray) -> np.ndarray:
        """The sensor wrench (6,) that reads as ``f_e`` (zero torque): for an emulated sensor."""
        F = np.zeros(3)
        F[self._axes] = f_e
        return np.concatenate([self._R.T @ F, np.zeros(3)])
