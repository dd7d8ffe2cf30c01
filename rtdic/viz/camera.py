"""meshcat's default camera: where to put it so that a run is in view, and what it sees.

meshcat 0.3's orbit camera always looks at the world origin (the robot's base) with the world
``z`` axis up; only its position is chosen here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0


def screen_coordinates(
    points: np.ndarray, camera_position: np.ndarray, width: int = 800, height: int = 600
) -> np.ndarray:
    """Pixel coordinates ``(u, v)`` of world points in meshcat's default camera view.

    The camera sits at ``camera_position``, looks at the world origin with the world ``z``
    axis up, and has a vertical field of view of :data:`CAMERA_FOV_DEG`.

    Args:
        points: world points [m], shape ``(N, 3)``.
        camera_position: camera position [m].
        width: image width [px].
        height: image height [px].

    Returns:
        ``(N, 2)`` pixel coordinates (``u`` right, ``v`` down, from the top-left corner).
    """
    right, up, forward = _camera_axes(camera_position)
    d = np.atleast_2d(points) - camera_position
    depth = d @ forward
    f = 1.0 / np.tan(np.radians(0.5 * CAMERA_FOV_DEG))
    ndc_x = f * (d @ right) / (depth * width / height)
    ndc_y = f * (d @ up) / depth
    return np.column_stack([(1.0 + ndc_x) * 0.5 * width, (1.0 - ndc_y) * 0.5 * height])


def _camera_axes(camera_position: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    forward = -camera_position / np.linalg.norm(camera_position)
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
    view /= np.linalg.norm(view)
    right, up, _ = _camera_axes(view)
    tan_h = 0.8 * np.tan(np.radians(0.5 * CAMERA_FOV_DEG))
    # depth along the view of each point must exceed its lateral offsets over tan(half fov)
    need = points @ view + np.maximum(np.abs(points @ right) / (tan_h * 4 / 3),
                                      np.abs(points @ up) / tan_h)
    return max(float(need.max()), 0.5) * view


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
