"""What the target impedance predicts in contact: the wall force and the wall's penetration.

The prediction is the ideal target-impedance response ``x_ideal`` that every run logs (eq. 10
integrated with the same wall, :mod:`rtdic.sim.ideal`): the force a perfect impedance controller
would feel is the wall's force law (:func:`rtdic.sim.contact.wall_force`) evaluated on it. At
rest against a fixed wall this is the series spring ``F = K_m K_e / (K_m + K_e) · p`` of the
impedance ``K_m`` and the wall ``K_e`` for a reference ``p`` inside the wall; the ideal response
also holds the transient and a moving wall.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtdic.sim.contact import PLANE_WALL, SPRING_WALL, ContactParams, wall_force


class WallNormal(NamedTuple):
    """One direction in which a wall is penetrated.

    Attributes:
        label: axis name for the figure (``"x"``, or ``"n"`` for a plane's normal).
        into: unit vector on the position axes pointing into the wall: the penetration depth
            is ``into · (x − x_e)`` [m], positive inside.
    """

    label: str
    into: np.ndarray


def wall_normals(contact: ContactParams | None, names: list[str]) -> list[WallNormal]:
    """The directions of penetration of the wall (none without one).

    A spring wall has one per position axis with a non-zero stiffness (the wall fills
    ``direction · (x − x_e) > 0``); a plane wall one, against its outward normal.
    """
    if contact is None:
        return []
    p = int(contact.axes.shape[0])
    if contact.kind == SPRING_WALL:
        out = []
        for k in range(p):
            if contact.stiffness[k] > 0.0:
                into = np.zeros(p)
                into[k] = 1.0 if contact.direction[k] >= 0.0 else -1.0
                out.append(WallNormal(names[k], into))
        return out
    if contact.kind == PLANE_WALL and contact.plane_stiffness > 0.0:
        n = np.asarray(contact.normal[:p], float)
        if np.linalg.norm(n) > 0.0:
            return [WallNormal("n", -n / np.linalg.norm(n))]
    return []


def predicted_force(contact: ContactParams, t: np.ndarray, x_ideal: np.ndarray,
                    x_e: np.ndarray) -> np.ndarray:
    """The wall force on the ideal impedance response [N], ``(N, p)`` on the position axes.

    Args:
        contact: the run's contact model.
        t: sample times [s], ``(N,)``.
        x_ideal: the ideal response's task coordinates [m | rad], ``(N, m)`` (positions first).
        x_e: the wall location on the position axes [m], ``(N, p)``.

    Returns:
        :func:`~rtdic.sim.contact.wall_force` at every sample, the velocities of ``x_ideal``
        and ``x_e`` (for a damped wall) by finite differences.
    """
    p = int(contact.axes.shape[0])
    n = min(len(t), len(x_ideal), len(x_e))
    x, xe = np.asarray(x_ideal[:n, :p], float), np.asarray(x_e[:n, :p], float)
    if n >= 2:
        xdot, xe_dot = np.gradient(x, t[:n], axis=0), np.gradient(xe, t[:n], axis=0)
    else:
        xdot, xe_dot = np.zeros_like(x), np.zeros_like(xe)
    out = np.zeros((n, p))
    for k in range(n):
        wall_force(contact, x[k], xdot[k], xe[k], xe_dot[k], out[k])
    return out
