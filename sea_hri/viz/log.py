"""The signals a replay reads from a run's log: :data:`LOG_KEYS`, loaded and validated by :func:`load_log`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError
from ..model.robot import SEARobot

#: Keys a log must have for :func:`replay` / :func:`export_html` (one row per control step, SI).
LOG_KEYS = ("t", "q", "x", "x_d", "f_e", "w")


def _log_value(log: Any, key: str) -> Any:
    if isinstance(log, Mapping) or hasattr(log, "files"):
        try:
            return log[key]
        except KeyError:
            return None
    return getattr(log, key, None)


def load_log(log: Any, robot: SEARobot | None = None) -> dict[str, np.ndarray]:
    """The arrays of :data:`LOG_KEYS` from a log, validated.

    Args:
        log: A mapping (``dict``, ``numpy`` ``NpzFile``), an object with those attributes
            (``SimulationLog``), or the path of an ``.npz`` file.
        robot: If given, ``q`` must have ``robot.n`` columns and ``x``, ``x_d``, ``f_e`` ``robot.m``.

    Returns:
        ``{"t": (N,), "q": (N, n), "x": (N, m), "x_d": (N, m), "f_e": (N, m), "w": (N,)}`` float arrays.

    Raises:
        ConfigError: a key is missing, has the wrong shape, is not finite, or ``t`` decreases
            (the message names the key).
    """
    if isinstance(log, (str, Path)):
        path = Path(log)
        try:
            with np.load(path) as npz:
                return load_log({k: npz[k] for k in npz.files}, robot)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{path}: cannot read the log: {exc}") from exc
    out: dict[str, np.ndarray] = {}
    for key in LOG_KEYS:
        value = _log_value(log, key)
        if value is None:
            raise ConfigError(f"log: key {key!r} is missing; a log needs {list(LOG_KEYS)}")
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"log: {key!r} is not numeric: {exc}") from exc
        if key in ("t", "w"):
            array = array.reshape(-1) if array.ndim == 2 and 1 in array.shape else array
            if array.ndim != 1:
                raise ConfigError(f"log: {key!r} must have one value per row, got shape {array.shape}")
        elif array.ndim == 1:
            array = array[:, None]
        if array.ndim not in (1, 2):
            raise ConfigError(f"log: {key!r} must be (N,) or (N, k), got shape {array.shape}")
        bad = ~np.isfinite(array).reshape(len(array), -1).all(axis=1) if array.size else np.zeros(0, bool)
        if bad.any():
            raise ConfigError(f"log: {key!r} is not finite at row {int(np.argmax(bad))}")
        out[key] = array
    N = len(out["t"])
    if N == 0:
        raise ConfigError("log: 't' is empty")
    for key, array in out.items():
        if len(array) != N:
            raise ConfigError(f"log: {key!r} has {len(array)} rows, 't' has {N}")
    if np.any(np.diff(out["t"]) < 0):
        raise ConfigError(f"log: 't' decreases at row {int(np.argmax(np.diff(out['t']) < 0)) + 1}")
    m = out["x"].shape[1]
    for key in ("x_d", "f_e"):
        if out[key].shape[1] != m:
            raise ConfigError(f"log: {key!r} has {out[key].shape[1]} columns, 'x' has {m}")
    if robot is not None:
        if out["q"].shape[1] != robot.n:
            raise ConfigError(f"log: 'q' has {out['q'].shape[1]} columns, robot {robot.name!r} has {robot.n} joints")
        if m != robot.m:
            raise ConfigError(f"log: 'x' has {m} columns, the task of robot {robot.name!r} has {robot.m}")
    return out
