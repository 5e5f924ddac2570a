"""Run a scenario: build it, simulate it, and write ``log.npz``, ``summary.json`` and plots.

:func:`run_scenario` is what ``sea-hri run`` calls; the figures are those of :mod:`sea_hri.app.summary`.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np
from tqdm import tqdm

from ..core.errors import ConfigError
from ..core.measurement import Measurement
from ..interaction.obstacles import Clearance, ClearanceMonitor
from ..scenario import Scenario, Setup, build
from ..sim.simulation import SimulationLog, simulate
from .plots import plot_run
from .summary import json_safe, summarize


@dataclass
class RunResult:
    """What :func:`run_scenario` returns.

    Attributes:
        setup: The built scenario (robot, plant, controller, ...).
        log: The log of the run (one row per control step, SI).
        summary: The headline figures of :func:`sea_hri.app.summary.summarize` (also in
            ``summary.json``): a JSON-ready dict, the file's content.
        out_dir: Output directory (``None`` if nothing was written).
        files: Files written, by role: ``log``, ``summary``, ``clearance``, ``scenario``, ``html``
            (a path each), ``plots`` (a list of paths).
        clearance: The arm-obstacle clearance over the run (``None`` without obstacles).
    """

    setup: Setup
    log: SimulationLog
    summary: dict[str, Any]
    out_dir: Path | None
    files: dict[str, Path | list[Path]] = field(default_factory=dict)
    clearance: Clearance | None = None

    @property
    def diverged(self) -> bool:
        """Whether the run diverged."""
        return bool(self.summary.get("diverged"))

    @property
    def interrupted(self) -> bool:
        """Whether the run was stopped by Ctrl-C (:class:`StopOnSigint`) before its end."""
        return bool(self.summary.get("interrupted"))

    @property
    def plots(self) -> list[Path]:
        """The PNG files written (``files["plots"]``; empty without ``plot=True``)."""
        plots = self.files.get("plots", [])
        return plots if isinstance(plots, list) else [plots]


def default_out_dir(scenario: Scenario) -> Path:
    """``runs/<scenario name>`` (relative to the working directory)."""
    return Path("runs") / scenario.name


class _Progress:
    """A tqdm progress bar fed from the ``simulate`` callback, in chunks (cheap per step)."""

    def __init__(self, total: int, description: str, enabled: bool) -> None:
        self.bar: tqdm[None] | None = None
        self.chunk = max(1, total // 200)
        if enabled:
            self.bar = tqdm(
                total=total, desc=description, unit="step", unit_scale=True, leave=False, dynamic_ncols=True
            )

    def __call__(self, k: int, *_: Any) -> None:
        if self.bar is not None and (k + 1) % self.chunk == 0:
            self.bar.update(self.chunk)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class StopOnSigint:
    """``with StopOnSigint() as stop:`` turns the first Ctrl-C (SIGINT) into a request to stop.

    Inside the block the first SIGINT only sets :attr:`requested`; ``stop`` is a ``simulate``
    callback that then ends the run after the current step, so that what ran is kept (and
    written). A second SIGINT raises ``KeyboardInterrupt`` as usual. Outside the main thread
    (where Python cannot install signal handlers) it does nothing.

    Attributes:
        requested: Whether a SIGINT arrived inside the block.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> StopOnSigint:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self._installed = True
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False

    def __call__(self, *_: Any) -> bool:
        """The ``simulate`` callback: True (stop) once a SIGINT arrived."""
        return self.requested


def check_start_clearance(setup: Setup) -> float:
    """The arm's smallest distance [m] to the obstacles present at ``t = 0``, at ``setup.q0``.

    Raises:
        ConfigError: the arm starts inside an obstacle (distance ≤ 0; the message names the
            link and the obstacle) and the scenario does not set
            ``[simulation] allow_start_in_collision = true``.
    """
    scenario = setup.scenario
    if not scenario.obstacles:
        return float("inf")
    monitor = ClearanceMonitor(setup.robot, scenario.obstacles)
    distance, link, obstacle = monitor.min_distance(np.asarray(setup.q0, dtype=float), t=0.0)
    if distance <= 0.0 and not scenario.simulation.allow_start_in_collision:
        raise ConfigError(
            f"the arm starts in collision: link {link!r} is inside obstacle {obstacle!r} "
            f"(signed distance {distance:.4g} m at q0 = {np.round(np.asarray(setup.q0), 4).tolist()} rad); "
            "move the obstacle or [initial], or set [simulation] allow_start_in_collision = true",
            key="initial",
        )
    return distance


def _write_json(path: Path, data: Any) -> None:
    """Write ``data`` as JSON atomically (a temporary file renamed over ``path``): the file is
    always either the old or the new complete JSON, even if the process dies while writing."""
    text = json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _chain(callbacks: Sequence[Callable[..., Any] | None]) -> Callable[..., Any] | None:
    """One ``simulate`` callback calling each of ``callbacks`` (``None`` entries skipped); it asks
    to stop when any of them does."""
    active = [c for c in callbacks if c is not None]
    if not active:
        return None
    if len(active) == 1:
        return active[0]

    def call(k: int, measurement: Measurement, tau: np.ndarray, signals: Mapping[str, Any]) -> bool:
        stop = False
        for c in active:
            stop = bool(c(k, measurement, tau, signals)) or stop
        return stop

    return call


def run_scenario(
    scenario: Scenario,
    out_dir: str | Path | None = None,
    *,
    write: bool = True,
    plot: bool = False,
    progress: bool | None = None,
    callback: Callable[..., Any] | None = None,
    setup: Setup | None = None,
    stop: StopOnSigint | None = None,
) -> RunResult:
    """Simulate a scenario and write its results.

    Args:
        scenario: The scenario (truncate with :meth:`Scenario.with_duration`).
        out_dir: Output directory (default ``runs/<name>``).
        write: Write ``log.npz``, ``summary.json`` (and a copy of the scenario file).
        plot: Also write PNG figures (:func:`sea_hri.app.plots.plot_run`).
        progress: Show a tqdm progress bar (default: only when stdout is a terminal).
        callback: Extra ``simulate`` callback (e.g. :class:`sea_hri.viz.live.LiveView`).
        setup: An already built scenario (default: :func:`sea_hri.scenario.building.build`).
        stop: A :class:`StopOnSigint` (entered by the caller): a Ctrl-C ends the simulation
            early; the steps done are written as usual, ``summary.json`` gets
            ``"interrupted": true`` and ``steps_done`` / ``steps_planned``.

    Returns:
        The :class:`RunResult`.

    Raises:
        ConfigError: the scenario cannot be built (names the key), or the arm starts inside an
            obstacle (:func:`check_start_clearance`).
    """
    setup = setup if setup is not None else build(scenario)
    check_start_clearance(setup)
    if progress is None:
        progress = sys.stdout.isatty()
    steps = int(round(scenario.simulation.duration_s / scenario.control_dt_s))
    bar = _Progress(steps, scenario.name, bool(progress))
    measurement = setup.plant.reset(setup.q0)
    start = time.perf_counter()
    try:
        log = simulate(
            setup.plant,
            setup.controller,
            setup.human,
            scenario.simulation.duration_s,
            callback=_chain([bar if bar.bar is not None else None, callback, stop]),
            measurement=measurement,
        )
    finally:
        bar.close()
    wall = time.perf_counter() - start
    clearance = None
    if scenario.obstacles and len(log.t):
        monitor = ClearanceMonitor(setup.robot, scenario.obstacles)
        clearance = monitor.over_log(log.t, log.q, stride=scenario.report.clearance_stride)
    summary = summarize(setup, log, wall_time_s=wall, clearance=clearance)
    if stop is not None and stop.requested and len(log.t) < steps and not log.diverged:
        summary["interrupted"] = True
        summary["steps_done"] = len(log.t)
        summary["steps_planned"] = steps
    result = RunResult(setup=setup, log=log, summary=summary, out_dir=None, clearance=clearance)
    if not write:
        return result
    out = Path(out_dir) if out_dir is not None else default_out_dir(scenario)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create the output directory: {exc}") from exc
    result.out_dir = out
    log.save_npz(out / "log.npz")
    result.files["log"] = out / "log.npz"
    if clearance is not None:
        # clearance_m: smallest arm-obstacle distance [m] every `stride` steps (inf: not evaluated / no obstacle)
        np.savez_compressed(
            out / "clearance.npz",
            t=np.asarray(log.t),
            clearance_m=clearance.series_m,
            stride=np.array(scenario.report.clearance_stride),
        )
        result.files["clearance"] = out / "clearance.npz"
    if scenario.path is not None and scenario.path.is_file():
        target = out / "scenario.toml"
        if target.resolve() != scenario.path.resolve():
            shutil.copyfile(scenario.path, target)
        result.files["scenario"] = target
    if plot:
        plots = plot_run(
            log,
            out,
            robot=setup.robot,
            summary=summary,
            clearance=None if clearance is None else clearance.series_m,
            obstacles_present=bool(scenario.obstacles),
            obstacles=scenario.obstacles,
        )
        result.files["plots"] = plots
        summary["plots"] = [p.name for p in plots]
    _write_json(out / "summary.json", summary)
    result.files["summary"] = out / "summary.json"
    return result
