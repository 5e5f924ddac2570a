"""The ``play`` subcommand: push the arm yourself, from the browser.

``sea-hri play SCENARIO [--port P] [--speed 1.0] [--duration S]`` runs the scenario's simulation
paced by the wall clock (``--speed`` times real time; a machine too slow for it runs as fast as
it can) in the live viewer, with a yellow handle at the task point. Dragging the handle with the
mouse or a finger (in the camera's view plane) pulls the task point with the capped spring of
:class:`sea_hri.interaction.handle.HandleSpring`; that force *replaces* the scenario's scripted
human and goes through the controller's force intent like any push (w drops, the arm follows);
on release the handle goes back to the arm and the arm back to its path. The log is written like
``run``'s (``log.npz``, ``summary.json``), plus ``handle.npz``: the handle point received
(``t`` [s] simulated, ``p_m`` (N, 3) [m], NaN while released).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import ConfigError
from ..interaction.handle import HandleInput, HandleSpring, HandleSpringConfig
from ..scenario import build, load_scenario
from .run import StopOnSigint, _chain, run_scenario
from .summary import format_summary

#: Radius of the handle's sphere [m].
HANDLE_RADIUS_M = 0.04
#: Lag behind the wall clock [s] after which the pacing restarts from now instead of catching up.
MAX_LAG_S = 0.05
#: Wall time between two reads of the page's input [s].
POLL_S = 0.01


class Pacer:
    """A ``simulate`` callback that holds the simulation to ``speed`` × the wall clock and feeds the handle.

    A simulation that falls more than :data:`MAX_LAG_S` behind goes on from there (it does not race
    to catch up). At most every :data:`POLL_S` of wall time it reads the page's last ``/input`` message into
    ``handle`` (a new message only: an unchanged one lets the input go stale), moves the handle
    sphere to the held point (or to the arm's task point when released) and records it.

    Args:
        viewer: The :class:`sea_hri.viz.Viewer` (its window reads the input).
        handle: The shared handle input.
        spring: The human model (for its staleness).
        speed: Simulated seconds per wall second (> 0).
    """

    def __init__(self, viewer: Any, handle: HandleInput, spring: HandleSpring, speed: float) -> None:
        self.viewer = viewer
        self.handle = handle
        self.spring = spring
        self.speed = speed
        self._start: float | None = None
        self._next_poll = 0.0
        self._seq = 0
        self._point = np.zeros(3)
        self.times: list[float] = []
        self.points: list[np.ndarray] = []

    def __call__(self, k: int, measurement: Any, tau: np.ndarray, signals: Any) -> None:
        now = time.monotonic()
        t = float(measurement.t)
        if self._start is None:
            self._start = now - t / self.speed
        ahead = self._start + t / self.speed - now
        if ahead < -MAX_LAG_S:  # fell behind (a slow frame, a loaded machine): go on from now, no burst
            self._start = now - t / self.speed
        elif ahead > 0.002:
            time.sleep(ahead)
            now = time.monotonic()
        if now >= self._next_poll:
            self._next_poll = now + POLL_S
            self.poll(t, measurement.q)

    def poll(self, t: float, q: np.ndarray) -> None:
        """Read the page's input, move the handle sphere, record the point at simulated time ``t`` [s]."""
        seq, message = self.viewer._window.handle_input()
        if seq != self._seq:
            self._seq = seq
            try:
                data = json.loads(message)
            except ValueError:
                data = {}
            if isinstance(data, dict) and data.get("active") and isinstance(data.get("p"), list):
                self.handle.set(data["p"])
            else:
                self.handle.release()
        held = self.handle.latest(self._point, self.spring.config.stale_s)
        p = self._point if held else self.viewer.frame_position(q)
        T = np.eye(4)
        T[:3, 3] = p
        with self.viewer.batch(wait=False):
            self.viewer.meshcat["sea_hri/handle"].set_transform(T)
        self.times.append(t)
        self.points.append(self._point.copy() if held else np.full(3, np.nan))


def _cmd_play(args: argparse.Namespace) -> int:
    from ..interaction.obstacles import ClearanceMonitor
    from ..viz import LiveView, open_viewer  # here, not at the top: meshcat adds ~1.2 s to every command

    if not args.speed > 0:
        raise ConfigError(f"--speed must be > 0, got {args.speed}", key="--speed")
    try:
        spring_config = HandleSpringConfig(args.stiffness_N_per_m, args.max_force_N)
    except ConfigError as exc:
        flag = "--stiffness-N-per-m" if "stiffness" in str(exc) else "--max-force-N"
        raise ConfigError(f"{flag}: {exc}", key=flag) from exc
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ConfigError(f"--duration must be > 0 s, got {args.duration}", key="--duration")
        scenario = scenario.with_duration(args.duration)
    out = Path(args.out) if args.out else Path("runs") / f"{scenario.name}_play"
    setup = build(scenario)
    handle = HandleInput()
    spring = HandleSpring(setup.robot, handle, spring_config)
    setup = dataclasses.replace(setup, human=spring)  # the drag replaces the scripted human
    import meshcat.geometry as mg

    viewer = open_viewer(setup.robot, open_browser=args.browser, port=args.port)
    try:
        # larger than the mode sphere and translucent: the mode colour shows through it
        handle_look = mg.MeshLambertMaterial(color=0xF2C80F, opacity=0.55, transparent=True)
        viewer.meshcat["sea_hri/handle"].set_object(mg.Sphere(HANDLE_RADIUS_M), handle_look)
        monitor = None
        if scenario.obstacles:
            viewer.draw_obstacles(scenario.obstacles)
            monitor = ClearanceMonitor(setup.robot, scenario.obstacles)
        live = LiveView(
            viewer,
            clearance=None if monitor is None else monitor.min_distance,
            status="sea-hri play: drag the yellow handle to push the arm",
        )
        pacer = Pacer(viewer, handle, spring, args.speed)
        pacer.poll(0.0, setup.q0)
        if not args.no_wait:
            viewer.hud("sea-hri play: waiting for this page; drag the yellow handle to push the arm")
            print(f"waiting for a browser at {viewer.url} (--no-wait starts at once)", flush=True)
            viewer.wait_for_browser()
        with StopOnSigint() as stop:
            print(
                f"sea-hri play: {scenario.name} ({scenario.simulation.duration_s:g} s at {args.speed:g}x real time); "
                "drag the yellow handle; Ctrl-C stops and keeps what ran",
                file=sys.stderr,
                flush=True,
            )
            result = run_scenario(scenario, out, progress=False, callback=_chain([live, pacer]), setup=setup, stop=stop)
        live.finish(f"sea-hri play: run {'interrupted' if result.interrupted else 'finished'}")
    finally:
        viewer.close()
    np.savez_compressed(out / "handle.npz", t=np.asarray(pacer.times), p_m=np.asarray(pacer.points).reshape(-1, 3))
    print(format_summary(result.summary))
    print(f"  wrote {out}/: log.npz, summary.json, handle.npz")
    return 130 if result.interrupted else (1 if result.diverged else 0)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``play`` to the ``sea-hri`` subcommands."""
    play = sub.add_parser(
        "play",
        help="run a scenario in real time in the browser and push the arm yourself",
        description="Run a scenario paced by the wall clock in the live viewer (loopback URL printed). Drag the "
        "yellow handle at the arm's task point with the mouse or a finger: the drag pulls the arm through a "
        "capped spring f = k (handle - task point), |f| <= f_max, which replaces the scenario's scripted human "
        "and goes through the controller's force intent (w drops, the arm follows; on release it returns to "
        "its path). 3-D tasks are dragged in the camera's view plane; a joint task feels the joint torques "
        "J^T f of the pull on its task frame (else its last frame). Writes log.npz, summary.json and handle.npz "
        "to --out.",
    )
    play.add_argument("scenario", metavar="SCENARIO", help="scenario .toml file, or the name of a shipped scenario")
    play.add_argument("--port", type=int, default=None, help="viewer web port (default: first free of 7000..7099)")
    play.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second (default 1)")
    play.add_argument("--duration", metavar="S", type=float, help="override simulation.duration_s [s]")
    play.add_argument("--out", metavar="DIR", help="output directory (default: runs/<scenario name>_play)")
    play.add_argument(
        "--stiffness-N-per-m",
        dest="stiffness_N_per_m",
        type=float,
        default=HandleSpringConfig.stiffness_N_per_m,
        help=f"spring stiffness k [N/m] (default {HandleSpringConfig.stiffness_N_per_m:g}: 4 cm of drag, 16 N)",
    )
    play.add_argument(
        "--max-force-N",
        dest="max_force_N",
        type=float,
        default=HandleSpringConfig.max_force_N,
        help=f"cap f_max of the spring force [N] (default {HandleSpringConfig.max_force_N:g})",
    )
    play.add_argument("--browser", action="store_true", help="also open a browser tab")
    play.add_argument("--no-wait", action="store_true", help="start without waiting for a browser")
    play.set_defaults(func=_cmd_play)
