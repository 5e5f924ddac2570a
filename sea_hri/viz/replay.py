"""Replay of a logged run in the viewer, and a self-contained HTML page that replays offline."""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from meshcat.animation import Animation

from ..core.validation import positive
from ..model.robot import SEARobot
from .log import load_log
from .viewer import OWN_NODE, Viewer, ViewerConfig, obstacle_fields


def _frame_rows(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Animation frame times ``t0 + i/fps`` [s] up to the last sample, and the log row shown at each
    (the last row at or before the frame time: sample and hold)."""
    times = t[0] + np.arange(int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1) / fps
    rows = np.searchsorted(t, times + 1e-12, side="right") - 1
    return times, np.clip(rows, 0, len(t) - 1)


def _decimate(points: np.ndarray, max_points: int) -> np.ndarray:
    if len(points) <= max_points:
        return points
    idx = np.unique(np.linspace(0, len(points) - 1, max_points).round().astype(int))
    return points[idx]


def replay(
    viewer: Viewer,
    log: Any,
    *,
    fps: float = 30.0,
    play: bool = True,
    repetitions: int = 1,
    obstacles: Iterable[Any] = (),
    max_path_points: int = 5000,
) -> Animation:
    """Load a recorded run into the viewer as a meshcat animation (the browser plays and scrubs it).

    Draws the whole desired and travelled paths, the obstacles, and records per frame (at ``fps``
    frames per second of log time, sample-and-hold of the log rows) the placement of every
    geometry of the arm at ``q`` (visual, and collision if shown), the mode sphere's colour from
    ``w``, the force arrow from ``f_e``, and the visibility of obstacles with
    ``appears_at_s``/``disappears_at_s``. Before it plays, the scene shows the first frame. Every
    animated node has a key at the last frame, so each plays (and seeks) over the whole run.

    Args:
        viewer: The viewer (of the robot that made the log).
        log: See :func:`load_log` (needs ``t, q, x, x_d, f_e, w``).
        fps: Animation frames per second of log time [1/s].
        play: Start playing at once (else the first frame is shown; the page's "Animations"
            panel plays and scrubs it).
        repetitions: How many times it plays.
        obstacles: Obstacles to draw (see :meth:`Viewer.draw_obstacles`).
        max_path_points: Points kept per drawn path.

    Returns:
        The ``meshcat.animation.Animation`` sent.

    Raises:
        ConfigError: bad log (names the key) or ``fps`` ≤ 0.
    """
    fps = positive("replay fps", fps, "1/s")
    robot = viewer.robot
    data = load_log(log, robot)
    times, rows = _frame_rows(data["t"], fps)
    model, pdata = robot.model, robot.model.createData()
    geom_model = viewer.pinocchio.visual_model
    geom_data = geom_model.createData()
    fid = viewer._frame_id
    root = viewer.meshcat

    # static parts: whole paths, obstacles
    every = max(1, len(data["t"]) // max_path_points)
    path_rows = np.unique(np.r_[np.arange(0, len(data["t"]), every), len(data["t"]) - 1])
    travelled = np.array([viewer.frame_position(data["q"][k]) for k in path_rows])
    desired = np.array([viewer.task_point(data["x_d"][k], data["q"][k]) for k in path_rows])
    viewer.draw_desired_path(_decimate(desired, max_path_points))
    viewer.draw_travelled_path(_decimate(travelled, max_path_points))
    obstacle_windows = []
    for obstacle in obstacles:
        name, kind, size, position, rpy, window = obstacle_fields(obstacle)
        viewer.draw_obstacle(name, kind, size, position, rpy=rpy)
        obstacle_windows.append((name, window))

    anim = Animation(default_framerate=fps)
    pv = viewer.pinocchio
    groups = [
        (geom_model, geom_data, [pv.getViewerNodeName(g, pin.GeometryType.VISUAL) for g in geom_model.geometryObjects])
    ]
    if viewer.config.show_collisions:
        groups.append(
            (
                pv.collision_model,
                pv.collision_model.createData(),
                [pv.getViewerNodeName(g, pin.GeometryType.COLLISION) for g in pv.collision_model.geometryObjects],
            )
        )
    levels = viewer.config.mode_levels
    hidden_scale = [1e-6, 1e-6, 1e-6]
    last_level: int | None = None
    last_present: dict[str, bool] = {}
    final = len(rows) - 1
    for i, k in enumerate(rows):
        qp = robot.configuration(data["q"][k])
        pin.forwardKinematics(model, pdata, qp)
        pin.updateFramePlacement(model, pdata, fid)
        frame = anim.at_frame(root, i)
        for gm, gd, nodes in groups:  # rigid placements; a mesh scale stays from display()
            pin.updateGeometryPlacements(model, pdata, gm, gd)
            for g, node in enumerate(nodes):
                frame[node].set_transform(gd.oMg[g].homogeneous)
        p = pdata.oMf[fid].translation.copy()
        T = np.eye(4)
        T[:3, 3] = p
        frame[f"{OWN_NODE}/mode"].set_transform(T)
        # sparse (on change) keys, and every sparse track keyed again at the last frame: the page
        # makes one clip per node, as long as its last key, and a clip that ends early falls back
        # to the static scene (an obstacle that appeared at 1 s was hidden again after it)
        level = viewer.mode_level(float(data["w"][k]))
        if level != last_level or i == final:
            for j in range(levels):
                if last_level is None or j in (level, last_level) or i == final:
                    frame[f"{OWN_NODE}/mode/level{j:02d}"].set_property("visible", "boolean", j == level)
            last_level = level
        # the arrow: keys at every frame (tracks interpolate linearly between keys), hidden by
        # shrinking it to 1e-6 at the end effector
        arrow = viewer._arrow(p, viewer.task_force(data["f_e"][k], data["q"][k]))
        scale: np.ndarray | list[float]
        if arrow is not None:
            shaft, scale, head = arrow
            head_scale = [1.0, 1.0, 1.0]
        else:
            shaft, scale, head, head_scale = T, hidden_scale, T, hidden_scale
        frame[f"{OWN_NODE}/force/shaft"].set_transform(shaft)
        frame[f"{OWN_NODE}/force/shaft"].set_property("scale", "vector3", list(scale))
        frame[f"{OWN_NODE}/force/head"].set_transform(head)
        frame[f"{OWN_NODE}/force/head"].set_property("scale", "vector3", head_scale)
        for name, (t_on, t_off) in obstacle_windows:
            present = t_on <= float(times[i]) < t_off
            if last_present.get(name) != present or i == final:
                frame[f"{OWN_NODE}/obstacles/{name}"].set_property("visible", "boolean", present)
                last_present[name] = present
    # the static state matches the first frame (seen before the animation starts)
    viewer.display(data["q"][rows[0]])
    viewer.update_markers(data["q"][rows[0]], data["f_e"][rows[0]], float(data["w"][rows[0]]))
    viewer.meshcat[f"{OWN_NODE}/force"].set_property("visible", True)  # the animation hides it by scale
    viewer._force_visible = True
    for name, (t_on, t_off) in obstacle_windows:
        viewer.set_visible(f"{OWN_NODE}/obstacles/{name}", t_on <= float(times[0]) < t_off)
    root.set_animation(anim, play=bool(play), repetitions=int(repetitions))
    return anim


def export_html(
    robot: SEARobot,
    log: Any,
    path: str | Path,
    fps: float = 30.0,
    *,
    obstacles: Iterable[Any] = (),
    config: ViewerConfig | None = None,
) -> Path:
    """Write a self-contained HTML page (viewer JS, meshes and motion inlined) that plays the run offline.

    Runs a temporary loopback server, loads the scene and :func:`replay` animation (playing
    once on load; the "Animations" panel of the page replays and scrubs it), and saves
    ``static_html()``. A Panda page is ~15 MB (its meshes).

    Args:
        robot: The robot that made the log.
        log: See :func:`load_log`.
        path: Output ``.html`` file (parent directories are created).
        fps: Animation frames per second of log time.
        obstacles: Obstacles to draw.
        config: Drawing options.

    Returns:
        The path written.
    """
    out = Path(path)
    data = load_log(log, robot)  # fail before starting a server
    with Viewer(robot, config, port=0) as viewer:
        replay(viewer, data, fps=fps, play=True, obstacles=obstacles)
        html = viewer.static_html()
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html, encoding="utf-8")
    return out


def open_viewer(
    robot: SEARobot, *, open_browser: bool = False, port: int | None = None, config: ViewerConfig | None = None
) -> Viewer:
    """Start a loopback viewer showing ``robot`` at ``q0``, print its URL, optionally open a browser tab.

    Close it with :meth:`Viewer.close` (or use it as a context manager).
    """
    viewer = Viewer(robot, config, port=port)
    print(f"sea-hri viewer: {viewer.url}", flush=True)
    if open_browser:
        viewer.open_browser()
    return viewer
