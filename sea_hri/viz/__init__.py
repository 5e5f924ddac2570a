"""The meshcat viewer on 127.0.0.1: the arm, paths, obstacles, force and mode (:mod:`.viewer`),
a live view during a run (:mod:`.live`), replay and offline HTML (:mod:`.replay`), and the
loopback-only server (:mod:`.server`)."""

from .live import LiveView
from .log import LOG_KEYS, load_log
from .replay import export_html, open_viewer, replay
from .server import ViewerError
from .viewer import BLUE, OBSTACLE_KINDS, ORANGE, ROBOT_NODE, Viewer, ViewerConfig, mode_color

__all__ = [
    "BLUE",
    "LOG_KEYS",
    "LiveView",
    "OBSTACLE_KINDS",
    "ORANGE",
    "ROBOT_NODE",
    "Viewer",
    "ViewerConfig",
    "ViewerError",
    "export_html",
    "load_log",
    "mode_color",
    "open_viewer",
    "replay",
]
