"""Replay of a run folder in meshcat: live on a meshcat server, or as one offline HTML file.

The robot is rebuilt from the run's ``summary.json`` (its URDF or example-robot-data name, the
locked joints) with its own visual geometry (meshes or URDF primitives), reduced like the
model. The scene holds one robot per controller (overlaid, tinted with the controller's colour
of :mod:`rtdic.experiments.plots.style`, as in the figures) with its end-effector path ``x``, the
reference path ``x_d`` (task coordinates embedded in the world: the axes a task does not control
take the end effector's actual world coordinate) and the wall, which moves with the logged
``x_e``.

* :func:`write_html_replay` builds a meshcat animation (:data:`FPS` frames per second of log
  time) and writes meshcat's ``static_html``: one file, every asset embedded, that plays in a
  browser with no server, with a legend (a check box per controller shows or hides its robot),
  a clock, and buttons for the layout and the camera preset (also read from the URL, e.g.
  ``replay.html#layout=ghost&solid=tdic&view=top``).
* :func:`serve_replay` starts (or connects to) a meshcat server, prints its URL and plays the
  motion in real time, over and over until Ctrl-C by default.

Every meshcat server this package starts is stopped before the function returns.

Modules:

* :mod:`rtdic.viz.motion`: :class:`Replay` and :func:`load_replay`, a run sampled for drawing.
* :mod:`rtdic.viz.scene`: the meshcat scene (robot visuals, meshes, paths, wall, animation).
* :mod:`rtdic.viz.camera`: where the camera goes and what it sees.
* :mod:`rtdic.viz.views`: the HTML page's layouts (overlaid, side by side, ghost) and camera
  presets (tool, whole robot, top, side).
* :mod:`rtdic.viz.server`: meshcat servers and the live replay.
* :mod:`rtdic.viz.html`: the offline HTML replay.

The constants re-exported here are copies: to change one (e.g. ``ZMQ_TIMEOUT_S``), set it on
the module that defines it (``rtdic.viz.server.ZMQ_TIMEOUT_S``).
"""

from rtdic.viz.camera import CAMERA_FOV_DEG, screen_coordinates, set_camera
from rtdic.viz.html import overlay, with_overlay, write_html_replay
from rtdic.viz.motion import (
    PLANAR_WALL_HEIGHT_M,
    WALL_THICKNESS_M,
    Replay,
    load_replay,
    load_replays,
    robot_from_summary,
)
from rtdic.viz.scene import (
    FPS,
    MAX_PATH_POINTS,
    ROOT,
    animation,
    draw_scene,
    replay_styles,
    robot_path,
    show_frame,
    visual_model,
    visuals_path,
)
from rtdic.viz.server import ZMQ_TIMEOUT_S, close_visualizer, serve_replay
from rtdic.viz.views import LAYOUTS, PRESETS, PageViews, View, page_views

__all__ = [
    "CAMERA_FOV_DEG",
    "FPS",
    "LAYOUTS",
    "MAX_PATH_POINTS",
    "PLANAR_WALL_HEIGHT_M",
    "PRESETS",
    "ROOT",
    "WALL_THICKNESS_M",
    "ZMQ_TIMEOUT_S",
    "PageViews",
    "Replay",
    "View",
    "animation",
    "close_visualizer",
    "draw_scene",
    "load_replay",
    "load_replays",
    "overlay",
    "page_views",
    "replay_styles",
    "robot_path",
    "robot_from_summary",
    "screen_coordinates",
    "serve_replay",
    "set_camera",
    "show_frame",
    "visual_model",
    "visuals_path",
    "with_overlay",
    "write_html_replay",
]
