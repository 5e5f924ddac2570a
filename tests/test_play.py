"""`sea-hri play` in headless Debian Chromium (Playwright): a scripted mouse drag of the handle pushes the arm.

The browser tests are skipped where /usr/bin/chromium is not installed; the last test reads the
page's input messages into the handle without a browser. The verdict is read from the run's own log
(simulated time), never from the wall clock: a loaded machine only makes the run slower.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sea_hri.sim.simulation import SimulationLog

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]

browser = pytest.mark.skipif(
    not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


HUD_T = (
    "() => { const h = window.sea_hri_hud; return h && h.lines.length ? parseFloat(h.lines[0].text.slice(4)) : -1; }"
)


def drag(tmp_path, scenario, hold_s, settle_s, pixels=25, extra=()):
    """Run `sea-hri play SCENARIO` and, once 4 s have been simulated, drag the handle `pixels` to the
    right on the screen for `hold_s` simulated seconds, let go, stop the run with Ctrl-C `settle_s`
    simulated seconds later (the run is long enough for any load: it is paced by the wall clock, and
    a slow browser only moves the drag later); return the log and handle.npz."""
    sync_api = pytest.importorskip("playwright.sync_api")
    port = _free_port()
    out = tmp_path / "play"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "sea_hri", "play", scenario, "--duration", "600", "--port", str(port)]
        + ["--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        lines = [proc.stdout.readline(), proc.stdout.readline()]
        assert "waiting for a browser" in lines[1], lines
        with sync_api.sync_playwright() as p:
            context = p.chromium.launch_persistent_context(
                str(tmp_path / "profile"),
                executable_path=CHROMIUM,
                headless=True,
                args=FLAGS,
                viewport={"width": 640, "height": 480},
            )
            page = context.new_page()
            page.goto(f"http://127.0.0.1:{port}/static/")
            page.wait_for_function(f"({HUD_T})() >= 4.0 && window.sea_hri_play.handleScreen() !== null", timeout=180000)
            # the handle rides on the moving arm: on a loaded machine it can move off the point read a
            # moment before the press; grab again (a press that misses drags nothing, like a real mouse)
            for _ in range(20):
                x0, y0 = page.evaluate("() => window.sea_hri_play.handleScreen()")
                page.mouse.move(x0, y0)
                page.mouse.down()
                if page.evaluate("() => window.sea_hri_play.dragging()"):
                    break
                page.mouse.up()
            page.mouse.move(x0 + pixels, y0, steps=5)
            assert page.evaluate("() => window.sea_hri_play.dragging()")
            t_grab = page.evaluate(HUD_T)
            page.wait_for_function(f"({HUD_T})() >= {t_grab + hold_s}", timeout=180000)
            page.mouse.up()
            t_up = page.evaluate(HUD_T)
            page.wait_for_function(f"({HUD_T})() >= {t_up + settle_s}", timeout=180000)
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=60)
            context.close()
        assert proc.returncode == 130, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert json.loads((out / "summary.json").read_text())["interrupted"] is True
    return SimulationLog.load_npz(out / "log.npz"), np.load(out / "handle.npz")


@pytest.mark.browser
@browser
def test_a_mouse_drag_pushes_the_arm_and_it_returns_to_its_path(tmp_path):
    log, handle = drag(tmp_path, "paper_fig6", 1.0, 5.0)
    held = np.all(np.isfinite(handle["p_m"]), axis=1)
    assert held.any()
    t_on, t_off = handle["t"][held][0], handle["t"][held][-1]
    p_h = handle["p_m"][held][-1][[0, 2]]  # the xz task
    # the mouse went right on the screen: the handle moved to +x in the plane of the xz task
    moved = handle["p_m"][held][-1] - handle["p_m"][held][0]
    print(f"play: handle moved {np.round(100 * moved, 2).tolist()} cm (world)")
    assert moved[0] > 0.03 and abs(moved[1]) < 1e-9 and abs(moved[2]) < 0.2 * moved[0]
    # the force starts with the drag
    pushed = np.linalg.norm(log.f_e, axis=1) > 0
    k_on = int(np.argmax(pushed))
    assert abs(log.t[k_on] - t_on) < 0.02
    print(f"play: |f_e| max {np.linalg.norm(log.f_e, axis=1).max():.1f} N")
    # w below 0.5 within 200 ms (simulated) of the drag
    k_w = k_on + int(np.argmax(log.w[k_on:] < 0.5))
    latency = log.t[k_w] - log.t[k_on]
    # and from the moment the pull reaches the intent threshold R = 2 N (how fast the mouse gets
    # there is the browser's and the machine's business; from there on it is the controller's)
    k_r = k_on + int(np.argmax(np.linalg.norm(log.f_e[k_on:], axis=1) >= 2.0))
    response = log.t[k_w] - log.t[k_r]
    print(
        f"play: drag at t = {t_on:.3f} s, w < 0.5 after {1000 * latency:.0f} ms ({1000 * response:.0f} ms after "
        f"|f_e| reached R = 2 N), held {t_off - t_on:.2f} s"
    )
    assert log.w[k_w] < 0.5 and latency < 0.2  # the bound
    assert 0 < response < 0.025  # measured 11 ms
    # the end effector went toward the handle: off its path in the handle's direction
    k_off = int(np.searchsorted(log.t, t_off))
    e = log.x[k_off] - log.x_d[k_off]
    d = p_h - log.x_d[k_off]
    along = float(e @ d / np.linalg.norm(d))
    gap = float(np.linalg.norm(p_h - log.x[k_off]))
    print(
        f"play: at release {100 * along:.1f} cm off the path toward the handle, {100 * gap:.1f} cm from it "
        f"(the handle {100 * np.linalg.norm(d):.1f} cm from the path)"
    )
    assert along > 0.05 and gap < 0.3 * np.linalg.norm(d)
    # and after release back on its path: the last second within 1 cm
    last = log.t >= log.t[-1] - 1.0
    back = float(np.max(np.linalg.norm(log.x[last] - log.x_d[last], axis=1)))
    print(f"play: last second max |x - x_d| = {1000 * back:.2f} mm; w at the end {log.w[-1]:.2f}")
    assert back < 0.001  # measured 0.03-0.08 mm (the issue asks < 1 cm)


@pytest.mark.browser
@browser
@pytest.mark.slow
@pytest.mark.parametrize(
    ("scenario", "pixels", "extra", "w_drops", "rows"),
    [
        ("ur5_obstacle", 25, (), True, [0, 1, 2]),  # 3-D task: the drag is in the camera's view plane
        # joint task: tau = J^T f on the 0.3 m arm, a stiffer spring; its intent is measured on tau_o
        # (no force sensor, R = 14.3 N.m), which this pull mostly stays below (measured: w stays 1; a slow
        # browser can make the pull harder, then w must yield as above) while the arm follows the handle
        # (its tip moves in the xz plane: the distance is measured there)
        ("paper_exp1", 60, ("--stiffness-N-per-m", "10000", "--max-force-N", "300"), False, [0, 2]),
    ],
)
def test_any_robot_and_task_can_be_pushed(tmp_path, scenario, pixels, extra, w_drops, rows):
    from sea_hri.interaction.handle import HandleInput, HandleSpring
    from sea_hri.scenario import build, load_scenario

    log, handle = drag(tmp_path, scenario, 0.5, 0.2, pixels, extra)
    robot = build(load_scenario(scenario)).robot
    spring = HandleSpring(robot, HandleInput())
    held = np.all(np.isfinite(handle["p_m"]), axis=1)
    t_on, t_off = handle["t"][held][0], handle["t"][held][-1]
    k_on = int(np.argmax(np.linalg.norm(log.f_e, axis=1) > 0))
    assert abs(log.t[k_on] - t_on) < 0.02
    k_off = int(np.searchsorted(log.t, t_off))
    # the arm against its desired point, at their closest over the hold (the ratio of their distances to the
    # handle, smallest from 0.1 s after the grab to the release). Not at the release: the drag holds until the
    # page shows 0.5 s more of simulated time, and the page lags the run (1.5-11 s were held here; in a long
    # hold the arm hovers where the pull is near the intent threshold R), and the desired point moves along the
    # path: a loaded CI run once gave a ratio of 0.59 at the release instant
    ts, ps = handle["t"][held], handle["p_m"][held]
    k_a = int(np.searchsorted(log.t, t_on + 0.1))
    i_h = np.clip(np.searchsorted(ts, log.t[k_a:k_off], side="right") - 1, 0, None)
    p_hw = ps[i_h][:, rows]  # the handle at each step of the hold
    p_arm, p_des = (np.array([spring.point(v) for v in x[k_a:k_off]])[:, rows] for x in (log.x, log.x_d))
    d_arm, d_des = (np.linalg.norm(p_hw - p, axis=1) for p in (p_arm, p_des))
    k_min = int(np.argmin(d_arm / d_des))
    gap, gap_d = float(d_arm[k_min]), float(d_des[k_min])
    k_w = k_on + int(np.argmax(log.w[k_on:] < 0.5))
    print(
        f"play {scenario}: w min {log.w[k_on:].min():.2f}"
        + (f", w < 0.5 after {1000 * (log.t[k_w] - log.t[k_on]):.0f} ms; " if log.w[k_w] < 0.5 else "; ")
        + f"|f_e| max {np.abs(log.f_e).max():.1f}; at their closest in the hold the arm {100 * gap:.2f} cm from "
        f"the handle, its desired point {100 * gap_d:.2f} cm (ratio {gap / gap_d:.3f}; held {t_off - t_on:.2f} s)"
    )
    # measured 0.001-0.008 (ur5_obstacle) and 0.000-0.004 (paper_exp1) in holds of 1.5-6.6 s, quiet and loaded;
    # the bound is set by the shortest hold the drag allows (0.5 s), where the release instant measured 0.16
    assert gap < 0.35 * gap_d
    # the weight answers the intent measure, however fast the (wall-clock paced) drag builds it up:
    # below κR w stays 1; once the measure reaches R, w is below 0.5 within 25 ms
    c = load_scenario(scenario).controller
    if c.intent == "force":
        measure = np.linalg.norm(log.f_e, axis=1)
    else:  # (65): the SEA torque K(θ − q)
        measure = np.linalg.norm(np.asarray(robot.sea.K) * (log.theta - log.q), axis=1)
    crossed = np.flatnonzero(measure[k_on:] >= c.R)
    print(f"play {scenario}: intent measure max {measure[k_on:].max():.2f} (R = {c.R:g}, kappa R = {c.kappa * c.R:g})")
    if crossed.size:
        k_R = k_on + int(crossed[0])
        k_half = k_R + int(np.argmax(log.w[k_R:] < 0.5))
        assert log.w[k_half] < 0.5 and log.t[k_half] - log.t[k_R] < 0.025  # measured 11 ms
    if measure[k_on:].max() < c.kappa * c.R:
        assert log.w[k_on:].min() > 0.99
    if w_drops:  # the 3-D drag reaches R (measured |f_e| 4.3-18.4 N against R = 3 N)
        assert crossed.size and log.w[k_on:].min() < 0.5


class FakeWindow:
    def __init__(self):
        self.replies = []

    def handle_input(self):
        return self.replies.pop(0)


class FakeNode:
    def __init__(self, moves):
        self.moves = moves

    def set_transform(self, T):
        self.moves.append(T[:3, 3].copy())


class FakeViewer:
    def __init__(self):
        import contextlib

        self._window = FakeWindow()
        self.moves = []
        self.meshcat = {"sea_hri/handle": FakeNode(self.moves)}
        self.batch = lambda wait=True: contextlib.nullcontext()

    def frame_position(self, q):
        return np.array([1.0, 2.0, 3.0])


def test_pacer_reads_new_input_messages_into_the_handle_and_records_them():
    from sea_hri import load_robot
    from sea_hri.app.play import Pacer
    from sea_hri.interaction.handle import HandleInput, HandleSpring

    viewer = FakeViewer()
    handle = HandleInput()
    spring = HandleSpring(load_robot("two_link"), handle)
    pacer = Pacer(viewer, handle, spring, speed=1.0)
    q, out = np.zeros(2), np.zeros(3)
    viewer._window.replies = [
        (0, b""),  # nothing yet: the handle sits on the arm
        (1, b'{"active": true, "p": [0.1, 0.0, 0.2]}'),  # held
        (2, b"not json"),  # garbage: released
        (3, b'{"active": true, "p": [0.3, 0.0, 0.4]}'),
        (3, b'{"active": true, "p": [0.3, 0.0, 0.4]}'),  # the same message again: not refreshed
        (4, b'{"active": false}'),
    ]
    pacer.poll(0.0, q)
    assert not handle.latest(out, 1.0)
    pacer.poll(0.1, q)
    assert handle.latest(out, 1.0) and out.tolist() == [0.1, 0.0, 0.2]
    pacer.poll(0.2, q)
    assert not handle.latest(out, 1.0)
    pacer.poll(0.3, q)
    handle._stamp -= 0.3  # 0.3 s pass before the next read, which brings no new message
    pacer.poll(0.4, q)
    assert handle.latest(out, 0.5) and not handle.latest(out, 0.2)  # its age is counted from the message
    pacer.poll(0.5, q)
    assert not handle.latest(out, 1.0)
    np.testing.assert_allclose(
        viewer.moves, [[1, 2, 3], [0.1, 0, 0.2], [1, 2, 3], [0.3, 0, 0.4], [0.3, 0, 0.4], [1, 2, 3]]
    )
    assert pacer.times == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    recorded = np.asarray(pacer.points)
    assert np.isnan(recorded[[0, 2, 5]]).all() and recorded[3].tolist() == [0.3, 0.0, 0.4]
