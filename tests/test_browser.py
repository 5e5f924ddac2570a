"""The viewer in a real browser: headless Debian Chromium (SwiftShader WebGL) driven by Playwright.

Skipped where /usr/bin/chromium is not installed (``apt-get install -y chromium``). Every wait
is on the page's state (meshes under the robot's node, a node's visibility or position), then
on two animation frames so that the canvas shows it; never a fixed sleep.
"""

from __future__ import annotations

import io
import json
import os

import numpy as np
import pinocchio as pin
import pytest
from PIL import Image

from sea_hri import TaskKinematics, load_robot
from sea_hri.viz import Viewer, export_html
from sea_hri.viz.replay import _frame_rows

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} is not installed (apt-get install chromium)"),
]

MESH_COUNT = """(path) => {
    if (typeof viewer === 'undefined' || !viewer.scene_tree) return -1;
    let count = 0;
    viewer.scene_tree.find(path).object.traverse(o => { if (o.isMesh) count++; });
    return count;
}"""
TWO_FRAMES = "() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(() => r(true))))"
NODE_POSITION = "(path) => viewer.scene_tree.find(path).object.position.toArray()"
NODE_VISIBLE = "(path) => viewer.scene_tree.find(path).object.visible"


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),  # a new, empty user data dir
            executable_path=CHROMIUM,
            headless=True,
            args=FLAGS,
            viewport={"width": 640, "height": 480},
        )
        yield context
        context.close()


@pytest.fixture(scope="module")
def two_link():
    return load_robot("two_link")


def screenshot(page) -> np.ndarray:
    page.evaluate(TWO_FRAMES)
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(int)


def changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels whose colour differs by more than 8/255 in some channel."""
    return np.abs(a - b).max(axis=2) > 8


def wait_scene(page, n_meshes: int, timeout_s: float = 60.0) -> None:
    page.wait_for_function(f"({MESH_COUNT})(['meshcat', 'robot', 'visuals']) >= {n_meshes}", timeout=1000 * timeout_s)


def wait_position(page, path: list[str], expected: np.ndarray, timeout_s: float = 10.0) -> None:
    page.wait_for_function(
        f"(() => {{ const p = ({NODE_POSITION})({path!r}); const e = {list(map(float, expected))!r};"
        " return p.every((v, i) => Math.abs(v - e[i]) < 1e-6); })()",
        timeout=1000 * timeout_s,
    )


def geometry_translation(robot, q, index: int) -> np.ndarray:
    data, geom_data = robot.model.createData(), robot.visual_model.createData()
    pin.forwardKinematics(robot.model, data, robot.configuration(q))
    pin.updateGeometryPlacements(robot.model, data, robot.visual_model, geom_data)
    return geom_data.oMg[index].translation.copy()


def hide_robot_and_compare(page, set_visible) -> np.ndarray:
    """Screenshot, hide the robot node, screenshot, show it again; return the changed-pixel mask."""
    shown = screenshot(page)
    set_visible(False)
    page.wait_for_function(f"({NODE_VISIBLE})(['meshcat', 'robot']) === false", timeout=10000)
    hidden = screenshot(page)
    set_visible(True)
    page.wait_for_function(f"({NODE_VISIBLE})(['meshcat', 'robot']) === true", timeout=10000)
    again = screenshot(page)
    assert not changed(shown, again).any(), "the same scene rendered twice differs: renderer not deterministic"
    return changed(shown, hidden)


def test_live_arm_is_drawn_and_moves(browser, two_link):
    page = browser.new_page()
    with Viewer(two_link, port=0) as v:
        page.goto(v.url)
        wait_scene(page, two_link.visual_model.ngeoms)
        link2 = ["meshcat", "robot", "visuals", two_link.visual_model.geometryObjects[1].name]
        q_a, q_b = np.array([0.0, 0.0]), np.array([0.9, -1.2])
        wait_position(page, link2, geometry_translation(two_link, q_a, 1))
        arm_a = hide_robot_and_compare(page, lambda on: v.set_visible("robot", on))
        assert arm_a.sum() > 200, f"hiding the arm changed only {arm_a.sum()} pixels: the arm is not drawn"
        image_a = screenshot(page)
        v.display(q_b)
        wait_position(page, link2, geometry_translation(two_link, q_b, 1))  # the browser got q_b
        arm_b = hide_robot_and_compare(page, lambda on: v.set_visible("robot", on))
        image_b = screenshot(page)
        region = arm_a | arm_b
        moved = changed(image_a, image_b) & region
        assert moved.sum() > 0.5 * min(arm_a.sum(), arm_b.sum()), "the arm did not move on screen"
        assert (arm_a & ~arm_b).sum() > 100  # pixels of the arm at q_a that it left at q_b
    page.close()


def test_exported_page_plays_offline(browser, two_link, tmp_path):
    # a run: the arm swings, the human pushes (w = 0) from 0.5 s on
    t = np.arange(1000) * 1e-3
    q = np.c_[1.2 * t, -1.5 * t]
    kin = TaskKinematics(two_link)
    x = np.array([kin.position(qk) for qk in q])
    f_e = np.where(t[:, None] >= 0.5, [15.0, 0.0], 0.0)
    log = {"t": t, "q": q, "x": x, "x_d": x, "f_e": f_e, "w": np.where(t >= 0.5, 0.0, 1.0)}
    out = export_html(two_link, log, tmp_path / "run.html", fps=30)
    requests: list[str] = []
    page = browser.new_page()

    def refuse_network(route):
        requests.append(route.request.url)
        route.abort()

    page.route("http*://**/*", refuse_network)  # offline: any http(s) fetch would be refused and seen
    page.goto(out.as_uri())
    wait_scene(page, two_link.visual_model.ngeoms)
    page.wait_for_function("viewer.animator.actions.length > 0", timeout=10000)
    _, rows = _frame_rows(t, 30.0)
    link2 = ["meshcat", "robot", "visuals", two_link.visual_model.geometryObjects[1].name]
    images, arms = [], []
    for frame in (3, 27):  # 0.1 s (w = 1, no force) and 0.9 s (w = 0, pushed)
        page.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({frame / 30.0}); }}")
        wait_position(page, link2, geometry_translation(two_link, q[rows[frame]], 1))
        images.append(screenshot(page))
        arms.append(
            hide_robot_and_compare(
                page,
                lambda on: page.evaluate(
                    f"() => {{ viewer.scene_tree.find(['meshcat', 'robot']).object.visible = {str(on).lower()};"
                    " viewer.set_dirty(); }"
                ),
            )
        )
        blue = page.evaluate(f"() => ({NODE_VISIBLE})(['meshcat', 'sea_hri', 'mode', 'level10'])")
        orange = page.evaluate(f"() => ({NODE_VISIBLE})(['meshcat', 'sea_hri', 'mode', 'level00'])")
        assert (blue, orange) == ((True, False) if frame == 3 else (False, True))
        shaft_scale = page.evaluate(
            "() => viewer.scene_tree.find(['meshcat', 'sea_hri', 'force', 'shaft']).object.scale.toArray()"
        )
        expected = [1e-6] * 3 if frame == 3 else [1.0, 15.0 * 0.01, 1.0]  # 15 N at 0.01 m/N
        np.testing.assert_allclose(shaft_scale, expected, rtol=1e-6)
    assert min(a.sum() for a in arms) > 200, "the arm is not drawn in the exported page"
    moved = changed(images[0], images[1]) & (arms[0] | arms[1])
    assert moved.sum() > 0.5 * min(a.sum() for a in arms), "the arm did not move between the two frames"
    assert requests == [], f"the exported page fetched {requests}"
    page.close()


def test_panda_meshes_are_drawn(browser):
    panda = load_robot("panda")
    page = browser.new_page()
    with Viewer(panda, port=0) as v:
        page.goto(v.url)
        wait_scene(page, panda.visual_model.ngeoms, timeout_s=60)  # Collada parsing takes ~5 s
        hand = ["meshcat", "robot", "visuals", panda.visual_model.geometryObjects[8].name]
        wait_position(page, hand, geometry_translation(panda, panda.q0, 8))
        arm = hide_robot_and_compare(page, lambda on: v.set_visible("robot", on))
        assert arm.sum() > 500, f"hiding Panda changed only {arm.sum()} pixels"
    page.close()


ANIMATION_TIME = "() => viewer.animator.actions.reduce((m, a) => Math.max(m, a.time), 0)"


def _state_between(page, path: list[str], lo_s: float, hi_s: float) -> tuple[float, bool, bool]:
    """Wait until the playing animation is between lo_s and hi_s [s] of log time; then (time, visible
    of the node ``path``, visible of the orange mode level), read in one evaluation."""
    handle = page.wait_for_function(
        f"(() => {{ const t = ({ANIMATION_TIME})(); if (t < {lo_s} || t > {hi_s}) return false;"
        f" return [t, ({NODE_VISIBLE})({path!r}), ({NODE_VISIBLE})(['meshcat', 'sea_hri', 'mode', 'level00'])]; }})()",
        timeout=60000,
        polling="raf",
    )
    t, visible, orange = handle.json_value()
    return float(t), bool(visible), bool(orange)


def test_replay_shows_a_late_obstacle_for_as_long_as_it_exists(browser, tmp_path):
    # UR5 (its meshes make the page's commands resolve out of order, which hid the ball before);
    # 20 s of log: a ball appears at 1 s (as in the shipped scenarios) and stays; the human takes
    # over (w = 0) at 0.5 s
    robot = load_robot("ur5")
    t = np.arange(2000) * 1e-2
    q = robot.q0 + 0.02 * t[:, None]
    x = np.array([TaskKinematics(robot).position(qk) for qk in q])
    w = np.where(t >= 0.5, 0.0, 1.0)
    log = {"t": t, "q": q, "x": x, "x_d": x, "f_e": np.zeros_like(x), "w": w}
    ball = {"name": "ball", "kind": "sphere", "size": 0.05, "position": [0.5, 0.0, 0.3], "appears_at_s": 1.0}
    out = export_html(robot, log, tmp_path / "late.html", fps=30, obstacles=[ball])
    node = ["meshcat", "sea_hri", "obstacles", "ball"]
    page = browser.new_page()
    page.goto(out.as_uri())
    wait_scene(page, robot.visual_model.ngeoms)
    page.wait_for_function("viewer.animator.actions.length > 0", timeout=10000)
    # autoplay (the page plays once on load): long after the ball appeared it is still shown
    t_seen, visible, orange = _state_between(page, node, 2.5, 15.0)
    assert visible and orange, f"autoplay at {t_seen:.2f} s: ball visible {visible}, orange mode {orange}"
    # seek, both ways
    for when, expected in ((0.1, False), (12.0, True), (0.9, False), (19.9, True)):
        state = page.evaluate(
            f"() => {{ viewer.animator.pause(); viewer.animator.seek({when}); return ({NODE_VISIBLE})({node!r}); }}"
        )
        assert state is expected, f"after seek to {when} s the ball's visibility is {state}"
    # replay from the start (the panel's reset + play)
    page.evaluate("() => { viewer.animator.reset(); viewer.animator.play(); }")
    t_seen, visible, orange = _state_between(page, node, 2.5, 15.0)
    assert visible and orange, f"replay at {t_seen:.2f} s: ball visible {visible}, orange mode {orange}"
    page.close()


def test_live_view_shows_a_late_obstacle_also_to_a_late_browser(browser, two_link):
    from types import SimpleNamespace

    from sea_hri.viz import LiveView

    node = ["meshcat", "sea_hri", "obstacles", "ball"]
    with Viewer(two_link, port=0) as v:
        v.draw_obstacles(
            [{"name": "ball", "kind": "sphere", "size": 0.05, "position": [0.5, 0.0, 0.3], "appears_at_s": 0.3}]
        )
        live = LiveView(v)
        page = browser.new_page()
        page.goto(v.url)
        wait_scene(page, two_link.visual_model.ngeoms)
        for t_s, expected in ((0.1, False), (0.5, True), (5.0, True)):
            live.show(SimpleNamespace(t=t_s, q=two_link.q0, f_e=None), {"w": 1.0})
            v.flush()
            page.wait_for_function(f"({NODE_VISIBLE})({node!r}) === {str(expected).lower()}", timeout=10000)
        page.close()
        late = browser.new_page()  # a browser that connects after the obstacle appeared sees it
        late.goto(v.url)
        wait_scene(late, two_link.visual_model.ngeoms)
        late.wait_for_function(f"({NODE_VISIBLE})({node!r}) === true", timeout=10000)
        late.close()


THREE_LINK_URDF = """<?xml version="1.0"?>
<robot name="three_link">
  <link name="base"/>
  {links}
  <link name="tip"/>
  {joints}
  <joint name="tip_fixed" type="fixed"><parent link="link3"/><child link="tip"/><origin xyz="0 0 0.4"/></joint>
</robot>
"""


def three_link_robot(tmp_path):
    """A hand-written vertical 3-link arm, 1.2 m tall (the kind of arm that ran out of the frame)."""
    links, joints = [], []
    for i in (1, 2, 3):
        links.append(
            f'<link name="link{i}"><inertial><origin xyz="0 0 0.2"/><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
            '<visual><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></visual>'
            "</link>"
        )
        parent = "base" if i == 1 else f"link{i - 1}"
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="link{i}"/>'
            f'<origin xyz="0 0 {0.0 if i == 1 else 0.4}"/><axis xyz="0 1 0"/>'
            '<limit lower="-3" upper="3" effort="100" velocity="5"/></joint>'
        )
    path = tmp_path / "three_link.urdf"
    path.write_text(THREE_LINK_URDF.format(links="".join(links), joints="".join(joints)))
    sea = tmp_path / "three_link.sea.toml"
    sea.write_text(
        "[defaults]\nstiffness_Nm_per_rad = 100.0\nrotor_inertia_kgm2 = 0.1\nrotor_damping_Nms_per_rad = 1.0\n"
        "link_damping_Nms_per_rad = 1.0\ntorque_limit_Nm = 100.0\n"
    )
    return load_robot(path, sea_file=sea, task="xz", task_frame="tip")  # planar: every axis is y


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "three_link"])
def test_default_camera_frames_the_arm(browser, name, tmp_path):
    robot = three_link_robot(tmp_path) if name == "three_link" else load_robot(name)
    page = browser.new_page()
    with Viewer(robot, port=0) as v:
        page.goto(v.url)
        wait_scene(page, robot.visual_model.ngeoms, timeout_s=60)
        last = robot.visual_model.ngeoms - 1
        node = ["meshcat", "robot", "visuals", robot.visual_model.geometryObjects[last].name]
        wait_position(page, node, geometry_translation(robot, robot.q0, last))
        arm = hide_robot_and_compare(page, lambda on: v.set_visible("robot", on))
    page.close()
    rows, cols = np.flatnonzero(arm.any(axis=1)), np.flatnonzero(arm.any(axis=0))
    height, width = arm.shape
    # the longest extent on screen (a flat arm at q0, like two_link, is a horizontal line)
    fraction = max(rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1) / height
    print(
        f"{name}: arm spans {fraction:.2f} of the frame height, rows {rows[0]}..{rows[-1]}, cols {cols[0]}..{cols[-1]}"
    )
    assert fraction >= 1 / 3, f"{name}: the arm's longest extent is only {fraction:.2f} of the frame height"
    # and it is inside the frame (not cut by an edge)
    assert rows[0] > 0 and rows[-1] < height - 1 and cols[0] > 0 and cols[-1] < width - 1


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_run_view_waits_for_a_browser_stays_open_and_survives_reconnects(browser, tmp_path):
    """`sea-hri run --view --port P --wait --keep-open` as a user runs it: the run starts only once a
    tab is open, the HUD shows time and w, a tab closed and a new one opened after the run still
    gets the scene, and Ctrl-C ends it (exit 0)."""
    import signal
    import subprocess
    import sys
    from pathlib import Path

    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    args = [sys.executable, "-m", "sea_hri", "run", "paper_fig6", "--duration", "1", "--out", str(tmp_path / "r")]
    proc = subprocess.Popen(
        [*args, "--view", "--port", str(port), "--wait", "--keep-open", "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert proc.stdout is not None
        lines = [proc.stdout.readline(), proc.stdout.readline()]
        assert lines[0].strip() == f"sea-hri viewer: http://127.0.0.1:{port}/static/", lines
        assert "waiting for a browser" in lines[1]
        assert not (tmp_path / "r" / "summary.json").exists()  # nothing ran yet
        url = f"http://127.0.0.1:{port}/static/"
        page = browser.new_page()
        page.goto(url)
        wait_scene(page, 2)
        # the run goes on, the HUD follows it and says when it is over
        page.wait_for_function("window.sea_hri_hud && window.sea_hri_hud.status.includes('finished')", timeout=120000)
        hud = page.evaluate("() => window.sea_hri_hud")
        texts = [line["text"] for line in hud["lines"]]
        assert texts[0] == "t = 1.00 s" and texts[1].startswith("w = 1.00 (robot in charge)"), texts
        summary_lines = [proc.stdout.readline()]  # the summary, then the hint
        while summary_lines[-1] and "the viewer stays open" not in summary_lines[-1]:
            summary_lines.append(proc.stdout.readline())
        assert "the viewer stays open" in summary_lines[-1], summary_lines
        page.close()  # the browser goes away...
        again = browser.new_page()  # ...and comes back: the scene is still served
        again.goto(url)
        wait_scene(again, 2)
        again.wait_for_function("window.sea_hri_hud && window.sea_hri_hud.status.includes('finished')")
        again.close()
        assert proc.poll() is None  # still open
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=60)
        assert proc.returncode == 0
        assert json.loads((tmp_path / "r" / "summary.json").read_text())["duration_s"] == 1.0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
