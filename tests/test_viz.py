"""Tests of the meshcat viewer (sea_hri.viz, sea_hri.viz.server) that need no browser."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from meshcat.commands import SetTransform
from meshcat.path import Path as MeshcatPath

from sea_hri import ConfigError, Measurement, TaskKinematics, load_robot
from sea_hri.interaction.human import RampHoldForce
from sea_hri.interaction.obstacles import Obstacle
from sea_hri.sim.plant import ElasticJointPlant, PlantConfig
from sea_hri.sim.simulation import simulate
from sea_hri.viz import (
    BLUE,
    ORANGE,
    LiveView,
    Viewer,
    ViewerConfig,
    ViewerError,
    export_html,
    load_log,
    mode_color,
    open_viewer,
    replay,
)
from sea_hri.viz.live import _Trail
from sea_hri.viz.replay import _frame_rows
from sea_hri.viz.server import LoopbackServer, pack_batch, pack_set_transform, unpack_batch
from sea_hri.viz.viewer import _arrow_poses, _rotation_y_to


# ---------------------------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------------------------
def listening_addresses(port: int) -> list[str]:
    """IPv4/IPv6 local addresses in LISTEN state on ``port``, from /proc/net/tcp{,6}."""
    found = []
    for name, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            local, state = fields[1], fields[3]
            addr_hex, port_hex = local.split(":")
            if state != "0A" or int(port_hex, 16) != port:
                continue
            if width == 8:
                found.append(socket.inet_ntop(socket.AF_INET, bytes.fromhex(addr_hex)[::-1]))
            else:
                raw = bytes.fromhex(addr_hex)
                raw = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                found.append(socket.inet_ntop(socket.AF_INET6, raw))
    return found


def outward_ipv4() -> str | None:
    """This machine's address on its default route (a UDP connect sends nothing)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.connect(("192.0.2.123", 9))
        address = s.getsockname()[0]
    except OSError:
        return None
    finally:
        s.close()
    return None if address.startswith("127.") else address


class Recorder:
    """Wraps a viewer's window to record every (type, path, data) command it sends."""

    def __init__(self, viewer: Viewer) -> None:
        self.window = viewer._window
        self.commands: list[tuple[str, str, dict]] = []
        self._send_raw = self.window.send_raw
        self.window.send_raw = self._record

    def _record(self, kind: bytes, path: bytes, data: bytes) -> None:
        self.commands.append((kind.decode(), path.decode(), umsgpack.unpackb(data)))
        self._send_raw(kind, path, data)

    def of(self, kind: str, path_part: str = "") -> list[tuple[str, str, dict]]:
        return [c for c in self.commands if c[0] == kind and path_part in c[1]]

    def clear(self) -> None:
        self.commands.clear()


@pytest.fixture(scope="module")
def two_link_robot():
    return load_robot("two_link")


@pytest.fixture(scope="module")
def one_joint_robot():
    return load_robot("one_joint")


@pytest.fixture(scope="module")
def viewer(two_link_robot):
    v = Viewer(two_link_robot, port=0)
    yield v
    v.close()


def synthetic_log(robot, duration=1.0, dt=1e-3):
    t = np.arange(int(round(duration / dt))) * dt
    q = robot.q0 + np.outer(np.sin(2 * t), np.linspace(0.5, 1.0, robot.n))
    kin = TaskKinematics(robot)
    x = np.array([kin.position(qk) for qk in q])
    f_e = np.zeros((len(t), robot.m))
    f_e[t >= 0.5, 0] = 10.0
    w = np.where(t >= 0.5, 0.0, 1.0)
    return {"t": t, "q": q, "x": x, "x_d": x + 0.01, "f_e": f_e, "w": w}


# ---------------------------------------------------------------------------------------------
# loopback server and its client (sea_hri.viz.server)
# ---------------------------------------------------------------------------------------------
def test_server_listens_on_loopback_only():
    server = LoopbackServer.start(0)
    try:
        assert server.web_url.startswith("http://127.0.0.1:")
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        web = listening_addresses(server.web_port)
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert web == ["127.0.0.1"], web
        assert listening_addresses(zmq_port) == ["127.0.0.1"]
        with urllib.request.urlopen(server.web_url, timeout=5) as reply:  # loopback works
            assert reply.status == 200 and b"MeshCat" in reply.read()
        outward = outward_ipv4()
        if outward is not None:  # the same port on the machine's network address refuses
            with pytest.raises(OSError):
                socket.create_connection((outward, server.web_port), timeout=2).close()
    finally:
        server.stop()
    assert not server.alive()


def test_server_refuses_foreign_host_header():
    server = LoopbackServer.start(0)
    try:
        request = urllib.request.Request(server.web_url, headers={"Host": "attacker.example:80"})
        with pytest.raises(urllib.error.HTTPError) as info:
            urllib.request.urlopen(request, timeout=5)
        assert info.value.code == 403
    finally:
        server.stop()


def test_server_bad_or_busy_port():
    with pytest.raises(ViewerError, match="port"):
        LoopbackServer.start(70000)
    first = LoopbackServer.start(0)
    try:
        with pytest.raises(ViewerError, match="Address already in use"):
            LoopbackServer.start(first.web_port)
    finally:
        first.stop()


def test_batch_roundtrip_and_truncation():
    commands = [(b"set_transform", b"/meshcat/a", b"\x01\x02"), (b"delete", b"/x" * 40, b"")]
    body = pack_batch(commands)
    assert unpack_batch(body[len(b"sea_hri_batch\0") :]) == [list(c) for c in commands]
    with pytest.raises(ValueError):
        unpack_batch(body[len(b"sea_hri_batch\0") : -1])


@pytest.mark.parametrize("path", ["/a", "/meshcat/robot/visuals/panda_link0_0", "/" + "x" * 40, "/" + "y" * 300])
def test_pack_set_transform_matches_umsgpack(path):
    M = np.random.default_rng(1).normal(size=(4, 4))
    command = SetTransform(M, MeshcatPath(tuple(path.strip("/").split("/"))))
    assert command.path.lower() == path
    assert pack_set_transform(path, M) == umsgpack.packb(command.lower())


# ---------------------------------------------------------------------------------------------
# viewer
# ---------------------------------------------------------------------------------------------
def test_open_viewer_prints_url_and_closes(two_link_robot, capsys):
    v = open_viewer(two_link_robot, port=0)
    try:
        assert v.url.startswith("http://127.0.0.1:")
        assert v.url in capsys.readouterr().out
        assert listening_addresses(v.server.web_port) == ["127.0.0.1"]
    finally:
        v.close()
    v.close()  # idempotent
    assert not v.server.alive()


def test_display_sends_pinocchio_transforms(viewer, two_link_robot):
    """The batched fast path sends exactly what Pinocchio's MeshcatVisualizer.display sends."""
    q = np.array([0.3, -0.7])
    rec = Recorder(viewer)
    viewer.display(q)
    ours = rec.of("set_transform", "/robot/")
    rec.clear()
    viewer.pinocchio.display(two_link_robot.configuration(q))
    theirs = rec.of("set_transform", "/robot/")
    rec.window.send_raw = rec._send_raw
    assert len(ours) == two_link_robot.visual_model.ngeoms == len(theirs)
    assert ours == theirs
    # and the transforms are the geometry placements: link2's centre is at l1 (cos q1, sin q1) + ...
    data = two_link_robot.model.createData()
    geom_data = two_link_robot.visual_model.createData()
    pin.forwardKinematics(two_link_robot.model, data, q)
    pin.updateGeometryPlacements(two_link_robot.model, data, two_link_robot.visual_model, geom_data)
    for (_, path, cmd), g in zip(ours, two_link_robot.visual_model.geometryObjects):
        assert path.endswith(g.name)
        matrix = np.array(cmd["matrix"]).reshape(4, 4).T
        np.testing.assert_allclose(matrix, geom_data.oMg[two_link_robot.visual_model.getGeometryId(g.name)].homogeneous)
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
    link2 = np.array(ours[1][2]["matrix"]).reshape(4, 4).T[:3, 3]
    np.testing.assert_allclose(link2, [0.42 * c1 + 0.21 * c12, 0.0, 0.42 * s1 + 0.21 * s12], atol=1e-9)


def test_mode_color():
    assert mode_color(1.0) == pytest.approx(BLUE)
    assert mode_color(0.0) == pytest.approx(ORANGE)
    assert mode_color(0.5) == pytest.approx(tuple(0.5 * (b + o) for b, o in zip(BLUE, ORANGE)))
    assert mode_color(3.0) == pytest.approx(BLUE) and mode_color(-1.0) == pytest.approx(ORANGE)
    assert mode_color(float("nan")) == (0.5, 0.5, 0.5)


@pytest.mark.parametrize("u", [[0, 1, 0], [0, -1, 0], [1, 0, 0], [0.3, -0.4, 0.5], [1e-9, -1, 0]])
def test_rotation_y_to(u):
    u = np.asarray(u, float) / np.linalg.norm(u)
    R = _rotation_y_to(u)
    np.testing.assert_allclose(R @ [0, 1, 0], u, atol=1e-12)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_arrow_poses_tail_at_origin_tip_at_vector():
    origin, vector = np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.05, -0.2])
    shaft, scale, head = _arrow_poses(origin, vector, head_length=0.03)
    S = shaft.copy()
    S[:3, :3] *= scale
    tail = S @ [0, -0.5, 0, 1]  # ends of the unit-height y cylinder
    tip = S @ [0, 0.5, 0, 1]
    np.testing.assert_allclose(tail[:3], origin, atol=1e-12)
    np.testing.assert_allclose(tip[:3], origin + vector, atol=1e-12)
    u = vector / np.linalg.norm(vector)
    np.testing.assert_allclose((head @ [0, 0.015, 0, 1])[:3], origin + vector + 0.03 * u, atol=1e-12)


def test_markers_follow_the_end_effector(viewer, two_link_robot):
    q = np.array([0.4, 0.9])
    rec = Recorder(viewer)
    viewer.update(q, f_e=np.array([20.0, 0.0]), w=0.0)
    rec.window.send_raw = rec._send_raw
    ee = np.array([0.42 * np.cos(0.4) + 0.42 * np.cos(1.3), 0.0, 0.42 * np.sin(0.4) + 0.42 * np.sin(1.3)])
    mode = rec.of("set_transform", "/sea_hri/mode")[-1][2]
    np.testing.assert_allclose(np.array(mode["matrix"]).reshape(4, 4).T[:3, 3], ee, atol=1e-9)
    shown = [c for c in rec.of("set_property", "/sea_hri/mode/level") if c[2]["value"] is True]
    assert shown[-1][1].endswith("level00")  # w = 0: orange level
    shaft = np.array(rec.of("set_transform", "/sea_hri/force/shaft")[-1][2]["matrix"]).reshape(4, 4).T
    tail = shaft @ [0, -0.5, 0, 1]
    tip = shaft @ [0, 0.5, 0, 1]
    np.testing.assert_allclose(tail[:3], ee, atol=1e-9)
    np.testing.assert_allclose(tip[:3] - tail[:3], [20.0 * viewer.config.force_scale_m_per_N, 0, 0], atol=1e-9)
    rec = Recorder(viewer)
    viewer.update(q, f_e=np.zeros(2), w=1.0)  # no force: the arrow is hidden
    rec.window.send_raw = rec._send_raw
    assert rec.of("set_property", "/sea_hri/force")[-1][2]["value"] is False


def test_task_point_and_force_planar(viewer, two_link_robot):
    q = np.array([0.2, 0.3])
    np.testing.assert_allclose(viewer.task_point([0.5, 0.6], q), [0.5, 0.0, 0.6])
    np.testing.assert_allclose(viewer.task_force([3.0, -4.0], q), [3.0, 0.0, -4.0])


def test_task_force_joint_task_is_min_norm_equivalent(one_joint_robot):
    v = Viewer(one_joint_robot, port=0)
    try:
        q = np.array([0.4])
        f = v.task_force(np.array([2.0]), q)
        model, data = one_joint_robot.model, one_joint_robot.model.createData()
        J = np.asarray(pin.computeFrameJacobian(model, data, q, v._frame_id, pin.LOCAL_WORLD_ALIGNED)).reshape(6, 1)[:3]
        np.testing.assert_allclose(J.T @ f, [2.0], atol=1e-12)  # produces the joint torque
        assert np.linalg.norm(f) == pytest.approx(2.0 / np.linalg.norm(J))  # and is the smallest
        np.testing.assert_allclose(v.task_point([0.4], q), v.frame_position(q))
    finally:
        v.close()


@pytest.mark.parametrize(
    "kind,size,check",
    [
        ("sphere", 0.1, lambda g: g["type"] == "SphereGeometry" and g["radius"] == 0.1),
        (
            "box",
            [0.1, 0.2, 0.3],
            lambda g: g["type"] == "BoxGeometry" and (g["width"], g["height"], g["depth"]) == (0.1, 0.2, 0.3),
        ),
        (
            "cylinder",
            [0.05, 0.4],
            lambda g: g["type"] == "CylinderGeometry" and g["height"] == 0.4 and g["radiusTop"] == 0.05,
        ),
        ("capsule", [0.05, 0.4], lambda g: g["type"] == "BufferGeometry"),
    ],
)
def test_draw_obstacle_kinds(viewer, kind, size, check):
    rec = Recorder(viewer)
    viewer.draw_obstacle(f"o_{kind}", kind, size, [0.3, 0.0, 0.2], rpy=[0.0, 0.0, 0.5])
    rec.window.send_raw = rec._send_raw
    obj = rec.of("set_object", f"/sea_hri/obstacles/o_{kind}/shape")[-1][2]["object"]
    assert check(obj["geometries"][0])
    placement = np.array(rec.of("set_transform", f"/sea_hri/obstacles/o_{kind}")[-1][2]["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(placement[:3, 3], [0.3, 0.0, 0.2])
    np.testing.assert_allclose(placement[:3, :3], pin.rpy.rpyToMatrix(0.0, 0.0, 0.5), atol=1e-12)


@pytest.mark.parametrize(
    "kind,size,match",
    [
        ("cone", 0.1, "unknown kind 'cone'"),
        ("sphere", [0.1, 0.2], "sphere needs size"),
        ("box", [0.1, -0.2, 0.3], "box needs size"),
        ("capsule", 0.1, "capsule needs size"),
    ],
)
def test_draw_obstacle_errors(viewer, kind, size, match):
    with pytest.raises(ConfigError, match=match):
        viewer.draw_obstacle("bad", kind, size, [0, 0, 0])
    with pytest.raises(ConfigError, match="position"):
        viewer.draw_obstacle("bad", "sphere", 0.1, [0, 0])


def test_draw_obstacles_from_scenario_obstacles(viewer):
    rec = Recorder(viewer)
    viewer.draw_obstacles(
        [
            Obstacle(name="ball", shape="sphere", position_m=[0.3, 0, 0.3], radius_m=0.05),
            Obstacle(name="post", shape="capsule", position_m=[0.5, 0, 0.1], radius_m=0.03, length_m=0.2),
            {"name": "crate", "kind": "box", "size": [0.1, 0.1, 0.1], "position": [0.2, 0, 0.0]},
        ]
    )
    rec.window.send_raw = rec._send_raw
    paths = {c[1] for c in rec.of("set_object", "/sea_hri/obstacles/")}
    assert paths == {f"/meshcat/sea_hri/obstacles/{n}/shape" for n in ("ball", "post", "crate")}


def test_viewer_config_validation():
    with pytest.raises(ConfigError, match="force_scale_m_per_N"):
        ViewerConfig(force_scale_m_per_N=0.0)
    with pytest.raises(ConfigError, match="mode_levels"):
        ViewerConfig(mode_levels=1)


def test_dead_server_raises_viewer_error(two_link_robot):
    v = Viewer(two_link_robot, port=0, timeout_s=1.0)
    try:
        v.server.process.kill()
        v.server.process.wait()
        with pytest.raises(ViewerError, match="did not answer"):
            v.display(two_link_robot.q0)
    finally:
        v.close()


# ---------------------------------------------------------------------------------------------
# live view
# ---------------------------------------------------------------------------------------------
class FakeClock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_live_view_throttles_in_wall_time(viewer, two_link_robot):
    clock = FakeClock()
    live = LiveView(viewer, rate_hz=30.0, clock=clock)
    q = two_link_robot.q0
    meas = Measurement(t=0.0, q=q, dq=q * 0, theta=q, dtheta=q * 0, f_e=np.zeros(2))
    signals = {"w": 1.0, "x": np.zeros(2), "x_d": np.array([0.3, 0.4])}
    for k in range(2000):  # 2 s of wall time at one call per ms
        clock.now = k * 1e-3
        live(k, meas, np.zeros(2), signals)
    viewer.flush()
    assert live.frames == 60  # frames at 0, 1/30, ..., 59/30 s (one clock read per call)
    live.flush()
    assert live.frames == 61


def test_live_view_in_simulate(viewer, two_link_robot):
    class HoldStill:  # a controller that holds theta at the static equilibrium
        def __init__(self, robot):
            self.theta_d = robot.static_equilibrium_theta(robot.q0)
            self.K = np.asarray(robot.sea.K)
            self.signals = {"w": 1.0, "x": np.zeros(2), "x_d": np.array([0.84, 0.0])}

        def reset(self, m):
            pass

        def step(self, m):
            return self.K * (self.theta_d - m.theta) - 5.0 * m.dtheta

    plant = ElasticJointPlant(two_link_robot, PlantConfig())
    meas = plant.reset(two_link_robot.q0)
    live = LiveView(viewer, rate_hz=1000.0)  # every step is due
    rec = Recorder(viewer)
    log = simulate(
        plant,
        HoldStill(two_link_robot),
        RampHoldForce(0.0, 0.05, 0.01, [5.0, 0.0]),
        0.05,
        callback=live,
        measurement=meas,
    )
    viewer.flush()
    rec.window.send_raw = rec._send_raw
    assert len(log.t) == 50 and live.frames >= 5
    shafts = rec.of("set_transform", "/sea_hri/force/shaft")
    assert shafts, "the human's force was never drawn"
    assert rec.of("set_object", "/sea_hri/travelled_path")


# ---------------------------------------------------------------------------------------------
# logs, replay, export
# ---------------------------------------------------------------------------------------------
def test_load_log_validation(two_link_robot, tmp_path):
    log = synthetic_log(two_link_robot, 0.1)
    data = load_log(log, two_link_robot)
    assert data["q"].shape == (100, 2) and data["w"].shape == (100,)
    np.savez(tmp_path / "run.npz", **log)
    np.testing.assert_array_equal(load_log(tmp_path / "run.npz")["q"], log["q"])

    class Attrs:  # SimulationLog-like
        pass

    obj = Attrs()
    obj.__dict__.update(log)
    np.testing.assert_array_equal(load_log(obj)["x_d"], log["x_d"])
    for key in ("t", "q", "x", "x_d", "f_e", "w"):
        bad = {k: v for k, v in log.items() if k != key}
        with pytest.raises(ConfigError, match=f"'{key}' is missing"):
            load_log(bad)
    bad = dict(log, q=log["q"][:-1])
    with pytest.raises(ConfigError, match="'q' has 99 rows"):
        load_log(bad)
    q = log["q"].copy()
    q[7, 1] = np.nan
    with pytest.raises(ConfigError, match="'q' is not finite at row 7"):
        load_log(dict(log, q=q))
    t = log["t"].copy()
    t[5] = -1.0
    with pytest.raises(ConfigError, match="'t' decreases at row 5"):
        load_log(dict(log, t=t))
    with pytest.raises(ConfigError, match="robot 'two_link' has 2 joints"):
        load_log(dict(log, q=np.zeros((100, 3))), two_link_robot)


def test_frame_rows_sample_and_hold():
    t = np.arange(1000) * 1e-3  # 0 .. 0.999 s
    times, rows = _frame_rows(t, 30.0)
    assert len(times) == 30  # 0, 1/30, ..., 29/30 = 0.967 s
    assert np.all(t[rows] <= times + 1e-12) and np.all(times - t[rows] < 1e-3)


def test_replay_records_the_motion(viewer, two_link_robot):
    log = synthetic_log(two_link_robot, 1.0)
    anim = replay(viewer, log, fps=20.0, play=False)
    clips = {path.lower(): clip for path, clip in anim.clips.items()}
    _, rows = _frame_rows(log["t"], 20.0)
    assert len(rows) == 20
    g = two_link_robot.visual_model.geometryObjects[1]
    track = clips[f"/meshcat/robot/visuals/{g.name}"].tracks["position"]
    assert track.frames == list(range(20))
    data = two_link_robot.model.createData()
    geom_data = two_link_robot.visual_model.createData()
    for frame in (0, 7, 19):
        pin.forwardKinematics(two_link_robot.model, data, log["q"][rows[frame]])
        pin.updateGeometryPlacements(two_link_robot.model, data, two_link_robot.visual_model, geom_data)
        np.testing.assert_allclose(track.values[frame], geom_data.oMg[1].translation, atol=1e-12)
    # mode: blue level until 0.5 s, then orange (w = 0)
    blue = clips["/meshcat/sea_hri/mode/level10"].tracks["visible"]
    orange = clips["/meshcat/sea_hri/mode/level00"].tracks["visible"]
    assert blue.frames == [0, 10, 19] and blue.values == [True, False, False]
    assert orange.frames == [0, 10, 19] and orange.values == [False, True, True]
    # every node's clip lasts the whole run (the page plays one clip per node, as long as its
    # last key; a shorter one falls back to the static scene when it ends)
    for path, clip in clips.items():
        assert max(t.frames[-1] for t in clip.tracks.values()) == 19, path
    # force: hidden (tiny) before 0.5 s, 10 N long after; a key at every frame, so that the
    # linear interpolation of the tracks never shows a half-grown arrow between two keys
    scale = clips["/meshcat/sea_hri/force/shaft"].tracks["scale"]
    assert scale.frames == list(range(20))
    assert all(v == [1e-6] * 3 for v in scale.values[:10])
    assert all(v[1] == pytest.approx(10.0 * viewer.config.force_scale_m_per_N) for v in scale.values[10:])
    assert clips["/meshcat/sea_hri/force/head"].tracks["scale"].frames == list(range(20))


def test_replay_obstacle_visibility(viewer, two_link_robot):
    log = synthetic_log(two_link_robot, 1.0)
    anim = replay(
        viewer,
        log,
        fps=10.0,
        play=False,
        obstacles=[
            {
                "name": "late",
                "kind": "sphere",
                "size": 0.05,
                "position": [0.5, 0, 0.5],
                "appears_at_s": 0.3,
                "disappears_at_s": 0.7,
            }
        ],
    )
    clips = {path.lower(): clip for path, clip in anim.clips.items()}
    track = clips["/meshcat/sea_hri/obstacles/late"].tracks["visible"]
    assert track.frames == [0, 3, 7, 9] and track.values == [False, True, False, False]
    anim = replay(
        viewer,
        log,
        fps=10.0,
        play=False,
        obstacles=[{"name": "stays", "kind": "sphere", "size": 0.05, "position": [0.5, 0, 0.5], "appears_at_s": 0.3}],
    )
    track = {p.lower(): c for p, c in anim.clips.items()}["/meshcat/sea_hri/obstacles/stays"].tracks["visible"]
    assert track.frames == [0, 3, 9] and track.values == [False, True, True]  # kept to the end


def test_replay_rejects_a_log_of_another_robot(viewer, two_link_robot):
    log = synthetic_log(two_link_robot, 0.1)
    with pytest.raises(ConfigError, match="'q' has 3 columns"):
        replay(viewer, dict(log, q=np.zeros((100, 3))))
    with pytest.raises(ConfigError, match="fps"):
        replay(viewer, log, fps=0.0)


def test_export_html_is_self_contained(two_link_robot, tmp_path):
    log = synthetic_log(two_link_robot, 0.5)
    out = export_html(two_link_robot, log, tmp_path / "sub" / "run.html", fps=10)
    html = out.read_text(encoding="utf-8")
    assert "new MeshCat.Viewer" in html and "handle_command_bytearray" in html
    assert "<script src" not in html.replace(" ", "") and "http://" not in html.split("<script>")[0]
    assert 0.5e6 < out.stat().st_size < 5e6  # the viewer JS (~0.85 MB) and the scene are inlined


def test_live_view_shows_obstacles_when_present(two_link_robot):
    v = Viewer(two_link_robot, port=0)
    try:
        rec = Recorder(v)
        v.draw_obstacles(
            [
                Obstacle(
                    name="late",
                    shape="sphere",
                    position_m=[0.5, 0, 0.5],
                    radius_m=0.05,
                    appears_at_s=0.2,
                    disappears_at_s=0.4,
                )
            ]
        )
        live = LiveView(v, rate_hz=1e6)
        q = two_link_robot.q0
        for k, t in enumerate([0.0, 0.1, 0.25, 0.3, 0.5]):
            live(k, Measurement(t=t, q=q, dq=q * 0, theta=q, dtheta=q * 0, f_e=None), np.zeros(2), {"w": 1.0})
        v.flush()
        rec.window.send_raw = rec._send_raw
        toggles = [c[2]["value"] for c in rec.of("set_property", "/sea_hri/obstacles/late")]
        assert toggles == [False, True, False]  # hidden at t = 0, shown at 0.25 s, removed at 0.5 s
    finally:
        v.close()


def test_server_exits_with_its_parent():
    code = (
        "import os, sys; from sea_hri.viz.server import LoopbackServer; s = LoopbackServer.start(0); "
        "print(s.process.pid, flush=True); os._exit(0)"
    )  # no cleanup: the parent just dies
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    pid = int(out.stdout.split()[0])
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                    break  # exited, not yet reaped
        except FileNotFoundError:
            break
        time.sleep(0.1)
    else:
        os.kill(pid, signal.SIGTERM)
        pytest.fail("the server outlived its parent by 10 s")


def test_trail_thins_when_full():
    trail = _Trail(4)
    for i in range(10):
        trail.append(np.array([i, 0.0, 0.0]))
    # capacity 4: 0 1 2 3 -> thin to 0 2, stride 2 -> 0 2 4 6 -> thin to 0 4, stride 4 -> 0 4 8
    np.testing.assert_array_equal(trail.points[:, 0], [0, 4, 8])


def test_exported_page_applies_the_scene_in_order_animation_last(two_link_robot, tmp_path):
    import base64
    import re

    import umsgpack

    log = synthetic_log(two_link_robot, 0.5)
    ball = {"name": "ball", "kind": "sphere", "size": 0.05, "position": [0.5, 0, 0.5], "appears_at_s": 0.2}
    html = export_html(two_link_robot, log, tmp_path / "run.html", fps=10, obstacles=[ball]).read_text()
    payloads = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', html)
    kinds = [umsgpack.unpackb(base64.b64decode(p))["type"] for p in payloads]
    assert kinds[-1] == "set_animation" and kinds.count("set_animation") == 1
    assert "set_property" in kinds[:-1]  # the static visibility comes before the animation
    # one promise chain: each command waits for the previous (not all fetches started at once)
    assert html.count("Promise.resolve()") == 1 and html.count(".then(() => fetch(") == len(payloads)


def test_input_socket_keeps_the_last_message_and_refuses_foreign_hosts_and_origins():
    """`sea-hri play`'s /input websocket: behind the viewer's Host check and tornado's origin check."""
    import asyncio

    import tornado.httpclient
    import tornado.websocket

    from sea_hri.viz.server import LoopbackWindow

    server = LoopbackServer.start(0)
    window = LoopbackWindow(server)
    url = f"ws://127.0.0.1:{server.web_port}/input"

    async def connect(headers):
        request = tornado.httpclient.HTTPRequest(url, headers=headers)
        ws = await tornado.websocket.websocket_connect(request)
        ws.write_message('{"active": true, "p": [0.1, 0.0, 0.2]}')
        ws.write_message('{"active": false}')
        await asyncio.sleep(0.0)
        ws.close()

    async def refused(headers):
        with pytest.raises(tornado.httpclient.HTTPClientError) as info:
            await tornado.websocket.websocket_connect(tornado.httpclient.HTTPRequest(url, headers=headers))
        return info.value.code

    try:
        assert window.handle_input() == (0, b"")
        own = f"127.0.0.1:{server.web_port}"
        assert asyncio.run(refused({"Host": "attacker.example:80"})) == 403
        assert asyncio.run(refused({"Host": own, "Origin": "http://attacker.example"})) == 403
        assert asyncio.run(refused({"Host": own, "Origin": f"http://127.0.0.1:{server.web_port + 1}"})) == 403
        assert window.handle_input() == (0, b"")  # nothing got through
        asyncio.run(connect({"Host": own, "Origin": f"http://{own}"}))
        deadline = time.monotonic() + 10
        while window.handle_input()[0] < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert window.handle_input() == (2, b'{"active": false}')
    finally:
        window.close()
        server.stop()
