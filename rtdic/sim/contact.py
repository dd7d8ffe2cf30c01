"""Contact force laws of the built-in environments, as array functions (one source).

Contact acts on the task's *position* coordinates: the wall force ``F_pos`` [N] on the end
effector along those axes, from the frame's world position and velocity. The plant applies
``τ_ext = Jᵀ(F − d_x)`` with ``F`` the wall force (zero moment) and ``d_x`` the disturbance.

* spring wall: ``F_e = K_e(x_e − x) − D_e(ẋ − ẋ_e)`` per axis (the paper's wall, eq. 55);
  unilateral (the default: the wall fills ``direction·(x − x_e) > 0`` and only pushes there,
  never pulls) or bilateral (the bare formula);
* plane wall: ``F = n (K_e δ + D_e δ̇)``, ``δ = n·(p_e − p)``, unilateral: ``max(0, ·)`` and only
  while ``δ > 0``.

:class:`~rtdic.sim.environment.SpringWall` and :class:`~rtdic.sim.environment.PlaneWall` hold
the parameters and evaluate these functions; the compiled plant runs the same source.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

NO_CONTACT, SPRING_WALL, PLANE_WALL, SCENE = 0, 1, 2, 3
"""Contact kinds. :data:`SCENE`: geometric contact computed by the engine (no force law here:
:func:`wall_force` gives zero, the engine's constraint forces act inside its dynamics)."""


#: Inlined by the compiled backend into their callers (see rtdic.jit.compile).
INLINE = ("wall_force", "external_wrench")


class ContactParams(NamedTuple):
    """A contact model in arrays, on the task's position axes (``p`` of them).

    Attributes:
        kind: :data:`NO_CONTACT`, :data:`SPRING_WALL`, :data:`PLANE_WALL` or :data:`SCENE`.
        axes: world axis (0, 1, 2) of each task position coordinate, ``(p,)``.
        orientation: whether the task has three orientation rows after the position rows.
        stiffness: spring wall ``K_e`` per axis [N/m], ``(p,)``.
        damping: spring wall ``D_e`` per axis [N·s/m], ``(p,)``.
        direction: spring wall side per axis (+1: the wall fills ``x > x_e``), ``(p,)``.
        damped: whether any spring wall damping is non-zero.
        unilateral: push only when penetrated (both wall types).
        normal: plane wall outward unit normal in task-axis order, ``(3,)``.
        plane_stiffness: plane wall normal stiffness [N/m].
        plane_damping: plane wall normal damping [N·s/m].
    """

    kind: int
    axes: np.ndarray
    orientation: bool
    stiffness: np.ndarray
    damping: np.ndarray
    direction: np.ndarray
    damped: bool
    unilateral: bool
    normal: np.ndarray
    plane_stiffness: float
    plane_damping: float


def wall_force(
    c: ContactParams, x: np.ndarray, xdot: np.ndarray, xe: np.ndarray, xe_dot: np.ndarray,
    out: np.ndarray,
) -> None:
    """The wall force on the task position axes [N] into ``out`` ``(p,)``.

    Args:
        c: the contact model.
        x: end-effector position on the task position axes [m], ``(p,)``.
        xdot: its velocity [m/s].
        xe: wall location (spring wall) or a point of the plane [m], ``(p,)``.
        xe_dot: its velocity [m/s].
        out: the force, written.
    """
    npos = c.axes.shape[0]
    for k in range(npos):
        out[k] = 0.0
    if c.kind == SPRING_WALL:
        for k in range(npos):
            gap = xe[k] - x[k]
            f = c.stiffness[k] * gap
            if c.damped:
                f -= c.damping[k] * (xdot[k] - xe_dot[k])
            # a unilateral wall pushes only where penetrated and never pulls
            if c.unilateral and not (c.direction[k] * gap < 0.0 and c.direction[k] * f < 0.0):
                f = 0.0
            out[k] = f
    elif c.kind == PLANE_WALL:
        depth = 0.0
        rate = 0.0
        for k in range(npos):
            depth += c.normal[k] * (xe[k] - x[k])
            rate += c.normal[k] * (xe_dot[k] - xdot[k])
        mag = c.plane_stiffness * depth + c.plane_damping * rate
        if c.unilateral:
            mag = max(mag, 0.0) if depth > 0.0 else 0.0
        for k in range(npos):
            out[k] = mag * c.normal[k]


def external_wrench(
    c: ContactParams, p_world: np.ndarray, v_world: np.ndarray, xe: np.ndarray,
    xe_dot: np.ndarray, d: np.ndarray, scratch: np.ndarray, out: np.ndarray,
) -> None:
    """``F − d_x`` as a world wrench ``[force; moment]`` at the end effector into ``out`` (6,).

    Args:
        c: the contact model.
        p_world: end-effector world position [m] ``(3,)``.
        v_world: its world linear velocity [m/s] ``(3,)``.
        xe: wall location on the position axes [m].
        xe_dot: its velocity [m/s].
        d: the task disturbance ``d_x`` [N | N·m], ``(m,)``.
        scratch: ``(3, 3)`` scratch rows (position, velocity, force on the position axes).
        out: the wrench, written.
    """
    npos = c.axes.shape[0]
    x, xdot, f = scratch[0, :npos], scratch[1, :npos], scratch[2, :npos]
    for k in range(npos):
        x[k] = p_world[c.axes[k]]
        xdot[k] = v_world[c.axes[k]]
    wall_force(c, x, xdot, xe, xe_dot, f)
    for r in range(6):
        out[r] = 0.0
    for k in range(npos):
        out[c.axes[k]] = f[k] - d[k]
    if c.orientation:
        for r in range(3):
            out[3 + r] = -d[npos + r]
