"""The MuJoCo plant engine (optional: ``pip install "rtdic[mujoco]"``).

:class:`MujocoEngine` has the methods of :class:`~rtdic.sim.engine.PinocchioEngine`, so the
closed loop's one source (:mod:`rtdic.sim.interval`, the ``"python"`` backend) runs on it
unchanged: rtdic's own integrator and stages, ``τ`` held per control period, the joint friction
of :mod:`rtdic.sim.friction` and the external wrench (walls, disturbance) at every stage. MuJoCo
evaluates the kinematics (``mj_fwdPosition``/``mj_fwdVelocity``, the frame as a site), ``q̈``
(``mj_fwdAcceleration`` + ``mj_fwdConstraint`` with ``qfrc_applied = τ + Jᵀ w``) and, for a
:class:`~rtdic.sim.scene.Scene`, the geometric contact between a tool shape and the scene's
bodies, whose wrench on the tool :meth:`MujocoEngine.contact_wrench` reports.

The model is compiled from the plant's own URDF text (the perturbed one: ``mass_scale`` and
``payload`` are URDF edits) by :func:`mujoco_urdf`: meshes stripped (MuJoCo reads STL/OBJ only,
and the plant's dynamics do not use them), zero inertia tensors (point masses) given
:data:`POINT_INERTIA`, locked joints made fixed at their locked value. MuJoCo's own joint
damping, friction loss and joint limits are off (rtdic's plant applies the URDF's damping and
friction itself, and has no limits); the armature is Pinocchio's. Without a scene every
constraint is off.
"""

from __future__ import annotations

import ctypes
import functools
import math
import os
import xml.etree.ElementTree as ET
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import BackendError, RtdicError, shown
from rtdic.model.robot import Robot
from rtdic.sim.mujoco_kernels import (
    ARRAY_FIELDS,
    FR_FN,
    FR_HALF,
    FR_MU,
    FR_RADIUS,
    FR_VS,
    FR_W,
    FRICTION_FIELDS,
    PTR_FIELDS,
    body_wrench,
    engine_floats,
    friction_wrench,
    pressure_centre,
)
from rtdic.sim.scene import Scene

POINT_INERTIA = 1e-13
"""Diagonal inertia [kg·m²] given to zero inertia tensors: MuJoCo refuses a moving body without
one (it must exceed mjMINVAL = 1e-15). The two-link arm's closed loops then differ from
Pinocchio's by ≤ 1e-11 rad over 2 s (1e-9 kg·m² gave 1e-7 rad)."""

#: ``plant.integrator`` values that are MuJoCo's own: (``mjtIntegrator``, the function that
#: integrates after a forward pass, the Runge–Kutta order or 0).
NATIVE_INTEGRATORS = {"mujoco_rk4": ("mjINT_RK4", "mj_RungeKutta", 4),
                      "mujoco_implicitfast": ("mjINT_IMPLICITFAST", "mj_implicit", 0),
                      "mujoco_euler": ("mjINT_EULER", "mj_Euler", 0)}

SITE = "rtdic_ee"
TOOL = "rtdic_tool"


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
def _library() -> ctypes.CDLL:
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


def _quat(R: np.ndarray) -> np.ndarray:
    """MuJoCo's ``(w, x, y, z)`` of a rotation matrix."""
    x, y, z, w = pin.Quaternion(np.asarray(R, float)).coeffs()
    return np.array([w, x, y, z])


class MujocoEngine:
    """The ``mujoco`` plant engine: MuJoCo's kinematics, dynamics and contact on one ``MjData``.

    Args:
        robot: the plant's robot (its URDF source, frame, gravity and armature).
        scene: bodies and a tool shape for geometric contact, or ``None`` (no constraints).

    Raises:
        BackendError: MuJoCo is not installed.
        RtdicError: MuJoCo's joints differ from the plant's.
    """

    def __init__(self, robot: Robot, scene: Scene | None = None, integrator: str = "rk4",
                 dt: float = 0.0005):
        mj = load_mujoco()
        self.mj = mj
        xml, self.notes = mujoco_urdf(robot)
        spec = mj.MjSpec.from_string(xml)
        frame = robot.model.frames[robot.frame_id]
        parent = robot.model.names[frame.parentJoint]
        body = spec.worldbody if frame.parentJoint == 0 else spec.joint(parent).parent
        pos, quat = np.array(frame.placement.translation), _quat(frame.placement.rotation)
        body.add_site(name=SITE, pos=pos, quat=quat)
        if scene is not None:
            self._add_scene(spec, body, pos, quat, scene)
        m = spec.compile()
        names = [m.joint(i).name for i in range(m.njnt)]
        if names != list(robot.model.names)[1:] or m.nv != robot.nv or m.nq != robot.nq:
            raise RtdicError(f"MuJoCo's joints {names} differ from the plant's "
                             f"{list(robot.model.names)[1:]}")
        m.opt.gravity[:] = robot.model.gravity.linear
        m.opt.disableflags |= mj.mjtDisableBit.mjDSBL_LIMIT | mj.mjtDisableBit.mjDSBL_FRICTIONLOSS
        if scene is None:
            m.opt.disableflags |= mj.mjtDisableBit.mjDSBL_CONSTRAINT
        m.dof_damping[:] = 0.0  # rtdic applies the URDF's damping and friction (sim.friction)
        m.dof_frictionloss[:] = 0.0
        m.jnt_stiffness[:] = 0.0
        m.dof_armature[:] = robot.model.armature
        # a NaN state stays NaN (the loop stops on it) instead of MuJoCo's silent reset to q0
        m.opt.disableflags |= mj.mjtDisableBit.mjDSBL_AUTORESET
        m.opt.timestep = dt
        self.integrator = integrator
        native = NATIVE_INTEGRATORS.get(integrator)
        if native is not None:
            m.opt.integrator = getattr(mj.mjtIntegrator, native[0])
        self.model, self.data = m, mj.MjData(m)
        self.site = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, SITE)
        self.body = int(m.site_bodyid[self.site])
        self.tool = mj.mj_name2id(m, mj.mjtObj.mjOBJ_GEOM, TOOL) if scene is not None else -1
        nv = m.nv
        self._jac = np.zeros((6, nv))
        self._jdot = np.zeros((6, nv))
        self._f6 = np.zeros(6)
        self.notes.append("MuJoCo joint damping, friction loss and limits off; armature as "
                          "Pinocchio's" + ("" if scene is not None else "; constraints off"))
        self._coulomb_friction(scene)

    def _coulomb_friction(self, scene: Scene | None) -> None:
        """The contact friction block (:data:`~rtdic.sim.mujoco_kernels.FRICTION_FIELDS`)."""
        self._friction = np.zeros(len(FRICTION_FIELDS))
        self._normal, self._vel = np.zeros(6), np.zeros(6)
        if scene is not None and scene.friction_model == "coulomb" and scene.friction > 0.0:
            self._friction[[FR_MU, FR_VS, FR_RADIUS, FR_HALF]] = (
                scene.friction, scene.friction_velocity, scene.tool.radius,
                0.5 * scene.tool.length)
            self.notes.append(f"scene friction: rtdic's Coulomb law at the centre of pressure "
                              f"(mu = {scene.friction:g}, v_s = {scene.friction_velocity:g} "
                              "m/s), MuJoCo's contact frictionless")

    def reset_contact(self) -> None:
        """Forget the contact state of the last forward pass (a new run starts)."""
        self._friction[FR_FN:] = 0.0

    @staticmethod
    def _add_scene(spec: Any, body: Any, pos: np.ndarray, quat: np.ndarray, scene: Scene) -> None:
        """The tool geom on the frame's body and the scene's bodies as world geoms."""
        mj = load_mujoco()
        mu = float(scene.friction)
        condim = 1 if mu == 0.0 or scene.friction_model == "coulomb" else 3
        common = {"friction": [mu, 0.0, 0.0], "condim": condim, "solref": scene.solref,
                  "solimp": scene.solimp, "contype": 1, "conaffinity": 1}
        tool = scene.tool
        kind = mj.mjtGeom.mjGEOM_SPHERE if tool.shape == "sphere" else mj.mjtGeom.mjGEOM_CAPSULE
        body.add_geom(name=TOOL, type=kind, size=[tool.radius, 0.5 * tool.length, 0.0],
                      pos=pos, quat=quat, mass=0.0, density=0.0, **common)
        for b in scene.bodies:
            if b.shape == "box":
                kind, size = mj.mjtGeom.mjGEOM_BOX, b.size
            else:
                kind, size = mj.mjtGeom.mjGEOM_PLANE, np.array([0.0, 0.0, 1.0])
            spec.worldbody.add_geom(name=f"scene_{b.name}", type=kind, size=size,
                                    pos=b.position, quat=_quat(b.rotation), **common)
        spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC

    def kinematics(self, q: np.ndarray, v: np.ndarray, p: np.ndarray, R: np.ndarray,
                   vel: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.kinematics`."""
        mj, m, d = self.mj, self.model, self.data
        d.qpos[:], d.qvel[:] = q, v
        mj.mj_fwdPosition(m, d)
        mj.mj_fwdVelocity(m, d)
        p[:] = d.site_xpos[self.site]
        R[:] = d.site_xmat[self.site].reshape(3, 3)
        mj.mj_jacSite(m, d, self._jac[:3], self._jac[3:], self.site)
        vel[:] = self._jac @ v

    def forward_dynamics(self, tau: np.ndarray, wrench: np.ndarray, qdd: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.forward_dynamics` (MuJoCo's contact forces included)."""
        mj, m, d = self.mj, self.model, self.data
        fr = self._friction
        fw = fr[FR_W:FR_W + 6]
        coulomb = fr[FR_MU] > 0.0
        if coulomb:  # on the tool's body, at its centre of mass (see mujoco_forward_dynamics)
            friction_wrench(fr, self._jac @ d.qvel, fw)
            body_wrench(fw, d.site_xpos[self.site], d.xipos[self.body],
                        d.xfrc_applied[self.body])
        d.qfrc_applied[:] = tau + self._jac.T @ wrench
        mj.mj_fwdActuation(m, d)
        mj.mj_fwdAcceleration(m, d)
        mj.mj_fwdConstraint(m, d)
        qdd[:] = d.qacc
        if coulomb:  # the contact state that the next pass's friction uses
            self._contact_sum(self._normal)
            pressure_centre(self._normal, d.site_xmat[self.site].reshape(3, 3), fr)

    def frame_acceleration(self, qdd: np.ndarray, out: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.frame_acceleration` (``J q̈ + J̇ q̇``)."""
        d = self.data
        self.mj.mj_jacDot(self.model, d, self._jdot[:3], self._jdot[3:],
                          d.site_xpos[self.site], self.body)
        out[:] = self._jac @ qdd + self._jdot @ d.qvel

    def frame_jacobian(self, J6: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.frame_jacobian`."""
        J6[:] = self._jac

    def integrate(self, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.integrate` (``mj_integratePos``)."""
        res = np.array(q, dtype=float)
        self.mj.mj_integratePos(self.model, res, np.asarray(dq, dtype=float), 1.0)
        out[:] = res

    def advance(self, q: np.ndarray, v: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.advance`: MuJoCo's integrator after the last forward pass.

        Raises:
            RtdicError: ``plant.integrator`` is rtdic's own (no MuJoCo integrator chosen).
        """
        native = NATIVE_INTEGRATORS.get(self.integrator)
        if native is None:
            raise RtdicError(f"plant.integrator {self.integrator} is rtdic's own, not MuJoCo's")
        fn = getattr(self.mj, native[1])
        if native[2]:
            fn(self.model, self.data, native[2])
        else:
            fn(self.model, self.data)
        q[:], v[:] = self.data.qpos, self.data.qvel

    def compiled_engine(self) -> tuple[tuple[np.ndarray, tuple[np.ndarray, ...]], np.ndarray,
                                       np.ndarray]:
        """``(engine, EW, EI)`` of the compiled loop on this model and data.

        The engine of :mod:`rtdic.sim.mujoco_kernels`: MuJoCo's function addresses (from the
        library the ``mujoco`` package loaded), the model's and data's addresses, the site
        and bodies, and views of the data's arrays. Valid while this engine lives.
        """
        lib = _library()
        m, d = self.model, self.data
        native = NATIVE_INTEGRATORS.get(self.integrator, ("", "mj_Euler", 0))

        def fn(name: str) -> int:
            return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0)

        table = {
            "fwd_position": fn("mj_fwdPosition"), "fwd_velocity": fn("mj_fwdVelocity"),
            "fwd_actuation": fn("mj_fwdActuation"), "fwd_acceleration": fn("mj_fwdAcceleration"),
            "fwd_constraint": fn("mj_fwdConstraint"),
            "rne_post_constraint": fn("mj_rnePostConstraint"), "jac_site": fn("mj_jacSite"),
            "jac_dot": fn("mj_jacDot"), "integrator": fn(native[1]), "rk_order": native[2],
            "model": int(m._address), "data": int(d._address), "site": self.site,
            "body": self.body, "root": int(m.body_rootid[self.body]),
        }
        ptr = np.array([table[k] for k in PTR_FIELDS], dtype=np.int64)
        arrays = tuple(np.ascontiguousarray(getattr(d, k)).reshape(-1) for k in ARRAY_FIELDS)
        for k, a in zip(ARRAY_FIELDS, arrays, strict=True):
            if not np.shares_memory(a, getattr(d, k)):
                raise RtdicError(f"MuJoCo's mjData.{k} is not a contiguous view")
        EW = np.zeros(engine_floats(m.nv))
        EW[12 * m.nv:12 * m.nv + FR_FN] = self._friction[:FR_FN]  # the law's parameters
        return (ptr, arrays), EW, np.zeros(1, dtype=np.int64)

    def contact_wrench(self, out: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.contact_wrench`: ``[f; moment about the frame]`` (world).

        The sum over MuJoCo's contacts of the tool geom (``mj_contactForce``, rotated out of
        each contact frame) at the last :meth:`forward_dynamics` call.
        """
        self._contact_sum(out)
        out += self._friction[FR_W:FR_W + 6]

    def _contact_sum(self, out: np.ndarray) -> None:
        """MuJoCo's contact wrench on the tool: the sum over its contacts (see above)."""
        out[:] = 0.0
        d, f6 = self.data, self._f6
        p = d.site_xpos[self.site]
        for i in range(d.ncon):
            c = d.contact[i]
            if self.tool not in (c.geom1, c.geom2):
                continue
            self.mj.mj_contactForce(self.model, d, i, f6)
            frame = c.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), two tangents
            f = frame.T @ f6[:3] * (1.0 if c.geom2 == self.tool else -1.0)
            out[:3] += f
            out[3:] += np.cross(c.pos - p, f)
