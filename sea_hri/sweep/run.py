"""One point of a sweep: the scenario with its overrides, run headless, as one row of figures; never raises.

:func:`run_point` is the task a Dask worker runs. Its row holds ``status`` (``"ok"``, or ``"failed"`` with the
``error`` text and ``traceback``), ``task_wall_s`` and ``task_cpu_s`` (wall and CPU time of the whole task: parse,
build, simulate, summarize [s]; their ratio shows how much of a core the worker had) and the
figures of :data:`FIGURES`: the run's summary (:func:`sea_hri.app.summary.summarize`: tracking by phase, peak and
per-step torque, observer error, human, clearance, divergence, wall time) flattened to dotted column names, plus,
for a scenario with pushes, the push and release figures of the robustness matrix
(:func:`sea_hri.app.robustness.figures`: peak ``|τ|`` and largest ``|Δτ|`` after the push and after the
release, time to yield, time back on the path). A diverged run is ``"ok"``: divergence is a figure
(``diverged``, ``diverged_at_s``).
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..app.robustness import CaseTrace, RobustnessCase, figures
from ..app.run import run_scenario
from ..scenario import Scenario
from ..sim.simulation import SimulationLog
from .spec import scenario_of

STATUS_OK, STATUS_FAILED = "ok", "failed"

#: Figure columns from the summary: ``(column, path in the summary dict, type)`` (SI units as in the names;
#: tracking in task units: m, or rad for a joint task).
SUMMARY_FIGURES: tuple[tuple[str, tuple[str, ...], type], ...] = (
    ("diverged", ("diverged",), bool),
    ("diverged_at_s", ("diverged_at_s",), float),
    ("simulated_s", ("simulated_s",), float),
    ("steps", ("steps",), int),
    ("wall_time_s", ("wall_time_s",), float),
    ("real_time_factor", ("real_time_factor",), float),
    ("tracking.rms", ("tracking_error", "rms"), float),
    ("tracking.max", ("tracking_error", "max"), float),
    *(
        (f"tracking.{phase}.{stat}", ("tracking_error", "phases", phase, stat), float)
        for phase in ("before_push", "human", "after_release")
        for stat in ("rms", "max", "final")
    ),
    ("tracking.converged_at_s", ("tracking_error", "converged_at_s"), float),
    ("tracking.release_s", ("tracking_error", "release_s"), float),
    ("tracking.back_on_path_after_s", ("tracking_error", "back_on_path_after_s"), float),
    ("torque.peak_abs_Nm", ("torque", "peak_abs_Nm"), float),
    ("torque.peak_step_Nm", ("torque", "peak_step_Nm"), float),
    ("torque.peak_spring_torque_Nm", ("torque", "peak_spring_torque_Nm"), float),
    ("torque.rms_Nm", ("torque", "rms_Nm"), float),
    ("observer.max_abs_rad", ("observer_error", "max_abs_rad"), float),
    ("observer.max_abs_after_1s_rad", ("observer_error", "max_abs_after_1s_rad"), float),
    ("human.peak_force", ("human", "peak_force"), float),
    ("human.time_w_below_half_s", ("human", "time_w_below_half_s"), float),
    ("human.mode_switches", ("human", "mode_switches"), int),
    ("human.min_w", ("human", "min_w"), float),
    ("clearance.min_m", ("clearance", "min_m"), float),
    ("clearance.collision", ("clearance", "collision"), bool),
    ("gains.ok", ("gains", "ok"), bool),
)
#: Figure columns of the push and release (:class:`sea_hri.app.robustness.CaseResult` attribute, type; N·m, s).
PHASE_FIGURES: tuple[tuple[str, str, type], ...] = (
    ("push.peak_Nm", "push_peak_Nm", float),
    ("push.step_Nm", "push_step_Nm", float),
    ("push.yield_s", "yield_s", float),
    ("release.peak_Nm", "release_peak_Nm", float),
    ("release.step_Nm", "release_step_Nm", float),
    ("release.back_s", "back_s", float),
    ("saturated_steps", "saturated_steps", int),
)
#: Every figure column, in order, with its type.
FIGURES: tuple[tuple[str, type], ...] = tuple((c, t) for c, _, t in SUMMARY_FIGURES) + tuple(
    (c, t) for c, _, t in PHASE_FIGURES
)
#: The bookkeeping columns of a row (besides the inputs and figures).
META = ("point_id", "index", "status", "error", "traceback", "task_wall_s", "task_cpu_s", "worker")


def _lookup(summary: Mapping[str, Any], path: tuple[str, ...]) -> Any:
    value: Any = summary
    for part in path:
        if not isinstance(value, Mapping):
            return None
        value = value.get(part)
    return value


def _typed(value: Any, kind: type) -> Any:
    if value is None:
        return None
    if kind is float:
        value = float(value)
        return value if np.isfinite(value) else None
    return kind(value)


def push_window_s(scenario: Scenario) -> tuple[float, float] | None:
    """``(t1, t2)`` [s]: start of the first push and end of the last one's release ramp (``None``: no pushes)."""
    human = scenario.human
    pushes: tuple[Any, ...] = human.pushes if human.pushes else human.hand_pushes
    if human.kind not in ("ramp_hold", "pushes", "hand_pushes") or not pushes:
        return None
    return float(pushes[0].t1_s), float(pushes[-1].t2_s)


def phase_figures(log: SimulationLog, window: tuple[float, float], wall_s: float) -> dict[str, Any]:
    """The push and release figures of :data:`PHASE_FIGURES` of a log (push from ``window[0]`` to ``window[1]`` [s]),
    by :func:`sea_hri.app.robustness.figures` (the robustness matrix's definitions)."""
    t = np.asarray(log.t)
    x, x_d = np.asarray(log.x), np.asarray(log.x_d)
    saturated = np.asarray(log.signals.get("saturated", np.zeros(len(t)))).reshape(-1) > 0.5
    trace = CaseTrace(
        t=t,
        err=np.linalg.norm(x - x_d, axis=1),
        w=np.asarray(log.w).reshape(-1),
        tau=np.asarray(log.tau),
        psi_err=np.zeros(len(t)),  # not a figure
        x=x,
        x_d=x_d,
        q=np.asarray(log.q),
        e_o=np.asarray(log.e_o),
        saturated=saturated,
    )
    # the case is only stored in the result; the figures depend on the trace and the window
    result = figures(RobustnessCase(), trace, window[0], window[1], log.diverged_at_s, wall_s)
    return {col: _typed(getattr(result, attr), kind) for col, attr, kind in PHASE_FIGURES}


def empty_figures() -> dict[str, Any]:
    """A row's figures, all ``None`` (a failed point)."""
    return {col: None for col, _ in FIGURES}


def run_point(base_doc: Mapping[str, Any], base_path: str, overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Run one point and return its row (without the inputs and ``point_id``, which the caller adds).

    Never raises: any exception of parsing, building or running the scenario gives ``status = "failed"``
    with ``error`` (``"Type: message"``) and ``traceback``; the figures are then ``None``.

    Args:
        base_doc: The base scenario's TOML document.
        base_path: Its file (relative paths inside it resolve against its directory).
        overrides: ``{dotted key: value}`` of the point.
    """
    start, start_cpu = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {"status": STATUS_OK, "error": None, "traceback": None}
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row.update(empty_figures())
    try:
        scenario = scenario_of(base_doc, Path(base_path), overrides)
        result = run_scenario(scenario, write=False, progress=False)
        summary = result.summary
        row.update({col: _typed(_lookup(summary, path), kind) for col, path, kind in SUMMARY_FIGURES})
        window = push_window_s(scenario)
        if window is not None and len(result.log.t):
            row.update(phase_figures(result.log, window, float(summary["wall_time_s"])))
    except Exception as exc:  # a failing point is recorded, never fatal
        row.update(empty_figures())
        row.update(
            status=STATUS_FAILED,
            error=f"{type(exc).__name__}: {exc}",
            traceback="".join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
        )
    row["task_wall_s"] = time.perf_counter() - start
    row["task_cpu_s"] = time.process_time() - start_cpu
    return row
