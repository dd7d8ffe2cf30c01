"""meshcat's default camera: where to put it so that a run is in view, and what it sees.

meshcat 0.3's orbit camera keeps the world ``z`` axis up and, as far as Python can set it, looks
at the world origin (the robot's base): :func:`set_camera` chooses its position. The HTML page's
script also moves what it looks at (the orbit target, :mod:`rtdic.viz.views`);
:func:`fit_camera` and :func:`screen_coordinates` take that target.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0


#: Fraction of each half-width of the view that :func:`fit_camera` fills.
FILL = 0.8


def screen_coordinates(
    points: np.ndarray, camera_position: np.ndarray, width: int = 800, height: int = 600,
    target: np.ndarray | None = None,
) -> np.ndarray:
    """Pixel coordinates ``(u, v)`` of world points in meshcat's default camera view.

    The camera sits at ``camera_position``, looks at ``target`` with the world ``z`` axis up,
    and has a vertical field of view of :data:`CAMERA_FOV_DEG`.

    Args:
        points: world points [m], shape ``(N, 3)``.
        camera_position: camera position [m].
        width: image width [px].
        height: image height [px].
        target: the point looked at [m] (default: the world origin).

    Returns:
        ``(N, 2)`` pixel coordinates (``u`` right, ``v`` down, from the top-left corner).
    """
    eye = np.asarray(camera_position, float)
    aim = np.zeros(3) if target is None else np.asarray(target, float)
    right, up, forward = _camera_axes(eye - aim)
    d = np.atleast_2d(points) - eye
    depth = d @ forward
    f = 1.0 / np.tan(np.radians(0.5 * CAMERA_FOV_DEG))
    ndc_x = f * (d @ right) / (depth * width / height)
    ndc_y = f * (d @ up) / depth
    return np.column_stack([(1.0 + ndc_x) * 0.5 * width, (1.0 - ndc_y) * 0.5 * height])


def _camera_axes(view: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right, up and forward unit vectors of a camera placed along ``view`` from its target."""
    forward = -view / np.linalg.norm(view)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward), forward


def _camera(points: np.ndarray, axes: list[int]) -> np.ndarray:
    """A camera position [m] whose 4:3 view holds ``points`` within 80 % of each half-width.

    meshcat 0.3's orbit camera always looks at the world origin (the robot's base). A plane
    task is seen from its normal, tilted a little so that its second axis points up the screen.
    """
    missing = [a for a in range(3) if a not in axes]
    if len(missing) == 1 and len(axes) == 2:
        view = np.zeros(3)
        view[missing[0]] = 1.0
        view[axes[1]] = -0.25
    else:
        view = np.array([1.0, -0.9, 0.7])
    return fit_camera(points, np.zeros(3), view, 0.5)


def fit_camera(points: np.ndarray, target: np.ndarray, view: np.ndarray,
               min_distance: float = 0.0) -> np.ndarray:
    """A camera position [m] that looks at ``target`` from direction ``view`` and sees ``points``.

    Each point is within :data:`FILL` of each half-width of a 4:3 view.

    Args:
        points: world points to see [m], shape ``(N, 3)``.
        target: the point looked at [m], shape ``(3,)``.
        view: the direction from the target to the camera (any length), shape ``(3,)``.
        min_distance: the least distance from the target [m].

    Returns:
        The camera position [m], shape ``(3,)``.
    """
    view = np.asarray(view, float) / np.linalg.norm(view)
    right, up, _ = _camera_axes(view)
    tan_h = FILL * np.tan(np.radians(0.5 * CAMERA_FOV_DEG))
    d = np.atleast_2d(points) - target
    # depth along the view of each point must exceed its lateral offsets over tan(half fov)
    need = d @ view + np.maximum(np.abs(d @ right) / (tan_h * 4 / 3), np.abs(d @ up) / tan_h)
    return target + max(float(need.max()), min_distance) * view


def set_camera(vis: Any, position: np.ndarray) -> None:
    """Place meshcat's default camera at ``position`` [m] (world); it looks at the origin.

    Args:
        vis: a ``meshcat.Visualizer``.
        position: the camera position in the world [m], shape ``(3,)``.
    """
    vis["/Cameras/default"].set_transform(np.eye(4))
    dx, dy, dz = np.asarray(position, float)
    # the camera node is rotated +90° about x (three.js is y-up): world (x, y, z) = (x, -z, y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])
