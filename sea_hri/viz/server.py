"""A meshcat server that listens on the loopback interface only.

The stock ``meshcat-server`` (meshcat 0.3.2) serves its web page with tornado's
``listen(port)`` and no address, i.e. on every interface (``0.0.0.0``): anyone on the
network could watch, or drive, the viewer. This module runs the same
ZMQ-to-websocket bridge with

* the HTTP/websocket server bound to ``127.0.0.1`` (IPv4 loopback) only,
* the ZMQ command socket bound to ``tcp://127.0.0.1`` only,
* requests refused (403) unless their ``Host`` header is ``127.0.0.1:PORT`` or
  ``localhost:PORT`` (against DNS rebinding; tornado's own origin check already refuses
  websockets opened by pages of other origins),
* no output after the two start-up lines, and exit when the parent process dies,
* a websocket ``/input`` for ``sea-hri play`` (the handle dragged in the page, :data:`PLAY_SCRIPT`)
  behind the same Host check and tornado's origin check; the client reads its last message with
  the ZMQ command ``sea_hri_input`` (:meth:`LoopbackWindow.handle_input`),
* one extra ZMQ command, ``sea_hri_batch`` (:func:`pack_batch`): many meshcat commands in
  one message and one acknowledgement (a Panda frame is ~15 commands; a round trip ~0.3 ms).

It runs in a child process (:class:`LoopbackServer`), so the tornado event loop never
competes with the simulation for the interpreter lock; :class:`LoopbackWindow` is the client
(what ``meshcat.Visualizer`` calls its window), with reply timeouts and batching. Run it by hand with
``python -m sea_hri.viz.server [--port 7000]``.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import os
import select
import socket
import struct
import subprocess
import sys
import tempfile
import time
import webbrowser
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import tornado.httpserver
import tornado.ioloop
import tornado.netutil
import tornado.web
import tornado.websocket
import umsgpack
import zmq
from meshcat.commands import SetTransform
from meshcat.servers import zmqserver
from meshcat.servers.tree import SceneTree, walk

from ..core.errors import ViewerError

#: The only address the server binds.
LOOPBACK = "127.0.0.1"
#: ZMQ command carrying many meshcat commands, acknowledged once (one round trip per frame).
BATCH = "sea_hri_batch"
_BATCH_PREFIX = BATCH.encode("utf-8") + b"\0"
#: First web port tried when none is given (meshcat's default); the next 99 follow.
DEFAULT_WEB_PORT = 7000


_RECORD = struct.Struct(">HHI")


def pack_batch(commands: list[tuple[bytes, bytes, bytes]]) -> bytes:
    """One ``sea_hri_batch`` message (a single ZMQ frame): ``b"sea_hri_batch\\0"``, then per
    command ``(len type, len path, len data)`` as big-endian u16, u16, u32 and the three byte
    strings (``type``, ``path``, msgpack ``data``)."""
    parts = [_BATCH_PREFIX]
    for kind, path, data in commands:
        parts += [_RECORD.pack(len(kind), len(path), len(data)), kind, path, data]
    return b"".join(parts)


def unpack_batch(body: bytes) -> list[list[bytes]]:
    """The ``[type, path, data]`` commands of a :func:`pack_batch` message, without its prefix.

    Raises:
        ValueError: a truncated or malformed body.
    """
    out, i, size = [], 0, len(body)
    while i < size:
        if i + _RECORD.size > size:
            raise ValueError("truncated sea_hri_batch record header")
        a, b, c = _RECORD.unpack_from(body, i)
        i += _RECORD.size
        if i + a + b + c > size:
            raise ValueError("truncated sea_hri_batch record")
        out.append([body[i : i + a], body[i + a : i + a + b], body[i + a + b : i + a + b + c]])
        i += a + b + c
    return out


# ---------------------------------------------------------------------------------------------
# server side (runs in the child process)
# ---------------------------------------------------------------------------------------------
class _HostCheck(tornado.web.RequestHandler):
    """Mixin of the handlers: refuse requests whose Host header is not the loopback address and our port."""

    def prepare(self) -> Any:
        port = self.application.settings["sea_hri_port"]
        allowed = {f"{LOOPBACK}:{port}", f"localhost:{port}"}
        if self.request.host not in allowed:
            raise tornado.web.HTTPError(403, "sea-hri viewer: Host must be 127.0.0.1 or localhost")
        return super().prepare()


class StaticHandler(_HostCheck, zmqserver.StaticFileHandlerNoCache):
    """The viewer page and its scripts (meshcat's handler, behind the Host check)."""

    def log_exception(self, *args: Any) -> None:  # quiet: a refused request is not a server error
        pass


class SocketHandler(_HostCheck, zmqserver.WebSocketHandler):
    """The websocket of a browser tab (meshcat's handler, behind the Host check)."""

    def open(self) -> None:
        self.bridge.websocket_pool.add(self)
        self.bridge.send_scene(self)

    def on_close(self) -> None:
        self.bridge.websocket_pool.discard(self)


#: ZMQ command: the number of browser tabs connected (reply: the number as ASCII digits).
CLIENTS = "sea_hri_clients"
#: ZMQ command: ``sea_hri_hud\0`` + UTF-8 JSON of the page's legend/HUD (:data:`HUD_SCRIPT`).
HUD = "sea_hri_hud"
_HUD_PREFIX = HUD.encode("utf-8") + b"\0"

#: What the viewer page adds to meshcat's: a box in the top-left corner with the legend of the
#: colours and the live figures (time, w and the mode, force, clearance), fed by ``/hud``.
HUD_SCRIPT = """
<div id="sea-hri-hud" style="position:fixed;left:8px;top:8px;z-index:10;font:12px/1.45 sans-serif;
  background:rgba(255,255,255,0.85);border:1px solid #bbb;border-radius:4px;padding:6px 9px;
  pointer-events:none;max-width:23em">
  <div id="sea-hri-status" style="font-weight:bold">sea-hri: waiting for the run</div>
  <div id="sea-hri-figures"></div>
  <div style="margin-top:4px;color:#333">
    <span style="color:#1f78b5">&#9679;</span> w = 1 robot in charge &nbsp;
    <span style="color:#ff800d">&#9679;</span> w = 0 human in charge<br>
    <span style="color:#d62728">&#10230;</span> force of the human on the arm<br>
    <span style="color:#7f7f7f">&#9632;</span> obstacle &nbsp;
    <span style="color:#2ca02c">&#9473;</span> desired path &nbsp;
    <span style="color:#404040">&#9473;</span> travelled
  </div>
</div>
<script>
(function () {
  function show(hud) {
    document.getElementById("sea-hri-status").textContent = hud.status || "";
    const box = document.getElementById("sea-hri-figures");
    box.innerHTML = "";
    for (const line of (hud.lines || [])) {
      const div = document.createElement("div");
      div.textContent = line.text;
      if (line.color) div.style.color = line.color;
      box.appendChild(div);
    }
    window.sea_hri_hud = hud;
  }
  function connect() {
    const ws = new WebSocket("ws://" + location.host + "/hud");
    ws.onmessage = (event) => show(JSON.parse(event.data));
    ws.onclose = () => setTimeout(connect, 1000);
  }
  connect();
})();
</script>
"""


#: ZMQ command: the last message of the page's ``/input`` websocket (reply: ``SEQ\0JSON``, SEQ counts messages).
INPUT = "sea_hri_input"

#: What the page adds for ``sea-hri play``: once the scene has ``/meshcat/sea_hri/handle`` (a sphere
#: at the task point), a mouse or touch drag that starts on it moves it in the camera's view plane
#: (the plane through the handle facing the camera) and sends its world point [m] to ``/input`` as
#: ``{"active": true, "p": [x, y, z]}`` on every move and every 100 ms while held (a held handle
#: stays fresh), ``{"active": false}`` on release. Orbiting is off during a drag.
PLAY_SCRIPT = """
<script>
(function () {
  let ws = null, held = null, timer = null;
  function connect() {
    ws = new WebSocket("ws://" + location.host + "/input");
    ws.onclose = () => setTimeout(connect, 1000);
  }
  connect();
  function node(path) {
    try { return viewer.scene_tree.find(path).object; } catch (e) { return null; }
  }
  function handle() {
    if (typeof viewer === "undefined" || !viewer.scene_tree) return null;
    const h = node(["meshcat", "sea_hri", "handle"]);
    return h && h.children.length ? h : null;
  }
  function send(message) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(message)); }
  function ndc(event) {
    const r = viewer.renderer.domElement.getBoundingClientRect();
    return new MeshCat.THREE.Vector2(((event.clientX - r.left) / r.width) * 2 - 1,
                                     -((event.clientY - r.top) / r.height) * 2 + 1);
  }
  function handleScreen() {  // the handle's centre in CSS pixels of the page
    const h = handle();
    if (!h) return null;
    const p = new MeshCat.THREE.Vector3().setFromMatrixPosition(h.matrixWorld).project(viewer.camera);
    const r = viewer.renderer.domElement.getBoundingClientRect();
    return [r.left + (p.x + 1) / 2 * r.width, r.top + (1 - p.y) / 2 * r.height];
  }
  function worldPoint(event) {  // the pointer on the view plane through the grab point, in /meshcat's frame
    const ray = new MeshCat.THREE.Raycaster();
    ray.setFromCamera(ndc(event), viewer.camera);
    const hit = new MeshCat.THREE.Vector3();
    if (!ray.ray.intersectPlane(held.plane, hit)) return null;
    hit.add(held.offset);
    const toRobot = new MeshCat.THREE.Matrix4().copy(node(["meshcat"]).matrixWorld).invert();
    return hit.applyMatrix4(toRobot);
  }
  function down(event) {
    const h = handle(), s = handleScreen();
    if (!h || !s || Math.hypot(event.clientX - s[0], event.clientY - s[1]) > 40) return;
    const centre = new MeshCat.THREE.Vector3().setFromMatrixPosition(h.matrixWorld);
    const normal = new MeshCat.THREE.Vector3();
    viewer.camera.getWorldDirection(normal);
    const plane = new MeshCat.THREE.Plane().setFromNormalAndCoplanarPoint(normal, centre);
    const ray = new MeshCat.THREE.Raycaster();
    ray.setFromCamera(ndc(event), viewer.camera);
    const hit = new MeshCat.THREE.Vector3();
    ray.ray.intersectPlane(plane, hit);
    held = {plane: plane, offset: centre.clone().sub(hit), last: null};
    viewer.controls.enabled = false;
    event.preventDefault();
    event.stopPropagation();
    move(event);
    timer = setInterval(() => { if (held && held.last) send({active: true, p: held.last}); }, 100);
  }
  function move(event) {
    if (!held) return;
    const p = worldPoint(event);
    if (!p) return;
    held.last = p.toArray();
    send({active: true, p: held.last});
    event.preventDefault();
  }
  function up(event) {
    if (!held) return;
    held = null;
    clearInterval(timer);
    viewer.controls.enabled = true;
    send({active: false});
  }
  window.addEventListener("pointerdown", down, true);
  window.addEventListener("pointermove", move, true);
  window.addEventListener("pointerup", up, true);
  window.addEventListener("pointercancel", up, true);
  window.sea_hri_play = {handleScreen: handleScreen, dragging: () => held !== null};
})();
</script>
<style>canvas { touch-action: none; }</style>
"""


class IndexHandler(_HostCheck):
    """The viewer page: meshcat's ``index.html`` with the legend/HUD of :data:`HUD_SCRIPT`."""

    def get(self, *_: Any) -> None:
        with open(os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML), encoding="utf-8") as f:
            page = f.read()
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.write(page.replace("</body>", HUD_SCRIPT + PLAY_SCRIPT + "</body>", 1))

    def log_exception(self, *args: Any) -> None:
        pass


class HudSocket(_HostCheck, tornado.websocket.WebSocketHandler):
    """The websocket ``/hud`` of a tab's legend/HUD: gets the last HUD on connect, then every update.

    tornado's ``check_origin`` refuses pages of other origins; the Host check refuses other hosts.
    """

    def initialize(self, bridge: LoopbackBridge) -> None:
        self.bridge = bridge

    def open(self) -> None:
        self.bridge.hud_pool.add(self)
        if self.bridge.hud is not None:
            self.write_message(self.bridge.hud)

    def on_close(self) -> None:
        self.bridge.hud_pool.discard(self)


class InputSocket(_HostCheck, tornado.websocket.WebSocketHandler):
    """The websocket ``/input`` of ``sea-hri play`` (:data:`PLAY_SCRIPT`): keeps the last message.

    The same checks as the viewer's sockets: the Host check (:class:`_HostCheck`) and tornado's
    ``check_origin`` (a page of another origin is refused). Messages over 4 kB are dropped.
    """

    def initialize(self, bridge: LoopbackBridge) -> None:
        self.bridge = bridge

    def on_message(self, message: str | bytes) -> None:
        data = message.encode("utf-8") if isinstance(message, str) else message
        if len(data) <= 4096:
            self.bridge.input_seq += 1
            self.bridge.input = data


class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
    """meshcat's ZMQ/websocket bridge, bound to 127.0.0.1 for both ZMQ and HTTP."""

    def __init__(self, web_port: int | None) -> None:
        self.host = LOOPBACK
        self.websocket_pool: set[SocketHandler] = set()
        self.hud_pool: set[HudSocket] = set()
        self.hud: str | None = None
        self.input = b""
        self.input_seq = 0
        self.ioloop = tornado.ioloop.IOLoop.current()
        sockets = self._bind_web(web_port)
        self.fileserver_port = sockets[0].getsockname()[1]
        self.app = self.make_app()
        self.http_server = tornado.httpserver.HTTPServer(self.app)
        self.http_server.add_sockets(sockets)
        self.zmq_socket = self.context.socket(zmq.REP)
        port = self.zmq_socket.bind_to_random_port(f"tcp://{LOOPBACK}")
        self.zmq_url = f"tcp://{LOOPBACK}:{port}"
        self.zmq_stream = zmqserver.ZMQStream(self.zmq_socket)
        self.zmq_stream.on_recv(self.handle_zmq)
        self.web_url = f"http://{LOOPBACK}:{self.fileserver_port}/static/"
        self.tree = SceneTree()

    @staticmethod
    def _bind_web(web_port: int | None) -> list[socket.socket]:
        candidates = [web_port] if web_port is not None else [*range(DEFAULT_WEB_PORT, DEFAULT_WEB_PORT + 100), 0]
        last: OSError | None = None
        for port in candidates:
            try:
                return tornado.netutil.bind_sockets(port, address=LOOPBACK, family=socket.AF_INET)
            except OSError as exc:
                last = exc
        raise OSError(f"cannot bind {LOOPBACK}:{candidates[-1]}: {last}")

    def handle_zmq(self, frames: list[bytes]) -> None:
        """meshcat's commands, plus ``sea_hri_batch``: many (type, path, data) triples, one reply."""
        if frames[0].startswith(_BATCH_PREFIX):
            try:
                commands = unpack_batch(memoryview(frames[0])[len(_BATCH_PREFIX) :].tobytes())
            except ValueError as exc:
                self.zmq_socket.send(f"error: {exc}".encode())
                return
            for command in commands:
                self._apply(command)
            self.zmq_socket.send(b"ok")
        elif frames[0] == CLIENTS.encode():
            self.zmq_socket.send(str(len(self.websocket_pool)).encode())
        elif frames[0].startswith(_HUD_PREFIX):
            self.hud = frames[0][len(_HUD_PREFIX) :].decode("utf-8", "replace")
            for tab in list(self.hud_pool):
                try:
                    tab.write_message(self.hud)
                except tornado.websocket.WebSocketClosedError:
                    self.hud_pool.discard(tab)
            self.zmq_socket.send(b"ok")
        elif frames[0] == INPUT.encode():
            self.zmq_socket.send(str(self.input_seq).encode() + b"\0" + self.input)
        elif frames[0] == b"get_scene":
            self.zmq_socket.send(self.static_html().encode("utf-8"))
        elif frames[0].decode("utf-8") in zmqserver.MESHCAT_COMMANDS:
            if len(frames) != 3:
                self.zmq_socket.send(b"error: expected 3 frames")
                return
            self._apply(frames)
            self.zmq_socket.send(b"ok")
        else:
            super().handle_zmq(frames)

    def scene_messages(self) -> list[bytes]:
        """The commands that rebuild the scene, in tree order (``/meshcat`` after the other
        top-level nodes), every animation last.

        Stock meshcat sends the root's animation first (it is set on the root), so a browser
        applies the static properties (e.g. an obstacle's ``visible = false`` before it
        appears) after the animation has started; the animation's mixer writes a property only
        when its value changes, and the static value then wins until the next change.
        """
        messages, animations = [], []
        # the small top-level nodes (camera, grid, axes, lights) first: a tab parsing large
        # meshes (seconds for a Panda) shows the right camera from the start
        nodes = [child for name, child in self.tree.items() if name != "meshcat"]
        if "meshcat" in self.tree:
            nodes.append(self.tree["meshcat"])
        root = self.tree
        for node in [root] + [n for top in nodes for n in walk(top)]:
            if node.object is not None:
                messages.append(node.object)
            messages.extend(node.properties)
            if node.transform is not None:
                messages.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return messages + animations

    def send_scene(self, websocket: Any) -> None:
        """Send the scene to a newly connected browser tab (:meth:`scene_messages`)."""
        try:
            for message in self.scene_messages():
                websocket.write_message(message, binary=True)
        except tornado.websocket.WebSocketClosedError:  # the tab went away meanwhile
            self.websocket_pool.discard(websocket)

    def forward_to_websockets(self, frames: list[bytes]) -> None:
        """Send a command to every tab; a tab that has closed is dropped (stock meshcat raises,
        and the command then got no reply: the client saw the server "not answer")."""
        for websocket in list(self.websocket_pool):
            try:
                websocket.write_message(frames[2], binary=True)
            except tornado.websocket.WebSocketClosedError:
                self.websocket_pool.discard(websocket)

    def static_html(self) -> str:
        """The self-contained page of the scene: meshcat's page, with the commands applied one
        after the other (stock meshcat starts them all at once as ``fetch`` promises, which
        resolve in any order) and every animation last (:meth:`scene_messages`)."""
        with open(os.path.join(zmqserver.VIEWER_ROOT, "main.min.js"), encoding="utf-8") as f:
            script = f.read()
        chain = "".join(
            f'.then(() => fetch("data:application/octet-binary;base64,{base64.b64encode(m).decode()}"))'
            ".then(r => r.arrayBuffer()).then(b => viewer.handle_command_bytearray(new Uint8Array(b)))\n"
            for m in self.scene_messages()
        )
        return (
            "<!DOCTYPE html>\n<html>\n<head><meta charset=utf-8><title>MeshCat</title></head>\n<body>\n"
            '<div id="meshcat-pane"></div>\n<script>\n' + script + "\n</script>\n<script>\n"
            'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            "Promise.resolve()\n" + chain + ";\n</script>\n"
            "<style>body { margin: 0; } #meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }</style>\n"
            '<script id="embedded-json"></script>\n</body>\n</html>\n'
        )

    def _apply(self, frames: list[bytes]) -> None:
        """Forward one command to the browsers and record it in the scene tree (stock logic)."""
        cmd = frames[0].decode("utf-8")
        if cmd not in zmqserver.MESHCAT_COMMANDS:
            return
        path = [p for p in frames[1].decode("utf-8").split("/") if p]
        data = frames[2]
        node = zmqserver.find_node(self.tree, path)
        cache_hit = cmd == "set_object" and node.object and node.object == data
        if not cache_hit:
            self.forward_to_websockets(frames)
        if cmd == "set_transform":
            node.transform = data
        elif cmd == "set_object":
            node.object = data
            node.properties = []
        elif cmd == "set_property":  # keep the last value of each property (stock: all of them)
            key = umsgpack.unpackb(data).get("property")
            node.properties = [d for d in node.properties if umsgpack.unpackb(d).get("property") != key]
            node.properties.append(data)
        elif cmd == "set_animation":
            node.animation = data
        elif cmd == "delete":
            if path:
                parent = zmqserver.find_node(self.tree, path[:-1])
                if path[-1] in parent:
                    del parent[path[-1]]
            else:
                self.tree = SceneTree()

    def make_app(self) -> tornado.web.Application:
        return tornado.web.Application(
            [
                (r"/static/(index\.html)?", IndexHandler),
                (r"/hud", HudSocket, {"bridge": self}),
                (r"/input", InputSocket, {"bridge": self}),
                (
                    r"/static/(.*)",
                    StaticHandler,
                    {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                ),
                (r"/", SocketHandler, {"bridge": self}),
            ],
            sea_hri_port=self.fileserver_port,
        )


def serve(web_port: int | None = None, parent_pid: int | None = None) -> None:
    """Run the loopback bridge in this process until killed (or until ``parent_pid`` exits).

    Prints ``zmq_url=...`` and ``web_url=...`` (one line each) on stdout once listening.
    """
    bridge = LoopbackBridge(web_port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    if parent_pid is not None:

        def check_parent() -> None:
            if os.getppid() != parent_pid:
                bridge.ioloop.stop()

        tornado.ioloop.PeriodicCallback(check_parent, 500).start()
    bridge.run()


def main(argv: list[str] | None = None) -> None:
    """Command line entry: ``python -m sea_hri.viz.server [--port N] [--parent-pid PID]``."""
    parser = argparse.ArgumentParser(description="meshcat server on 127.0.0.1 only")
    parser.add_argument(
        "--port",
        type=int,
        default=None,
        help=f"web port (default: first free of {DEFAULT_WEB_PORT}..{DEFAULT_WEB_PORT + 99})",
    )
    parser.add_argument("--parent-pid", type=int, default=None, help="exit when this parent process exits")
    args = parser.parse_args(argv)
    try:
        serve(args.port, args.parent_pid)
    except KeyboardInterrupt:  # pragma: no cover - interactive use
        pass


# ---------------------------------------------------------------------------------------------
# client side: start the child, talk to it
# ---------------------------------------------------------------------------------------------
@dataclass
class LoopbackServer:
    """A running loopback meshcat server (child process).

    Attributes:
        process: The child process.
        zmq_url: ``tcp://127.0.0.1:PORT`` of its ZMQ command socket.
        web_url: ``http://127.0.0.1:PORT/static/`` of the viewer page.
    """

    process: subprocess.Popen
    zmq_url: str
    web_url: str

    @property
    def web_port(self) -> int:
        """TCP port of the web page and websocket."""
        return int(self.web_url.rsplit(":", 1)[1].split("/")[0])

    @classmethod
    def start(cls, port: int | None = None, timeout_s: float = 20.0) -> LoopbackServer:
        """Start the server; ``port`` None tries 7000..7099 then any free port, 0 takes any free port.

        Raises:
            ViewerError: the child exited or did not report its URLs within ``timeout_s`` [s].
        """
        if port is not None and not (0 <= int(port) <= 65535):
            raise ViewerError(f"viewer port {port!r} is not in 0..65535")
        args = [sys.executable, "-u", "-m", "sea_hri.viz.server", "--parent-pid", str(os.getpid())]
        if port is not None:
            args += ["--port", str(int(port))]
        errors = tempfile.TemporaryFile()
        env = dict(os.environ)  # the child imports this package even from an uninstalled checkout
        package_parent = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env["PYTHONPATH"] = os.pathsep.join(p for p in (package_parent, env.get("PYTHONPATH")) if p)
        # own session: a Ctrl-C in the terminal reaches the simulation, which then closes the
        # viewer, instead of killing the server under a client that would wait for replies
        proc = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=errors, stdin=subprocess.DEVNULL, start_new_session=True, env=env
        )
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout_s
        assert proc.stdout is not None
        fd, buffer = proc.stdout.fileno(), b""
        while len(urls) < 2:
            ready, _, _ = select.select([fd], [], [], max(deadline - time.monotonic(), 0.0))
            chunk = os.read(fd, 4096) if ready else b""
            buffer += chunk
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                text = line.decode("utf-8", "replace").strip()
                if text.startswith(("zmq_url=", "web_url=")):
                    key, value = text.split("=", 1)
                    urls[key] = value
            if len(urls) < 2 and (not chunk or time.monotonic() > deadline):
                if proc.poll() is None:
                    proc.kill()
                proc.wait()
                errors.seek(0)
                detail = errors.read().decode("utf-8", "replace").strip()[-2000:]
                raise ViewerError(
                    f"the loopback meshcat server did not start (exit code {proc.returncode}, "
                    f"waited up to {timeout_s} s): {detail or 'no output'}"
                )
        proc.stdout.close()
        errors.close()
        return cls(process=proc, zmq_url=urls["zmq_url"], web_url=urls["web_url"])

    def alive(self) -> bool:
        """Whether the child process is still running."""
        return self.process.poll() is None

    def stop(self, timeout_s: float = 5.0) -> None:
        """Terminate the child process (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:  # pragma: no cover - tornado exits on SIGTERM
                self.process.kill()
                self.process.wait()


_TRANSFORM_FLOATS = struct.Struct(">" + "Bd" * 16)


def pack_set_transform(path: str, matrix: np.ndarray) -> bytes:
    """msgpack bytes of meshcat's ``set_transform`` command (what ``umsgpack.packb`` gives for
    ``SetTransform(matrix, path).lower()``, ~20× faster): a map ``{type, path, matrix}`` with the
    4×4 matrix in column-major order as 16 float64."""
    p = path.encode("utf-8")
    if len(p) < 32:
        head = bytes([0xA0 | len(p)])
    elif len(p) < 256:
        head = bytes([0xD9, len(p)])
    else:
        head = b"\xda" + struct.pack(">H", len(p))
    m = np.asarray(matrix, dtype=float).T.reshape(-1)
    values = [0xCB] * 32
    values[1::2] = m.tolist()
    return b"".join(
        (b"\x83\xa4type\xadset_transform\xa4path", head, p, b"\xa6matrix\xdc\x00\x10", _TRANSFORM_FLOATS.pack(*values))
    )


class LoopbackWindow:
    """The client side of a :class:`LoopbackServer`: what ``meshcat.Visualizer`` calls ``window``
    (``meshcat.Visualizer(window=LoopbackWindow(server))``).

    Unlike meshcat's ``ViewerWindow`` it never waits forever (a reply that does not come in
    ``timeout_s`` raises :class:`ViewerError`), and it can batch: inside :meth:`batch`, commands
    are queued and sent as one message; with ``wait=False`` the acknowledgement is collected
    before the next message instead of now, so the server works while the caller goes on.
    """

    def __init__(self, server: LoopbackServer, timeout_s: float = 10.0) -> None:
        self.server = server
        self.zmq_url = server.zmq_url
        self.web_url = server.web_url
        self._timeout_ms = int(1000 * timeout_s)
        self._context: zmq.Context[zmq.Socket[bytes]] = zmq.Context.instance()
        self._batch: list[tuple[bytes, bytes, bytes]] | None = None
        self._pending = False
        self._socket: zmq.Socket[bytes] | None = None
        self._connect()

    def _connect(self) -> None:
        socket = self._context.socket(zmq.REQ)
        socket.setsockopt(zmq.RCVTIMEO, self._timeout_ms)
        socket.setsockopt(zmq.SNDTIMEO, self._timeout_ms)
        socket.setsockopt(zmq.LINGER, 0)
        socket.connect(self.zmq_url)
        self._socket = socket
        self._pending = False

    def _open_socket(self) -> zmq.Socket[bytes]:
        """The connected socket; :class:`ViewerError` once :meth:`close` was called."""
        if self._socket is None:
            raise ViewerError(f"the viewer window of {self.web_url} is closed")
        return self._socket

    def _request(self, frames: list[bytes], wait: bool = True) -> bytes | None:
        """Send one message (after collecting a pending reply); return the reply, or None if not waited."""
        socket = self._open_socket()
        try:
            self._collect()
            socket.send_multipart(frames)
            if not wait:
                self._pending = True
                return None
            return socket.recv()
        except zmq.error.Again as exc:
            state = "running" if self.server.alive() else f"dead (exit code {self.server.process.returncode})"
            socket.close(linger=0)
            self._connect()
            raise ViewerError(f"the meshcat server at {self.web_url} did not answer (server {state})") from exc

    def _collect(self) -> None:
        if self._pending:
            self._pending = False
            reply = self._open_socket().recv()
            if reply != b"ok":
                raise ViewerError(f"the meshcat server refused a command: {reply[:200]!r}")

    def flush(self) -> None:
        """Wait for the acknowledgement of the last message, if it is pending."""
        try:
            self._collect()
        except zmq.error.Again as exc:
            self._open_socket().close(linger=0)
            self._connect()
            raise ViewerError(f"the meshcat server at {self.web_url} did not answer") from exc

    @staticmethod
    def _frames(command: Any) -> tuple[bytes, bytes, bytes]:
        if isinstance(command, SetTransform):
            path = command.path.lower()
            return b"set_transform", path.encode("utf-8"), pack_set_transform(path, command.matrix)
        data = command.lower()
        return data["type"].encode("utf-8"), data["path"].encode("utf-8"), umsgpack.packb(data)

    def send(self, command: Any) -> None:
        """Send one meshcat command (queued inside :meth:`batch`) and check the acknowledgement."""
        self.send_raw(*self._frames(command))

    def send_raw(self, kind: bytes, path: bytes, data: bytes) -> None:
        """Send one packed command ``(type, path, msgpack data)`` (queued inside :meth:`batch`)."""
        if self._batch is not None:
            self._batch.append((kind, path, data))
            return
        reply = self._request([kind, path, data])
        if reply != b"ok":
            raise ViewerError(f"the meshcat server refused {kind.decode()} {path.decode()}: {reply!r}")

    @contextlib.contextmanager
    def batch(self, wait: bool = True) -> Iterator[None]:
        """Queue the commands sent inside the block and send them as one message (one round trip).

        With ``wait=False`` the acknowledgement is checked at the next message (or :meth:`flush`).
        """
        if self._batch is not None:  # nested: the outer block sends
            yield
            return
        self._batch = []
        try:
            yield
        finally:
            commands, self._batch = self._batch, None
            if commands:
                reply = self._request([pack_batch(commands)], wait=wait)
                if reply is not None and reply != b"ok":  # a reply only when waited for
                    raise ViewerError(f"the meshcat server refused a batch: {reply[:200]!r}")

    def clients(self) -> int:
        """The number of browser tabs connected to the viewer now."""
        reply = self._request([CLIENTS.encode()])
        assert reply is not None  # waited for: always a reply
        return int(reply)

    def hud(self, data: bytes) -> None:
        """Send the page's legend/HUD (UTF-8 JSON, :data:`HUD_SCRIPT`); acknowledged at the next message."""
        self._request([_HUD_PREFIX + data], wait=False)

    def handle_input(self) -> tuple[int, bytes]:
        """``(count, last message)`` of the page's ``/input`` websocket (count 0: none yet)."""
        reply = self._request([INPUT.encode()])
        assert reply is not None  # waited for: always a reply
        seq, _, message = reply.partition(b"\0")
        return int(seq), message

    def get_scene(self) -> str:
        """The self-contained HTML of the current scene (and animation)."""
        reply = self._request([b"get_scene"])
        assert reply is not None  # waited for: always a reply
        return reply.decode("utf-8")

    def request_web_url(self) -> str:
        return self.web_url

    def open(self) -> None:
        webbrowser.open(self.web_url, new=2)

    def close(self) -> None:
        """Collect a pending acknowledgement (so the last frame is not dropped) and close."""
        if self._socket is not None:
            try:
                self.flush()
            except ViewerError:
                pass
            self._socket.close(linger=0)
            self._socket = None


if __name__ == "__main__":
    main()
