"""Live display of a running simulation in the viewer, throttled to a frame rate."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ..core.validation import integer, positive
from .viewer import Viewer, mode_color


class _Trail:
    """Points of a growing polyline in a fixed buffer; halves its density when full."""

    def __init__(self, capacity: int) -> None:
        self.buffer = np.empty((capacity, 3), dtype=np.float32)
        self.size = 0
        self.stride = 1
        self._skip = 0

    def append(self, p: np.ndarray) -> None:
        self._skip += 1
        if self._skip < self.stride:
            return
        self._skip = 0
        if self.size == len(self.buffer):
            kept = self.buffer[0 : self.size : 2]
            self.size = len(kept)
            self.buffer[: self.size] = kept
            self.stride *= 2
        self.buffer[self.size] = p
        self.size += 1

    @property
    def points(self) -> np.ndarray:
        return self.buffer[: self.size]


class LiveView:
    """A ``simulate()`` callback that shows the run in a :class:`Viewer`, throttled in wall time.

    ``view(k, measurement, tau, signals)`` costs one clock read when no frame is due; at most
    ``rate_hz`` times per wall-clock second it shows the arm at ``measurement.q``, the mode
    ``signals["w"]``, the force ``measurement.f_e``, the obstacles present at ``measurement.t``
    (:meth:`Viewer.show_time`) and, every ``trail_every`` frames, the travelled path (task frame)
    and the desired path (``signals["x_d"]``) so far. Call :meth:`flush` after the run to show
    its last state (the last steps are usually between two frames).

    Args:
        viewer: The viewer.
        rate_hz: Display frames per wall-clock second (> 0).
        trail: Draw the travelled path.
        desired: Draw the desired path as it is reached (off if you drew the whole path yourself).
        trail_every: Redraw the paths every this many frames (≥ 1).
        max_points: Points kept per path (older ones are thinned by 2 when full).
        clock: Wall clock [s] (``time.perf_counter``).
        clearance: ``clearance(q, t) -> (distance [m], link, obstacle)`` of the obstacles present
            (e.g. :meth:`sea_hri.interaction.obstacles.ClearanceMonitor.min_distance`), shown on
            the page's HUD.
        hud: Show time, ``w`` (in its mode colour), ``|f_e|`` and the clearance in the page's
            legend/HUD box (:meth:`Viewer.hud`) at every frame.
        status: The HUD's status line while running.

    Attributes:
        frames: Frames shown so far.
        busy_s: Wall time spent showing them [s].
    """

    def __init__(
        self,
        viewer: Viewer,
        rate_hz: float = 30.0,
        *,
        trail: bool = True,
        desired: bool = True,
        trail_every: int = 3,
        max_points: int = 4000,
        clock: Callable[[], float] = time.perf_counter,
        clearance: Callable[[np.ndarray, float], tuple[float, str, str]] | None = None,
        hud: bool = True,
        status: str = "sea-hri: running",
    ) -> None:
        self.viewer = viewer
        self.period_s = 1.0 / positive("LiveView rate_hz", rate_hz, "Hz")
        integer("LiveView max_points", max_points, 2)
        self.trail_every = integer("LiveView trail_every", trail_every, 1)
        self._travelled = _Trail(max_points) if trail else None
        self._desired = _Trail(max_points) if desired else None
        self._clock = clock
        self._next = -math.inf
        self._last: tuple[Any, Any] | None = None
        self.frames = 0
        self.busy_s = 0.0
        self._clearance = clearance
        self._hud = hud
        self._status = status
        self._hud_lines: list[tuple[str, str | None]] = []

    def __call__(self, k: int, measurement: Any, tau: np.ndarray, signals: Mapping[str, Any]) -> None:
        """The ``simulate()`` callback: ``k`` step index, ``measurement`` (``.q`` [rad], ``.f_e`` [N]),
        ``tau`` [N·m] (unused), ``signals`` (``"w"``, ``"x_d"``)."""
        now = self._clock()
        self._last = (measurement, signals)
        if now < self._next:
            return
        self._next += self.period_s  # on a grid of period_s: the mean rate is rate_hz
        if self._next <= now:  # (first call, or fell behind: restart the grid)
            self._next = now + self.period_s
        self.show(measurement, signals)
        self.busy_s += self._clock() - now

    def show(self, measurement: Any, signals: Mapping[str, Any]) -> None:
        """Show one frame now (no throttling)."""
        viewer = self.viewer
        q = measurement.q
        w = signals.get("w") if signals is not None else None
        with viewer.batch(wait=False):
            t = getattr(measurement, "t", None)
            if t is not None and viewer._obstacle_windows:
                viewer.show_time(float(t))
            viewer.update(
                q, getattr(measurement, "f_e", None), None if w is None else float(np.asarray(w).reshape(-1)[0])
            )
            self.frames += 1
            if self._travelled is not None:
                self._travelled.append(viewer.frame_position(q))
            x_d = signals.get("x_d") if signals is not None else None
            if self._desired is not None and x_d is not None:
                self._desired.append(viewer.task_point(x_d, q))
            if self.frames % self.trail_every == 0:
                self._draw_trails()
        if self._hud:
            self._hud_lines = self.hud_lines(measurement, None if w is None else float(np.asarray(w).reshape(-1)[0]))
            viewer.hud(self._status, self._hud_lines)

    def hud_lines(self, measurement: Any, w: float | None) -> list[tuple[str, str | None]]:
        """The HUD's figure lines ``(text, css colour)`` of a frame: time [s], ``w`` and the mode
        (in the mode sphere's colour), ``|f_e|`` [N], the clearance [m] to the closest obstacle."""
        lines: list[tuple[str, str | None]] = []
        t = getattr(measurement, "t", None)
        if t is not None:
            lines.append((f"t = {float(t):.2f} s", None))
        if w is not None:
            mode = "robot in charge" if w >= 0.5 else "human in charge"
            r, g, b = (int(round(255 * c)) for c in mode_color(w))
            lines.append((f"w = {w:.2f} ({mode})", f"rgb({r},{g},{b})"))
        f_e = getattr(measurement, "f_e", None)
        if f_e is not None:
            unit = "N·m" if self.viewer.robot.task.kind == "joint" else "N"
            lines.append((f"|f_e| = {float(np.linalg.norm(f_e)):.2f} {unit} (red arrow)", "#d62728"))
        if self._clearance is not None and t is not None:
            distance, link, obstacle = self._clearance(np.asarray(measurement.q, dtype=float), float(t))
            if math.isfinite(distance):
                text = f"clearance {distance:.3f} m ({link} to {obstacle})" + (" CONTACT" if distance <= 0 else "")
                lines.append((text, "#7f7f7f" if distance > 0 else "#d62728"))
            else:
                lines.append(("no obstacle present", "#7f7f7f"))
        return lines

    def finish(self, status: str) -> None:
        """Show the last state (:meth:`flush`) and put ``status`` (e.g. "run finished") on the HUD."""
        self.flush()
        if self._hud:
            self.viewer.hud(status, self._hud_lines)

    def _draw_trails(self) -> None:
        if self._travelled is not None:
            self.viewer.draw_travelled_path(self._travelled.points)
        if self._desired is not None:
            self.viewer.draw_desired_path(self._desired.points)

    def flush(self) -> None:
        """Show the last state received (call after the run: the last step may have been skipped)."""
        if self._last is not None:
            self.show(*self._last)
            self._draw_trails()
