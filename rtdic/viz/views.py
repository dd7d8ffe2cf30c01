"""The HTML replay's layouts and camera presets: where each robot goes and where the camera looks.

With several controllers the page offers three layouts (:data:`LAYOUTS`): the robots overlaid
at the same base, side by side (each controller's robot, walls and paths moved along one world
axis, :func:`page_views`) and *ghost* (overlaid, one robot solid, the others translucent). For
each it offers camera presets (:data:`PRESETS`), computed here and applied by the page's script:

* ``tool``: the tool paths and the contact, seen from the side of the contact normal (the
  outward normal of the wall or table the tool touches; for a plane task, the plane's normal),
  from beyond the tool (not from behind the arm) and a little to the side;
* ``robot``: the same direction, far enough to see the robots, the walls and the paths;
* ``top``: from above (world ``z``);
* ``side``: along the contact surface (the contact seen edge-on), everything in view.

Side by side, the robots go along the ``tool`` view's screen-right direction (horizontal,
perpendicular to the view), left to right in the legend's order, spaced so that their boxes
(joint and visual origins over the motion, the walls, the paths) do not overlap along it: the
``tool``, ``robot``, ``top`` and ``side`` views all have it as their screen-right direction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rtdic.viz.camera import _camera_axes, fit_camera
from rtdic.viz.scene import primary

if TYPE_CHECKING:
    from rtdic.viz.motion import Replay

#: The page's layouts; the first two have their own camera presets (ghost uses overlay's).
LAYOUTS = ("overlay", "side", "ghost")
#: The page's camera presets, in the order of its buttons; the first is the default.
PRESETS = ("tool", "robot", "top", "side")
#: Elevation of the ``tool`` view above the contact surface [deg].
ELEVATION_DEG = 35.0
#: Azimuth of the ``tool`` view from straight in front of the tool, overlaid and side by side
#: (where the robots go along the view's screen-right direction: a wall seen straight on is
#: narrower, the robots closer) [deg].
AZIMUTH_DEG = {"overlay": 30.0, "side": 10.0}
#: Margin around the tool paths that the ``tool`` view keeps in sight (the tool itself) [m].
TOOL_MARGIN_M = 0.08
#: Margin around the joint and visual origins (the links' own size) [m].
BODY_MARGIN_M = 0.08
#: Gap between two robots side by side, as a fraction of a robot's width.
LANE_GAP = 0.1
#: Least distance of the ``tool`` view from its target [m].
TOOL_MIN_DISTANCE_M = 0.5


@dataclass(frozen=True)
class View:
    """A camera preset.

    Attributes:
        position: camera position (world) [m], shape ``(3,)``.
        target: the point it looks at (world) [m], shape ``(3,)``.
    """

    position: np.ndarray
    target: np.ndarray


@dataclass(frozen=True)
class PageViews:
    """Where the page puts the robots and the camera.

    Attributes:
        lane_axis: the world axis along which the robots go side by side (unit), ``(3,)``.
        spacing: the distance between two neighbouring robots side by side [m].
        offsets: each controller's offset side by side (world) [m], by controller name.
        primary: the controller whose environment copy is shown when the robots are overlaid.
        views: camera presets by layout (``overlay``, ``side``) and preset name.
    """

    lane_axis: np.ndarray
    spacing: float
    offsets: dict[str, np.ndarray]
    primary: str
    views: dict[str, dict[str, View]]

    def as_json(self) -> dict[str, Any]:
        """The layout as plain lists and numbers, for the page's script."""
        return {"offsets": {k: v.tolist() for k, v in self.offsets.items()},
                "primary": self.primary,
                "views": {layout: {name: {"position": v.position.tolist(),
                                          "target": v.target.tolist()}
                                   for name, v in presets.items()}
                          for layout, presets in self.views.items()}}


def _corners(points: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """The 8 corners of the axis-aligned box around ``points``, grown by ``margin`` [m]."""
    lo, hi = points.min(axis=0) - margin, points.max(axis=0) + margin
    return np.array([[(lo, hi)[(k >> i) & 1][i] for i in range(3)] for k in range(8)])


def _tool_points(r: Replay) -> np.ndarray:
    return _corners(np.vstack([r.ee_path, r.reference_path]), TOOL_MARGIN_M)


def _walls(r: Replay) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each wall's corners (at its first, middle and last frame) and outward face normal."""
    out = []
    for path, size in r.walls.items():
        frames = r.poses[path][[0, len(r.poses[path]) // 2, -1]]
        box = _corners(np.vstack([-0.5 * size, 0.5 * size]))
        thin = int(np.argmin(size))
        out.append((np.vstack([box @ T[:3, :3].T + T[:3, 3] for T in frames]),
                    frames[0][:3, thin]))
    return out


def _scene_points(r: Replay) -> np.ndarray:
    """Corners of everything of one replay: the robot, its walls and its paths."""
    return np.vstack([_tool_points(r), _corners(r.body_box, BODY_MARGIN_M),
                      *[box for box, _ in _walls(r)]])


def _contact_normal(r: Replay, tool: np.ndarray) -> np.ndarray:
    """The outward normal of the wall nearest to the tool point ``tool`` (default: up)."""
    best, normal = np.inf, np.array([0.0, 0.0, 1.0])
    for box, n in _walls(r):
        gap = (tool - box.mean(axis=0)) @ n
        if abs(gap) < best:
            best, normal = abs(gap), n if gap >= 0 else -n
    return normal


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perpendicular(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``v`` without its component along the unit ``n``, unit (any such vector if none)."""
    p = v - (v @ n) * n
    if np.linalg.norm(p) < 1e-6:
        p = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
    return _unit(p)


def _directions(r: Replay, azimuth_deg: float,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ``tool``, ``top`` and ``side`` view directions (target to camera) and the lane axis.

    ``azimuth_deg``: the ``tool`` view's, from straight in front of the tool [deg].
    """
    axes = list(r.robot.task.axes)
    tool = 0.5 * (r.ee_path.min(axis=0) + r.ee_path.max(axis=0))
    if len(axes) == 2:  # a plane task: seen from the plane's normal, its second axis up
        (free,) = (a for a in range(3) if a not in axes)
        n = np.eye(3)[free]
        view = _unit(n - 0.25 * np.eye(3)[axes[1]])
    else:  # beyond the tool (seen from the base), a little to the side, above the surface
        n = _contact_normal(r, tool)
        front = _perpendicular(tool, n)  # the robot's base is the world origin
        el, az = np.radians(ELEVATION_DEG), np.radians(azimuth_deg)
        h = np.cos(az) * front + np.sin(az) * np.cross(n, front)
        view = _unit(np.cos(el) * h + np.sin(el) * n)
    lane = _camera_axes(view)[0]  # horizontal: the view's screen right
    up = np.array([0.0, 0.0, 1.0])
    top = _unit(up - 0.2 * np.cross(up, lane))
    edge = _perpendicular(np.cross(lane, n), lane)
    edge = edge if edge @ view >= 0 else -edge
    side = _unit(_perpendicular(edge, up) + 0.1 * up)
    return view, top, side, lane


def _presets(replays: Sequence[Replay], offsets: dict[str, np.ndarray],
             directions: tuple[np.ndarray, ...]) -> dict[str, View]:
    """The camera presets that see every replay moved by its offset."""
    view, top, side, _ = directions
    tool = np.vstack([_tool_points(r) + offsets[r.controller] for r in replays])
    scene = np.vstack([_scene_points(r) + offsets[r.controller] for r in replays])
    aim_tool, aim_all = _corners(tool).mean(axis=0), _corners(scene).mean(axis=0)
    out = {"tool": (tool, aim_tool, view, TOOL_MIN_DISTANCE_M),
           "robot": (scene, aim_all, view, 0.5), "top": (scene, aim_all, top, 0.5),
           "side": (scene, aim_all, side, 0.5)}
    return {name: View(fit_camera(*out[name]), out[name][1]) for name in PRESETS}


def page_views(replays: Sequence[Replay]) -> PageViews:
    """The side-by-side offsets and the camera presets of the page replaying ``replays``.

    Args:
        replays: the controllers replayed (of one run), in the legend's order.

    Returns:
        The layout; the first controller stays at its place side by side.
    """
    side = _directions(replays[0], AZIMUTH_DEG["side"])
    lane = side[3]
    scene = np.vstack([_scene_points(r) for r in replays])
    spacing = (1.0 + LANE_GAP) * float(np.ptp(scene @ lane))
    offsets = {r.controller: i * spacing * lane for i, r in enumerate(replays)}
    still = {r.controller: np.zeros(3) for r in replays}
    overlay = _directions(replays[0], AZIMUTH_DEG["overlay"])
    return PageViews(lane_axis=lane, spacing=spacing, offsets=offsets,
                     primary=primary(replays).controller,
                     views={"overlay": _presets(replays, still, overlay),
                            "side": _presets(replays, offsets, side)})
