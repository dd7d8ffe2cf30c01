"""Check a URDF before Pinocchio parses it, and say what is wrong in words a user can act on.

Pinocchio hands the XML to urdfdom, which prints the real reason to stderr and leaves Pinocchio to
raise ``ValueError: The XML stream does not contain a valid URDF model.`` Worse, urdfdom *drops*
an ``<inertial>`` it cannot parse and Pinocchio then builds a model with the wrong masses without
any error; it also accepts negative masses, indefinite inertia tensors and kinematic cycles (the
links of a cycle silently vanish). :func:`validate_urdf` reports all of these as
:class:`~rtdic.errors.UrdfError`.

The checks mirror urdfdom where urdfdom is right, and go further only on physics:

* size and encoding: see :mod:`rtdic.model.urdf_text`; at most :data:`MAX_URDF_LINKS` links;
* structure: well-formed XML with a named ``<robot>`` root and at least one ``<link>``; every link
  and joint named, names unique; joint ``type`` one of :data:`JOINT_TYPES`; ``<parent link>`` and
  ``<child link>`` present and naming defined links;
* numbers: written as urdfdom parses them (a decimal literal, no surrounding blanks, no
  ``inf``/``nan``); ``xyz``/``rpy``/axis vectors have three components;
* limits, as urdfdom requires: ``revolute`` and ``prismatic`` joints need ``<limit>`` with
  ``effort`` and ``velocity``; ``lower``/``upper`` are optional (default 0), and ``lower > upper``
  is accepted as Pinocchio does; ``effort`` and ``velocity`` must not be negative (Pinocchio
  rejects a negative effort with an obscure message);
* the axis of a moving joint has a length of at least :data:`MIN_AXIS_NORM`; no ``floating``
  joint anywhere (rtdic models fixed-base arms, every joint actuated);
* ``<mimic>`` names an existing joint; a moving joint that mimics another needs both locked
  (``lock_joints``, e.g. the Panda's fingers): rtdic does not model the coupling;
* tree: no link has two parents; exactly one root link; every link is reachable from it (no
  cycle);
* inertia: ``<mass value>`` and all six ``<inertia>`` attributes present as numbers; and, unless
  ``physics=False``, mass > 0 and the tensor physically realisable (see :func:`check_inertia`),
  except for links welded to the world (below).

A link *welded to the world* — the root link, or a link joined to it by ``fixed`` joints only —
cannot move in a fixed-base robot, so its inertial cannot affect the dynamics (Pinocchio adds it
to the world body). Its inertial may be anything (pybullet's ``kuka_iiwa/model.urdf`` gives its
root link ``lbr_iiwa_link_0`` mass 0 and a non-zero tensor): it is accepted, and
:func:`validate_urdf_string` returns a note saying so (the numbers are still checked).

Two allowances exist because real robots need them (see the tests for the list):

* an ``<inertial>`` with mass exactly 0 and an all-zero tensor is a massless frame, the same as no
  ``<inertial>`` (ur3/ur5/ur10 ``base``, ``ee_link``, ``tool0``; panda ``panda_link8``,
  ``panda_hand_tcp``; kinova ``base``, ``j2s6s200_end_effector``; asr_twodof ``Tip``);
* a singular tensor is accepted when it satisfies the triangle inequality: the all-zero tensor (a
  point mass: rtdic's ``two_link.urdf``, talos_arm ``wrist_left_ft_link``) and a thin rod with
  principal moments ``(0, a, a)`` (finger_edu ``finger_lower_link``).
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Collection, Iterable

import numpy as np

from rtdic.errors import UrdfError, shown
from rtdic.model.urdf_inertia import INERTIA_RTOL, check_inertia, welded_to_world
from rtdic.model.urdf_text import (
    MAX_URDF_BYTES,
    decode_urdf,
    local_tag,
    parse_urdf_xml,
    read_urdf,
    too_large,
)

__all__ = ["INERTIA_RTOL", "JOINT_TYPES", "MAX_URDF_LINKS", "MIN_AXIS_NORM", "check_inertia",
           "validate_urdf", "validate_urdf_string"]

JOINT_TYPES = frozenset({"revolute", "continuous", "prismatic", "fixed", "floating", "planar"})
"""The joint types urdfdom (hence Pinocchio) knows; names are case-sensitive."""

MAX_URDF_LINKS = 1000
"""Most links a URDF may have; Pinocchio's parser crashes on chains of ~4,000."""

MIN_AXIS_NORM = 1e-6
"""Shortest joint axis accepted (URDF axes are unit vectors, normalised by the parser)."""

_LIMITED_TYPES = frozenset({"revolute", "prismatic"})
_AXIS_TYPES = frozenset({"revolute", "continuous", "prismatic", "planar"})
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
# What urdfdom's strToDouble accepts: a decimal literal, no blanks around it, no inf/nan.
_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def validate_urdf(path: str | os.PathLike[str], *, physics: bool = True) -> list[str]:
    """Check that a URDF file exists and describes a valid, physically consistent robot.

    Args:
        path: the URDF file.
        physics: also check that masses are positive and inertia tensors physically realisable.
            Turn off only for a URDF whose inertias are known to be wrong but harmless (some
            example-robot-data models have dummy links with indefinite tensors).

    Returns:
        Notes on what was accepted although unusual (see :func:`validate_urdf_string`).

    Raises:
        UrdfError: the file is missing, is not a regular file, cannot be read, or fails one of the
            checks listed in the module docstring; the message names the link or joint.
    """
    return validate_urdf_string(read_urdf(path), os.fspath(path), physics=physics)


def validate_urdf_string(
    xml: str | bytes, path_for_messages: str = "<string>", *, physics: bool = True,
    locked: Collection[str] | None = None,
) -> list[str]:
    """Check URDF text; see the module docstring for the list of checks.

    Args:
        xml: the URDF document (bytes are decoded with :func:`decode_urdf`).
        path_for_messages: the name error messages give the document (its file, if any).
        physics: also check masses and inertia tensors, as in :func:`validate_urdf`.
        locked: the joints that will be locked; with it, a moving ``<mimic>`` joint must be
            locked together with the joint it follows. ``None`` skips that check (a URDF read
            before its locked joints are known).

    Returns:
        Notes, one per link welded to the world whose inertial would fail the physics checks
        (accepted: it cannot affect the dynamics); empty for most robots.

    Raises:
        UrdfError: the first problem found, with a message that names the link or joint.
    """
    if isinstance(xml, bytes):
        xml = decode_urdf(xml, path_for_messages)
    elif len(xml) > MAX_URDF_BYTES:
        raise UrdfError(path_for_messages, too_large(len(xml)))
    root = parse_urdf_xml(xml, path_for_messages)
    checker = _Checker(root, path_for_messages, physics=physics, locked=locked)
    checker.run()
    return checker.notes


def _children(element: ET.Element, tag: str) -> Iterable[ET.Element]:
    """Yield the direct children of ``element`` called ``tag`` (urdfdom looks no deeper)."""
    return (child for child in element if local_tag(child.tag) == tag)


def _child(element: ET.Element, tag: str) -> ET.Element | None:
    """Return the first direct child called ``tag``, as urdfdom does, or None."""
    return next(iter(_children(element, tag)), None)


class _Checker:
    """One pass over a parsed URDF; raises at the first problem."""

    def __init__(
        self, root: ET.Element, path: str, *, physics: bool, locked: Collection[str] | None
    ):
        self.root = root
        self.path = path
        self.physics = physics
        self.locked = locked
        self.notes: list[str] = []
        self.welded: set[str] = set()

    def fail(self, reason: str) -> UrdfError:
        return UrdfError(self.path, reason)

    def number(self, text: str | None, what: str) -> float:
        """Parse a scalar the way urdfdom does."""
        if text is None:
            raise self.fail(f"{what} is missing")
        if not _FLOAT_RE.fullmatch(text):
            raise self.fail(f"{what} is {text!r}, not a number")
        return float(text)

    def vector3(self, element: ET.Element | None, attribute: str, what: str) -> None:
        """Check an optional ``xyz``/``rpy`` attribute: three numbers separated by blanks."""
        if element is None or attribute not in element.attrib:
            return
        text = element.attrib[attribute]
        parts = text.split()
        if len(parts) != 3 or not all(_FLOAT_RE.fullmatch(p) for p in parts):
            raise self.fail(f"{what} {attribute}={text!r} must be three numbers")

    def run(self) -> None:
        if self.root.get("name") is None:  # urdfdom accepts name=""
            raise self.fail("<robot> has no name attribute (urdfdom requires one)")
        links = self.check_names("link")
        joints = self.check_names("joint")
        if not links:
            raise self.fail("the robot has no <link>")
        if len(links) > MAX_URDF_LINKS:
            raise self.fail(
                f"has {len(links)} links; rtdic accepts at most {MAX_URDF_LINKS} (Pinocchio's "
                "parser recurses once per link)"
            )
        self.welded = welded_to_world(links, joints)
        for name, link in links.items():
            self.check_link(name, link)
        parent_of: dict[str, tuple[str, str]] = {}
        for name, joint in joints.items():
            parent, child = self.check_joint(name, joint, links)
            if child in parent_of:
                raise self.fail(
                    f"link {child!r} has more than one parent: joint {parent_of[child][0]!r} "
                    f"(parent {parent_of[child][1]!r}) and joint {name!r} (parent {parent!r}); "
                    "a URDF must be a tree"
                )
            parent_of[child] = (name, parent)
        self.check_tree(list(links), {c: p for c, (_, p) in parent_of.items()})
        self.check_mimics(joints)

    def check_mimics(self, joints: dict[str, ET.Element]) -> None:
        for name, joint in joints.items():
            mimic = _child(joint, "mimic")
            if mimic is None:
                continue
            leader = mimic.get("joint")
            if not leader or leader not in joints:
                raise self.fail(
                    f"joint {name!r}: <mimic joint={shown(leader)}> names no joint of the robot"
                )
            if joint.get("type") == "fixed" or self.locked is None:
                continue
            if name not in self.locked or leader not in self.locked:
                raise self.fail(
                    f"joint {name!r} mimics joint {leader!r}; rtdic does not model mimic "
                    f"couplings (the plant would move {name!r} independently): lock both "
                    f"(robot.lock_joints: [{leader}, {name}]) or remove the <mimic>"
                )

    def check_names(self, tag: str) -> dict[str, ET.Element]:
        found: dict[str, ET.Element] = {}
        for index, element in enumerate(_children(self.root, tag)):
            name = element.get("name")
            if not name:
                before = f" (after {tag} {list(found)[-1]!r})" if found else " (the first one)"
                raise self.fail(f"<{tag}> number {index + 1}{before} has no name attribute")
            if name in found:
                raise self.fail(f"duplicate {tag} name {name!r}: {tag} names must be unique")
            found[name] = element
        return found

    def check_link(self, name: str, link: ET.Element) -> None:
        inertial = _child(link, "inertial")
        if inertial is None:
            return  # massless, which urdfdom and Pinocchio accept
        where = f"link {name!r}"
        origin = _child(inertial, "origin")
        self.vector3(origin, "xyz", f"{where}: inertial <origin>")
        self.vector3(origin, "rpy", f"{where}: inertial <origin>")
        mass_el = _child(inertial, "mass")
        if mass_el is None:
            raise self.fail(f"{where}: <inertial> has no <mass value=...> element")
        mass = self.number(mass_el.get("value"), f"{where}: <mass value>")
        inertia_el = _child(inertial, "inertia")
        if inertia_el is None:
            raise self.fail(
                f"{where}: <inertial> has no <inertia ixx=... iyz=...> element "
                "(write zeros for a point mass)"
            )
        ixx, ixy, ixz, iyy, iyz, izz = (
            self.number(inertia_el.get(k), f"{where}: <inertia {k}>") for k in _INERTIA_KEYS
        )
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        if not self.physics:
            return
        if mass == 0.0 and not tensor.any():
            return  # a massless frame written out explicitly
        if name in self.welded:
            try:
                self.check_physical(mass, tensor, where)
            except UrdfError as e:
                self.notes.append(
                    f"{self.path}: link {name!r} is welded to the world (the root link, or fixed "
                    f"to it), so its inertial cannot affect the dynamics: accepted (on a moving "
                    f"link it would be rejected: {e.reason.removeprefix(where + ': ')})"
                )
            return
        self.check_physical(mass, tensor, where)

    def check_physical(self, mass: float, tensor: np.ndarray, where: str) -> None:
        """Raise unless ``mass > 0`` and ``tensor`` is realisable (:func:`check_inertia`)."""
        if mass <= 0.0:
            raise self.fail(
                f"{where}: mass is {mass:g} kg; it must be > 0 (or 0 with an all-zero inertia "
                "tensor for a massless frame)"
            )
        check_inertia(tensor, where, self.path)

    def check_joint(
        self, name: str, joint: ET.Element, links: dict[str, ET.Element]
    ) -> tuple[str, str]:
        where = f"joint {name!r}"
        jtype = joint.get("type")
        if jtype is None:
            raise self.fail(f"{where} has no type attribute")
        if jtype not in JOINT_TYPES:
            raise self.fail(
                f"{where} has unknown type {shown(jtype)}; known types: "
                f"{', '.join(sorted(JOINT_TYPES))}"
            )
        if jtype == "floating":
            raise self.fail(
                f"{where} is a floating joint; rtdic models fixed-base arms, where every joint "
                "is actuated (a floating joint is an unactuated 6-DoF body)"
            )
        ends = []
        for tag in ("parent", "child"):
            element = _child(joint, tag)
            link = element.get("link") if element is not None else None
            if not link:
                raise self.fail(f"{where} has no <{tag} link=...> element")
            if link not in links:
                raise self.fail(
                    f"{where}: {tag} link {link!r} is not defined; the links are: "
                    f"{', '.join(links)}"
                )
            ends.append(link)
        origin = _child(joint, "origin")
        self.vector3(origin, "xyz", f"{where}: <origin>")
        self.vector3(origin, "rpy", f"{where}: <origin>")
        axis = _child(joint, "axis")
        self.vector3(axis, "xyz", f"{where}: <axis>")
        if jtype in _AXIS_TYPES and axis is not None and "xyz" in axis.attrib:
            length = math.hypot(*(float(x) for x in axis.attrib["xyz"].split()))
            if not MIN_AXIS_NORM <= length <= 1.0 / MIN_AXIS_NORM:
                raise self.fail(
                    f"{where}: <axis xyz={axis.attrib['xyz']!r}> has length {length:.3g}; "
                    f"a joint axis must be a unit vector (length from {MIN_AXIS_NORM:g} to "
                    f"{1 / MIN_AXIS_NORM:g} is normalised)"
                )
        self.check_limit(where, jtype, _child(joint, "limit"))
        return ends[0], ends[1]

    def check_limit(self, where: str, jtype: str, limit: ET.Element | None) -> None:
        if limit is None:
            if jtype in _LIMITED_TYPES:
                raise self.fail(
                    f"{where} is {jtype} but has no <limit effort=... velocity=...> "
                    "(urdfdom requires one; use type continuous for an unbounded revolute joint)"
                )
            return
        for key in ("lower", "upper"):
            if key in limit.attrib:
                self.number(limit.get(key), f"{where}: <limit {key}>")
        for key in ("effort", "velocity"):
            if key not in limit.attrib:
                raise self.fail(f"{where}: <limit> has no {key} attribute (urdfdom requires it)")
            value = self.number(limit.get(key), f"{where}: <limit {key}>")
            if value < 0.0:
                raise self.fail(f"{where}: <limit {key}> is {value:g}; it must be >= 0")

    def check_tree(self, links: list[str], parent: dict[str, str]) -> None:
        roots = [link for link in links if link not in parent]
        if len(roots) > 1:
            raise self.fail(
                f"{len(roots)} root links (links without a parent joint): {', '.join(roots)}; "
                "a URDF must be a single tree, connect them with joints"
            )
        children: dict[str, list[str]] = {}
        for child, par in parent.items():
            children.setdefault(par, []).append(child)
        reached = set(roots)
        stack = list(roots)
        while stack:
            for child in children.get(stack.pop(), []):
                reached.add(child)
                stack.append(child)
        lost = [link for link in links if link not in reached]
        if lost:
            cycle = self.find_cycle(lost[0], parent)
            raise self.fail(
                ("no root link: " if not roots else "")
                + "the joints form a cycle: "
                + " -> ".join(cycle)
                + "; a URDF must be a tree (closed chains are not supported)"
            )

    @staticmethod
    def find_cycle(start: str, parent: dict[str, str]) -> list[str]:
        """Follow parents from a link that is not reachable from the root until one repeats."""
        seen: list[str] = []
        link = start
        while link not in seen:
            seen.append(link)
            link = parent[link]
        cycle = seen[seen.index(link) :]
        return [*reversed(cycle), cycle[-1]]
