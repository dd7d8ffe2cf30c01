"""Edit the inertial parameters of a URDF: scale every mass, or attach a point-mass payload.

The model the controller believes in and the plant it drives differ by exactly such edits, so
robustness studies build the plant from ``pinocchio.buildModelFromXML(perturb_urdf(...))``.

The edit works on the XML tree (ElementTree), so everything but the touched ``<inertial>``
elements is kept as written: mesh file names, ``package://`` URIs and comments. The result loads
with the same ``package_dirs`` as the original (``pinocchio.buildGeomFromUrdfString``); only
*relative* mesh paths, which Pinocchio resolves against the URDF's own directory, need the
original file's location, as for any URDF given as a string.

The payload is merged into the inertial of the link that carries it, exactly: combined mass,
mass-weighted centre of mass, and the parallel-axis theorem applied to both bodies in the link
frame (the original ``<origin rpy>`` rotation is applied first). The merged ``<inertial>`` is
written with ``rpy="0 0 0"`` and the full tensor. This is what Pinocchio itself does when a body
hangs from a fixed joint, and the tests check both give the same model; merging keeps the model's
links, joints and frames unchanged, which adding a payload link would not.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from rtdic.errors import DimensionError, UrdfError, shown
from rtdic.model.urdf_check import parse_urdf_xml, validate_urdf_string
from rtdic.model.urdf_text import read_urdf
from rtdic.validation import real_numbers

MASS_SCALE_RANGE = (1e-6, 1e6)
"""The factors ``mass_scale`` may take: a million times a robot's mass is no model uncertainty,
and far beyond it the plant's ``M`` and ``M⁻¹`` overflow (``1e300`` made LAPACK fail)."""

_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_TENSOR_INDEX = dict(
    zip(_INERTIA_KEYS, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), strict=True)
)


def perturb_urdf(
    xml_or_path: str | os.PathLike[str],
    *,
    mass_scale: float = 1.0,
    payload_kg: float = 0.0,
    payload_link: str | None = None,
    payload_xyz: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
) -> str:
    """Return a URDF whose masses are scaled and that carries a point-mass payload.

    Masses are scaled first, then the payload is added (it is not scaled). A payload on the root
    link of a fixed-base robot is carried by the world and changes no dynamics.

    Args:
        xml_or_path: URDF text (anything starting with ``<``) or the path of a URDF file.
        mass_scale: factor applied to the mass and to the inertia tensor of every link, within
            :data:`MASS_SCALE_RANGE`.
            The centres of mass do not move.
        payload_kg: mass of the payload in [kg], >= 0. Zero adds nothing.
        payload_link: name of the link that carries the payload; required when
            ``payload_kg > 0``, and checked to exist whenever given.
        payload_xyz: position of the payload in [m], in the frame of ``payload_link``.

    Returns:
        The edited URDF as an XML string, for ``pinocchio.buildModelFromXML``.

    Raises:
        UrdfError: the input URDF is invalid (see :mod:`rtdic.model.urdf_check`; masses and inertias
            are not required to be physical), ``payload_link`` is missing or unknown (the message
            lists the links), ``payload_kg`` is negative, ``mass_scale`` is outside
            :data:`MASS_SCALE_RANGE`, or a value is not finite.
        DimensionError: ``payload_xyz`` does not have three components.
    """
    root, where = _load(xml_or_path)
    low, high = MASS_SCALE_RANGE
    if not (isinstance(mass_scale, int | float) and low <= mass_scale <= high):
        raise UrdfError(where, f"mass_scale must be a number from {low:g} to {high:g}, got "
                               f"{shown(mass_scale)}")
    if not (math.isfinite(payload_kg) and payload_kg >= 0.0):
        raise UrdfError(where, f"payload_kg must be a finite mass >= 0 kg, got {shown(payload_kg)}")
    offset = np.atleast_1d(real_numbers(payload_xyz, "payload_xyz"))
    if offset.shape != (3,):
        raise DimensionError("payload_xyz", (3,), offset.shape)
    if not np.all(np.isfinite(offset)):
        raise UrdfError(where, f"payload_xyz must be finite, got {offset.tolist()}")

    links = {link.get("name", ""): link for link in root.findall("link")}
    carrier = None
    if payload_link is not None:
        carrier = links.get(payload_link)
        if carrier is None:
            raise UrdfError(
                where, f"unknown payload_link {shown(payload_link)}; the links are: "
                       f"{', '.join(links)}"
            )
    elif payload_kg > 0.0:
        raise UrdfError(
            where, f"payload_kg > 0 needs a payload_link; the links are: {', '.join(links)}"
        )

    if mass_scale != 1.0:
        for link in links.values():
            _scale_inertial(link, mass_scale)
    if carrier is not None and payload_kg > 0.0:
        _add_point_mass(carrier, payload_kg, offset)

    summary = (
        f"edited by rtdic.model.urdf_edit.perturb_urdf: mass_scale={mass_scale!r}, "
        f"payload_kg={payload_kg!r} on link {payload_link!r} at xyz={offset.tolist()}"
    )
    note = ET.Comment(" " + summary.replace("--", "- -") + " ")  # "--" is illegal in a comment
    note.tail = "\n  "
    root.insert(0, note)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _load(xml_or_path: str | os.PathLike[str]) -> tuple[ET.Element, str]:
    """Validate and parse the input; return the ``<robot>`` element and its name for messages."""
    if isinstance(xml_or_path, str) and xml_or_path.lstrip().startswith("<"):
        where = "<string>"
        validate_urdf_string(xml_or_path, where, physics=False)
        return parse_urdf_xml(xml_or_path, where), where
    where = os.fspath(xml_or_path)
    text = read_urdf(where)
    validate_urdf_string(text, where, physics=False)
    return parse_urdf_xml(text, where), where


def _fmt(x: float) -> str:
    """Write a float so that it parses back to the same value (shortest round-trip form)."""
    return repr(float(x))


def _scale_inertial(link: ET.Element, scale: float) -> None:
    """Multiply the mass and the inertia tensor of a link (if it has an inertial) by ``scale``."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass = inertial.find("mass")
    inertia = inertial.find("inertia")
    # The input was validated, so both exist and hold numbers.
    if mass is not None:
        mass.set("value", _fmt(scale * float(mass.get("value", "0"))))
    if inertia is not None:
        for key in _INERTIA_KEYS:
            inertia.set(key, _fmt(scale * float(inertia.get(key, "0"))))


def _rotation_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """Return the URDF rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` for angles in [rad]."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _shift(mass: float, d: np.ndarray) -> np.ndarray:
    """Parallel-axis term in [kg m^2]: inertia of a point ``mass`` at offset ``d`` [m]."""
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _vector(element: ET.Element | None, key: str) -> np.ndarray:
    if element is None or key not in element.attrib:
        return np.zeros(3)
    return np.array([float(x) for x in element.attrib[key].split()])


def _add_point_mass(link: ET.Element, mass_kg: float, xyz: np.ndarray) -> None:
    """Merge a point mass at ``xyz`` [m] (link frame) into the link's inertial, exactly."""
    inertial = link.find("inertial")
    if inertial is None:
        inertial = ET.SubElement(link, "inertial")
        inertial.tail = "\n  "
    origin = inertial.find("origin")
    mass_el = inertial.find("mass")
    inertia_el = inertial.find("inertia")
    m_link = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
    com_link = _vector(origin, "xyz")
    i_com = np.zeros((3, 3))
    if inertia_el is not None:
        ixx, ixy, ixz, iyy, iyz, izz = (float(inertia_el.get(k, "0")) for k in _INERTIA_KEYS)
        i_com = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    rotation = _rotation_from_rpy(_vector(origin, "rpy"))
    i_link_axes = rotation @ i_com @ rotation.T  # about the link's COM, in link axes

    m_total = m_link + mass_kg
    com = (m_link * com_link + mass_kg * xyz) / m_total
    i_total = i_link_axes + _shift(m_link, com_link - com) + _shift(mass_kg, xyz - com)
    i_total = 0.5 * (i_total + i_total.T)

    for child in list(inertial):
        inertial.remove(child)
    inertial.text = "\n      "
    new_origin = ET.SubElement(
        inertial, "origin", {"xyz": " ".join(_fmt(x) for x in com), "rpy": "0 0 0"}
    )
    new_mass = ET.SubElement(inertial, "mass", {"value": _fmt(m_total)})
    new_inertia = ET.SubElement(
        inertial, "inertia", {k: _fmt(i_total[ij]) for k, ij in _TENSOR_INDEX.items()}
    )
    new_origin.tail = new_mass.tail = "\n      "
    new_inertia.tail = "\n    "
