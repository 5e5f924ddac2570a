#!/usr/bin/env python3
"""Show an SEA robot in the meshcat viewer (loopback only), move it, and export an offline HTML replay.

The script opens the viewer (its URL is printed: open it in a browser on this machine), draws
an obstacle and a circular desired path, then sweeps the joints for ``--seconds`` while a
:class:`sea_hri.viz.viewer.LiveView` shows the arm, a made-up push of the human (the force arrow at
the end effector) and the mode colour (blue: robot in charge, w = 1; orange: human in charge,
w = 0). With ``--html FILE`` the same motion is written as a self-contained page that plays
offline.

    python examples/show_robot.py                       # the paper's two-link arm
    python examples/show_robot.py panda --seconds 20 --browser
    python examples/show_robot.py two_link --seconds 4 --html /tmp/two_link.html
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sea_hri import Measurement, TaskKinematics, load_robot
from sea_hri.viz import LiveView, export_html, open_viewer


def scripted_run(robot, seconds: float, dt: float = 1e-3) -> dict[str, np.ndarray]:
    """A made-up run (not a simulation): joints sweep sinusoidally about ``q0``; a human pushes
    along the first task axis from 40 % to 70 % of the run, and the weight factor w drops to 0 then."""
    t = np.arange(int(round(seconds / dt))) * dt
    amplitude = np.full(robot.n, 0.4)
    q = robot.q0 + amplitude * np.sin(2 * np.pi * 0.25 * t)[:, None] * np.cos(np.arange(robot.n))
    kin = TaskKinematics(robot)
    x = np.array([kin.position(qk) for qk in q])
    pushing = (t >= 0.4 * seconds) & (t < 0.7 * seconds)
    f_e = np.zeros((len(t), robot.m))
    f_e[pushing, 0] = 15.0  # [N] (or [N·m] for a joint task)
    w = np.where(pushing, 0.0, 1.0)
    x_d = x[0] + 0.0 * x  # desired: hold the start (the sweep is what the human and robot do)
    return {"t": t, "q": q, "x": x, "x_d": x_d, "f_e": f_e, "w": w}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("robot", nargs="?", default="two_link", help="shipped robot name, URDF or .toml")
    parser.add_argument("--seconds", type=float, default=10.0, help="length of the motion [s]")
    parser.add_argument("--port", type=int, default=None, help="web port (default: first free from 7000)")
    parser.add_argument("--browser", action="store_true", help="open the page in the default browser")
    parser.add_argument("--html", metavar="FILE", help="also write an offline HTML replay of the motion")
    args = parser.parse_args()

    robot = load_robot(args.robot)
    log = scripted_run(robot, args.seconds)
    viewer = open_viewer(robot, open_browser=args.browser, port=args.port)
    try:
        if robot.task.kind != "joint":  # an obstacle near the start of the end effector
            p = viewer.frame_position(robot.q0)
            viewer.draw_obstacles(
                [{"name": "ball", "kind": "sphere", "size": 0.06, "position": p + np.array([0.0, 0.0, 0.15])}]
            )
        live = LiveView(viewer, rate_hz=30.0)
        start = time.perf_counter()
        for k, t in enumerate(log["t"]):  # paced in wall time, like a real-time run
            while time.perf_counter() - start < t:
                time.sleep(2e-4)
            q = log["q"][k]
            meas = Measurement(
                t=float(t), q=q, dq=np.zeros(robot.n), theta=q, dtheta=np.zeros(robot.n), f_e=log["f_e"][k]
            )
            live(k, meas, np.zeros(robot.n), {"w": log["w"][k], "x": log["x"][k], "x_d": log["x_d"][k]})
        live.flush()
        print(
            f"showed {live.frames} frames in {time.perf_counter() - start:.1f} s; "
            f"{1e3 * live.busy_s / max(live.frames, 1):.2f} ms per frame"
        )
    finally:
        viewer.close()
    if args.html:
        print("wrote", export_html(robot, log, args.html, fps=30))


if __name__ == "__main__":
    main()
