"""Closed-loop runner: a plant, a controller and a human, one row of log per control step.

At each control sample ``k`` (time ``t_k``):

1. the human force ``f_k = human.force(t_k, x_k, x'_k)`` is evaluated from the *true* plant
   state (``x, x'`` by :class:`sea_hri.model.kinematics.TaskKinematics`);
2. the controller gets the plant's measurement at ``t_k``, whose ``f_e`` is replaced by
   ``f_k`` plus the plant's force-sensor noise (the plant reports the force applied over the
   *previous* period; a sensor at ``t_k`` reads the current one), and returns ``τ_k``;
3. the row ``k`` is logged, and the plant advances one period under ``τ_k`` and ``f_k`` held.

The run stops early, recording ``diverged_at_s``, if the state or the torque becomes
non-finite or ``|q|`` or ``|q'|`` exceed :data:`DIVERGENCE_LIMITS`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError, MeasurementError, SeaHriError
from ..core.measurement import Measurement
from ..model.kinematics import TaskKinematics
from .plant import ElasticJointPlant, new_measurement

#: ``(|q| [rad], |q'| [rad/s])`` beyond which a run counts as diverged.
DIVERGENCE_LIMITS = (1e3, 1e4)


def beyond_limits(q: np.ndarray, dq: np.ndarray) -> bool:
    """Whether a state counts as diverged: non-finite, or beyond :data:`DIVERGENCE_LIMITS`."""
    if _within_squares(q, _Q2) and _within_squares(dq, _DQ2):  # the common case, without numpy reductions
        return False
    return bool(
        not np.all(np.isfinite(q))
        or not np.all(np.isfinite(dq))
        or np.max(np.abs(q)) > DIVERGENCE_LIMITS[0]
        or np.max(np.abs(dq)) > DIVERGENCE_LIMITS[1]
    )


_Q2, _DQ2 = DIVERGENCE_LIMITS[0] ** 2, DIVERGENCE_LIMITS[1] ** 2
_F64 = np.dtype(np.float64)


def _within_squares(x: np.ndarray, bound2: float) -> bool:
    """``xᵀx < bound2`` for a float64 vector: then every entry is finite and ``|x_i| < √bound2``
    (False, NaN included, says nothing: the caller then tests element-wise)."""
    return type(x) is np.ndarray and x.ndim == 1 and x.dtype == np.float64 and float(x.dot(x)) < bound2


def _surely_finite(x: np.ndarray) -> bool:
    """True only if every entry of a float64 vector is finite (``xᵀx`` finite); False says nothing."""
    return type(x) is np.ndarray and x.ndim == 1 and x.dtype == np.float64 and math.isfinite(x.dot(x))


#: Keys of :meth:`SimulationLog.save_npz` (and of the arrays of the log).
NPZ_KEYS = ("t", "q", "dq", "theta", "dtheta", "theta_d", "tau", "e_o", "x", "x_d", "f_e", "w")


@dataclass
class SimulationLog:
    """One row per control step, SI units.

    Attributes:
        t (N,), q, dq, theta, dtheta, theta_d, tau, e_o (N, n), x, x_d, f_e (N, m), w (N,).
        signals: Every other controller signal, stacked (``{name: (N, ...)}``).
        diverged_at_s: Time of divergence, or ``None``.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    theta_d: np.ndarray
    tau: np.ndarray
    e_o: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    f_e: np.ndarray
    w: np.ndarray
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    diverged_at_s: float | None = None

    @property
    def diverged(self) -> bool:
        """Whether the run stopped on divergence."""
        return self.diverged_at_s is not None

    def save_npz(self, path: str | Path) -> None:
        """Write exactly the keys :data:`NPZ_KEYS` (compressed)."""
        np.savez_compressed(path, **{k: getattr(self, k) for k in NPZ_KEYS})

    @classmethod
    def load_npz(cls, path: str | Path) -> SimulationLog:
        """Read a log written by :meth:`save_npz` (``signals`` empty)."""
        with np.load(path) as data:
            missing = [k for k in NPZ_KEYS if k not in data]
            if missing:
                raise ConfigError(f"{path}: not a simulation log, missing keys {missing}")
            arrays = {k: np.array(data[k]) for k in NPZ_KEYS}
        t, q, dq, theta, dtheta, theta_d, tau, e_o, x, x_d, f_e, w = (arrays[k] for k in NPZ_KEYS)
        return cls(t, q, dq, theta, dtheta, theta_d, tau, e_o, x, x_d, f_e, w)


def _measurement_now(plant: Any, robot: Any) -> Measurement:
    """The measurement of the plant's current true state (used when nothing was stepped yet)."""
    q, theta = plant.q, plant.theta
    return Measurement(
        t=float(plant.t),
        q=q,
        dq=plant.dq,
        theta=theta,
        dtheta=plant.dtheta,
        f_e=np.zeros(robot.m),
        tau_o=np.asarray(robot.sea.K) * (theta - q),
    )


def simulate(
    plant: Any,
    controller: Any,
    human: Any,
    duration_s: float,
    *,
    callback: Callable[[int, Measurement, np.ndarray, Mapping[str, Any]], Any] | None = None,
    measurement: Measurement | None = None,
    reset_controller: bool = True,
) -> SimulationLog:
    """Run ``plant`` under ``controller`` and ``human`` for ``duration_s``.

    Args:
        plant: An :class:`sea_hri.sim.plant.ElasticJointPlant` (or anything with ``robot``,
            ``t``, ``q``, ``dq``, ``theta``, ``dtheta``, ``control_dt_s`` and ``step``), already
            reset to the initial state.
        controller: Anything with ``reset(measurement)``, ``step(measurement) -> τ`` and
            ``signals`` (copied per step, unless the controller has ``signals_fresh = True``: its
            values are then new float64 arrays or floats, kept as they are).
        human: Anything with ``force(t, x, dx) -> f_e``.
        duration_s: Simulated duration [s] (``round(duration_s / control_dt_s)`` steps).
        callback: ``callback(k, measurement, tau, signals)`` after each step (progress,
            live viewer). A truthy return value stops the run.
        measurement: The measurement at the current plant time (default: the plant's true
            state, no noise); pass the one ``plant.reset`` returned to keep its noise.
        reset_controller: Call ``controller.reset`` with the first measurement.

    Returns:
        The :class:`SimulationLog` (truncated at the divergence, if any).
    """
    if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s) and duration_s > 0):
        raise ConfigError(f"duration_s = {duration_s!r} must be a finite number > 0")
    robot = plant.robot
    n, m = robot.n, robot.m
    dt = float(plant.control_dt_s)
    steps = int(round(duration_s / dt))
    kin = TaskKinematics(robot)
    cols: dict[str, np.ndarray] = {
        "t": np.zeros(steps),
        "q": np.zeros((steps, n)),
        "dq": np.zeros((steps, n)),
        "theta": np.zeros((steps, n)),
        "dtheta": np.zeros((steps, n)),
        "theta_d": np.zeros((steps, n)),
        "tau": np.zeros((steps, n)),
        "e_o": np.zeros((steps, n)),
        "x": np.zeros((steps, m)),
        "x_d": np.zeros((steps, m)),
        "f_e": np.zeros((steps, m)),
        "w": np.zeros(steps),
    }
    extra: dict[str, list[Any]] = {}
    meas = measurement if measurement is not None else _measurement_now(plant, robot)
    with np.errstate(over="ignore", invalid="ignore"):
        k_done, diverged = _loop(plant, controller, human, kin, steps, meas, cols, extra, callback, reset_controller)
    arrays = {key: value[:k_done] for key, value in cols.items()}
    signals = {key: np.array(values[:k_done]) for key, values in extra.items()}
    return SimulationLog(**arrays, signals=signals, diverged_at_s=diverged)


def _loop(
    plant: Any,
    controller: Any,
    human: Any,
    kin: TaskKinematics,
    steps: int,
    meas: Measurement,
    cols: dict[str, np.ndarray],
    extra: dict[str, list[Any]],
    callback: Callable[..., Any] | None,
    reset_controller: bool,
) -> tuple[int, float | None]:
    """The stepping loop of :func:`simulate`; returns ``(rows written, diverged_at_s)``."""
    m = kin.x.size
    f_applied = np.zeros(m)  # the force the plant applied over the last period
    fresh = getattr(controller, "signals_fresh", False) is True
    own = type(plant) is ElasticJointPlant
    diverged: float | None = None
    k_done = 0
    for k in range(steps):
        if own:  # the plant's own state arrays, read before the plant.step that changes them (no copies)
            q_true, dq_true, theta_true, dtheta_true = plant._q, plant._dq, plant._theta, plant._dtheta
        else:
            q_true, dq_true = plant.q, plant.dq
        kin.update(q_true, dq_true)
        f = np.asarray(human.force(float(plant.t), kin.x.copy(), kin.J.dot(dq_true)), dtype=float)
        if meas.f_e is not None:
            f_meas = f + (np.asarray(meas.f_e) - f_applied)  # keep the sensor noise
        else:
            f_meas = f
        if type(meas) is Measurement:  # dataclasses.replace, without its generic machinery
            meas = new_measurement(meas.t, meas.q, meas.dq, meas.theta, meas.dtheta, f_meas, meas.tau_o)
        else:
            meas = dataclasses.replace(meas, f_e=f_meas)
        if k == 0 and reset_controller:
            controller.reset(meas)
        try:
            tau = np.array(controller.step(meas), dtype=float)
        except MeasurementError:
            if np.all(np.isfinite(meas.q)) and np.all(np.isfinite(meas.dq)):
                raise
            return k_done, float(meas.t)  # the state went non-finite
        sig = controller.signals
        cols["t"][k] = meas.t
        cols["q"][k] = q_true
        cols["dq"][k] = dq_true
        cols["theta"][k] = theta_true if own else plant.theta
        cols["dtheta"][k] = dtheta_true if own else plant.dtheta
        cols["tau"][k] = tau
        cols["x"][k] = kin.x
        cols["f_e"][k] = f
        for key in ("theta_d", "e_o", "x_d", "w"):
            if key in sig:
                cols[key][k] = sig[key]
        for key, value in sig.items():
            if key not in cols:
                if fresh:  # new float64 arrays and floats (the controller says so): kept as they are
                    extra.setdefault(key, []).append(value)
                elif type(value) is float:  # immutable: stacked as np.array(value) would be
                    extra.setdefault(key, []).append(value)
                elif type(value) is np.ndarray and value.dtype == _F64:  # np.array(value, dtype=float), cheaper
                    extra.setdefault(key, []).append(value.copy())
                else:
                    extra.setdefault(key, []).append(np.array(value, dtype=float))
        k_done = k + 1
        if callback is not None and callback(k, meas, tau, sig):
            break
        if not _surely_finite(tau) and not np.all(np.isfinite(tau)):
            diverged = float(meas.t)
            break
        try:
            meas = plant.step(tau, f)
        except (SeaHriError, FloatingPointError, ValueError):  # non-finite state inside the plant
            diverged = float(plant.t)
            break
        f_applied = f
        if beyond_limits(plant._q, plant._dq) if own else beyond_limits(plant.q, plant.dq):
            diverged = float(plant.t)
            break
    return k_done, diverged
