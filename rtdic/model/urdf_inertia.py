"""The physics of a URDF ``<inertial>``: realisable tensors, and links welded to the world.

:func:`check_inertia` is the test :mod:`rtdic.model.urdf_check` applies to every moving link;
:func:`welded_to_world` finds the links it need not apply to: in a fixed-base robot the root link
and the links joined to it by ``fixed`` joints only cannot move, so their inertials cannot affect
the dynamics (Pinocchio adds them to the world body).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from rtdic.errors import DimensionError, UrdfError
from rtdic.model.urdf_text import local_tag

INERTIA_RTOL = 1e-3
"""Relative tolerance of the inertia checks, as a fraction of the largest principal moment."""


def check_inertia(
    tensor: np.ndarray, where: str, path_for_messages: str = "<string>"
) -> np.ndarray:
    """Check that an inertia tensor about the centre of mass is physically realisable.

    A tensor is realisable when its principal moments ``a <= b <= c`` are non-negative and satisfy
    the triangle inequality ``a + b >= c`` (then all three permutations hold). Both are checked
    with the tolerance :data:`INERTIA_RTOL` times ``c``, so rounded URDF values pass. Such a tensor
    is positive definite except in two degenerate limits, which are accepted: the all-zero tensor
    (a point mass) and ``(0, a, a)`` (a thin rod).

    Args:
        tensor: the symmetric 3x3 inertia tensor in [kg m^2].
        where: what to call it in messages (``"link 'wrist'"``).
        path_for_messages: the name error messages give the document.

    Returns:
        The principal moments in [kg m^2], ascending.

    Raises:
        UrdfError: a principal moment is negative, or the triangle inequality fails.
        DimensionError: ``tensor`` is not 3x3.
    """
    tensor = np.asarray(tensor, dtype=float)
    if tensor.shape != (3, 3):
        raise DimensionError("tensor", (3, 3), tensor.shape)
    moments = np.linalg.eigvalsh(tensor)
    if not moments.any():
        return moments
    a, b, c = moments
    tol = INERTIA_RTOL * abs(c)
    shown = ", ".join(f"{x:.6g}" for x in moments)
    if a < -tol:
        raise UrdfError(
            path_for_messages,
            f"{where}: inertia tensor is not positive definite: principal moments "
            f"[{shown}] kg m^2 (a negative moment is impossible; check the signs of the "
            "products of inertia ixy, ixz, iyz)",
        )
    if a + b < c - tol:
        raise UrdfError(
            path_for_messages,
            f"{where}: inertia tensor violates the triangle inequality: principal moments "
            f"[{shown}] kg m^2, but the two smallest sum to {a + b:.6g} < {c:.6g} (no rigid "
            "body has these moments; was the tensor taken about the wrong point?)",
        )
    return moments


def welded_to_world(links: dict[str, ET.Element], joints: dict[str, ET.Element]) -> set[str]:
    """Links that cannot move: the root links and links joined to them by fixed joints only.

    Args:
        links: the URDF's ``<link>`` elements by name.
        joints: its ``<joint>`` elements by name.

    Returns:
        The names of the links welded to the world. Lenient about a malformed tree (the tree
        checks of :mod:`rtdic.model.urdf_check` report it).
    """
    fixed_children: dict[str, list[str]] = {}
    has_parent: set[str] = set()
    for joint in joints.values():
        parent_el, child_el = (_child(joint, tag) for tag in ("parent", "child"))
        parent_link = parent_el.get("link") if parent_el is not None else None
        child_link = child_el.get("link") if child_el is not None else None
        if not child_link:
            continue
        has_parent.add(child_link)
        if joint.get("type") == "fixed" and parent_link:
            fixed_children.setdefault(parent_link, []).append(child_link)
    welded = {name for name in links if name not in has_parent}
    stack = list(welded)
    while stack:
        for name in fixed_children.get(stack.pop(), []):
            if name not in welded:
                welded.add(name)
                stack.append(name)
    return welded


def _child(element: ET.Element, tag: str) -> ET.Element | None:
    """The first direct child called ``tag`` (as urdfdom reads it), or None."""
    return next((c for c in element if local_tag(c.tag) == tag), None)
