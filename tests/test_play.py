"""`sea-hri play` in headless Debian Chromium (Playwright): a scripted mouse drag of the handle pushes the arm.

Skipped where /usr/bin/chromium is not installed. The verdict is read from the run's own log
(simulated time), never from the wall clock: a loaded machine only makes the run slower.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sea_hri.sim.simulation import SimulationLog

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


HUD_T = (
    "() => { const h = window.sea_hri_hud; return h && h.lines.length ? parseFloat(h.lines[0].text.slice(4)) : -1; }"
)


def test_a_mouse_drag_pushes_the_arm_and_it_returns_to_its_path(tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    port = _free_port()
    out = tmp_path / "play"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "sea_hri", "play", "paper_fig6", "--duration", "12", "--port", str(port)]
        + ["--out", str(out)],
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
            # the arm has converged to its circle (about 2 s, Fig. 6 (b)) and the handle is drawn
            page.wait_for_function(f"({HUD_T})() >= 4.0 && window.sea_hri_play.handleScreen() !== null", timeout=120000)
            x0, y0 = page.evaluate("() => window.sea_hri_play.handleScreen()")
            page.mouse.move(x0, y0)
            page.mouse.down()
            page.mouse.move(x0 + 25, y0, steps=5)  # to the right on the screen: +x of the xz plane
            assert page.evaluate("() => window.sea_hri_play.dragging()")
            t_grab = page.evaluate(HUD_T)
            page.wait_for_function(f"({HUD_T})() >= {t_grab + 1.0}", timeout=120000)
            page.mouse.up()
            page.wait_for_function(
                "window.sea_hri_hud && window.sea_hri_hud.status.includes('finished')", timeout=120000
            )
            context.close()
        proc.communicate(timeout=60)
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    log = SimulationLog.load_npz(out / "log.npz")
    handle = np.load(out / "handle.npz")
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
    print(f"play: drag at t = {t_on:.3f} s, w < 0.5 after {1000 * latency:.0f} ms, held {t_off - t_on:.2f} s")
    assert log.w[k_w] < 0.5 and latency < 0.05  # measured 11-20 ms; the issue asks < 200 ms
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
    assert back < 0.01
    assert json.loads((out / "summary.json").read_text())["duration_s"] == 12.0
