"""Building the MuJoCo model of a plant: the library, the URDF edits, the sensor's link.

:func:`mujoco_urdf` edits the plant's URDF text for MuJoCo's compiler (meshes stripped, point
masses given an inertia, locked joints welded); :func:`sensor_placement` finds a wrist
sensor's link; :func:`load_mujoco` and :func:`mujoco_library` find MuJoCo (an optional extra).
Used by :class:`~rtdic.sim.mujoco_engine.MujocoEngine`.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import xml.etree.ElementTree as ET
from types import ModuleType

import numpy as np
import pinocchio as pin

from rtdic.errors import BackendError, RtdicError, shown
from rtdic.model.robot import Robot

POINT_INERTIA = 1e-13
"""Diagonal inertia [kg·m²] given to zero inertia tensors: MuJoCo refuses a moving body without
one (it must exceed mjMINVAL = 1e-15). The two-link arm's closed loops then differ from
Pinocchio's by ≤ 1e-11 rad over 2 s (1e-9 kg·m² gave 1e-7 rad)."""

def load_mujoco() -> ModuleType:
    """The ``mujoco`` module, or an error that names the extra to install.

    Raises:
        BackendError: MuJoCo is not installed.
    """
    try:
        import mujoco  # the optional extra: imported only when a MuJoCo plant is built
    except ImportError as e:
        raise BackendError('plant.engine: mujoco needs the MuJoCo package: pip install '
                           '"rtdic[mujoco]" (or pip install "mujoco>=3.1")') from e
    return mujoco


@functools.cache
def mujoco_library() -> ctypes.CDLL:
    """MuJoCo's shared library, the one the ``mujoco`` package has loaded.

    Raises:
        BackendError: the package ships no ``libmujoco`` beside it.
    """
    mj = load_mujoco()
    folder = os.path.dirname(str(mj.__file__))
    names = sorted(n for n in os.listdir(folder) if n.startswith("libmujoco.so")
                   or n.startswith("libmujoco.") and n.endswith(".dylib")
                   or n == "mujoco.dll")
    if not names:
        raise BackendError(f"no MuJoCo shared library beside {mj.__file__} for the compiled "
                           "loop; use plant.backend: python")
    return ctypes.CDLL(os.path.join(folder, names[0]))


def mujoco_urdf(robot: Robot) -> tuple[str, list[str]]:
    """The robot's URDF text for MuJoCo's compiler, and notes of what was changed.

    Raises:
        RtdicError: the robot has no URDF source.
    """
    src = robot.source
    if src is None:
        raise RtdicError(f"{robot.name}: a MuJoCo plant needs the robot's URDF source")
    root = ET.fromstring(src.urdf_xml)
    notes: list[str] = []
    stripped = 0
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
                stripped += 1
    if stripped:
        notes.append(f"{stripped} visual/collision elements stripped")
    points = 0
    for inertia in root.iter("inertia"):
        diag = [float(inertia.get(k, "0")) for k in ("ixx", "iyy", "izz")]
        if min(diag) <= 0.0:
            for k, d in zip(("ixx", "iyy", "izz"), diag, strict=True):
                inertia.set(k, repr(max(d, POINT_INERTIA)))
            points += 1
    if points:
        notes.append(f"{points} zero inertia tensors given {POINT_INERTIA:g} kg m^2 diagonals")
    if src.locked_joints:
        full = pin.buildModelFromXML(src.urdf_xml)
        q_ref = src.q_reference if src.q_reference is not None else pin.neutral(full)
        for joint in root.iter("joint"):
            name = joint.get("name")
            if name in src.locked_joints:
                jid = full.getJointId(name)
                _weld(joint, q_ref[full.idx_qs[jid]:full.idx_qs[jid] + full.nqs[jid]])
        notes.append(f"locked joints {list(src.locked_joints)} made fixed at their locked value")
    return ET.tostring(root, encoding="unicode"), notes


def _weld(joint: ET.Element, value: np.ndarray) -> None:
    """Make a URDF joint fixed at ``value`` (its Pinocchio configuration)."""
    origin = joint.find("origin")
    if origin is None:
        origin = ET.SubElement(joint, "origin")
    xyz = np.array([float(s) for s in origin.get("xyz", "0 0 0").split()])
    R = pin.rpy.rpyToMatrix(*[float(s) for s in origin.get("rpy", "0 0 0").split()])
    axis_el = joint.find("axis")
    axis = np.array([1.0, 0.0, 0.0]) if axis_el is None else np.array(
        [float(s) for s in axis_el.get("xyz", "1 0 0").split()])
    axis = axis / np.linalg.norm(axis)
    kind = joint.get("type")
    if kind == "prismatic":
        xyz = xyz + R @ (axis * value[0])
    elif kind in ("revolute", "continuous"):
        angle = value[0] if value.size == 1 else math.atan2(value[1], value[0])
        R = R @ pin.exp3(axis * angle)
    else:
        raise RtdicError(f"cannot weld a locked {kind} joint {shown(joint.get('name'))} for MuJoCo")
    origin.set("xyz", " ".join(repr(float(c)) for c in xyz))
    origin.set("rpy", " ".join(repr(float(c)) for c in pin.rpy.matrixToRpy(R)))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
        for el in joint.findall(tag):
            joint.remove(el)


def sensor_placement(robot: Robot, name: str) -> tuple[str, pin.SE3]:
    """The sensor's link and the end-effector frame's placement in it.

    ``name`` ``""``: the link that carries the end-effector frame.

    Raises:
        RtdicError: ``name`` is not a link, or not fixed to the frame's joint.
    """
    model, ee = robot.model, robot.model.frames[robot.frame_id]
    if name:
        fid = model.getFrameId(name)
        if fid >= model.nframes or model.frames[fid].type != pin.FrameType.BODY:
            raise RtdicError(f"environment.sensor.frame {shown(name)} is not a link of "
                             f"{robot.name}")
    else:
        fid = ee.parentFrame
        while model.frames[fid].type != pin.FrameType.BODY and fid > 0:
            fid = model.frames[fid].parentFrame
    link = model.frames[fid]
    if link.parentJoint != ee.parentJoint:
        raise RtdicError(f"environment.sensor.frame {shown(link.name)} must be fixed to the "
                         f"end-effector frame's joint {shown(model.names[ee.parentJoint])} "
                         "(between the last joint and the tool)")
    return link.name, link.placement.inverse() * ee.placement


def mujoco_quat(R: np.ndarray) -> np.ndarray:
    """MuJoCo's ``(w, x, y, z)`` of a rotation matrix."""
    x, y, z, w = pin.Quaternion(np.asarray(R, float)).coeffs()
    return np.array([w, x, y, z])
