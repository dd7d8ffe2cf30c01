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
from typing import Any

import numpy as np

from rtdic.errors import RtdicError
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
    SENSOR_FIELDS,
    body_wrench,
    engine_floats,
    friction_wrench,
    pressure_centre,
    wrist_wrench,
)
from rtdic.sim.mujoco_model import (
    POINT_INERTIA,
    load_mujoco,
    mujoco_library,
    mujoco_quat,
    mujoco_urdf,
    sensor_placement,
)
from rtdic.sim.scene import Scene

__all__ = ["NATIVE_INTEGRATORS", "POINT_INERTIA", "MujocoEngine", "load_mujoco", "mujoco_urdf"]

#: ``plant.integrator`` values that are MuJoCo's own: (``mjtIntegrator``, the function that
#: integrates after a forward pass, the Runge–Kutta order or 0).
NATIVE_INTEGRATORS = {"mujoco_rk4": ("mjINT_RK4", "mj_RungeKutta", 4),
                      "mujoco_implicitfast": ("mjINT_IMPLICITFAST", "mj_implicit", 0),
                      "mujoco_euler": ("mjINT_EULER", "mj_Euler", 0)}

SITE = "rtdic_ee"
SENSOR_SITE = "rtdic_sensor"
TOOL = "rtdic_tool"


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
        placement = frame.placement
        self.sensor_frame = ""
        if scene is not None and scene.sensor.type == "wrist":  # the tool below the sensor
            spec.compiler.fusestatic = False
            self.sensor_frame, placement = sensor_placement(robot, scene.sensor.frame)
            body = spec.body(self.sensor_frame)
            body.add_site(name=SENSOR_SITE, pos=[0.0, 0.0, 0.0], quat=[1.0, 0.0, 0.0, 0.0])
            for kind in (mj.mjtSensor.mjSENS_FORCE, mj.mjtSensor.mjSENS_TORQUE):  # (a check)
                spec.add_sensor(type=kind, objtype=mj.mjtObj.mjOBJ_SITE, objname=SENSOR_SITE)
        pos, quat = np.array(placement.translation), mujoco_quat(placement.rotation)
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
        self._sensor = np.zeros(len(SENSOR_FIELDS))
        self.sensor_site = -1
        if self.sensor_frame and scene is not None:
            self.sensor_site = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, SENSOR_SITE)
            sensor = scene.sensor
            mass = sensor.tool_mass if sensor.compensation else 0.0
            self._sensor[:] = [1.0, mass, *sensor.tool_com, *m.opt.gravity]
            self.notes.append(f"wrist force-torque sensor at {self.sensor_frame} (the tool below "
                              "it, the TCP site and the tool shape on its body; static bodies "
                              "kept apart), " + (f"compensated for {mass:g} kg at "
                                                 f"{list(sensor.tool_com)} m" if mass else
                                                 "uncompensated"))

    def _coulomb_friction(self, scene: Scene | None) -> None:
        """The contact friction block (:data:`~rtdic.sim.mujoco_kernels.FRICTION_FIELDS`)."""
        self._friction = np.zeros(len(FRICTION_FIELDS))
        self._normal = np.zeros(6)
        if scene is not None and scene.friction_model == "coulomb" and scene.friction > 0.0:
            self._friction[[FR_MU, FR_VS, FR_RADIUS, FR_HALF]] = (
                scene.friction, scene.friction_velocity, scene.tool.radius,
                0.5 * scene.tool.length)
            self.notes.append(f"scene friction: rtdic's Coulomb law at the centre of pressure "
                              f"(mu = {scene.friction:g}, v_s = {scene.friction_velocity:g} "
                              "m/s), MuJoCo's contact frictionless")

    def measured_wrench(self, contact: np.ndarray, out: np.ndarray) -> None:
        """See :func:`rtdic.sim.engine.measured_wrench` (:func:`wrist_wrench` with a sensor)."""
        if not self._sensor[0]:
            out[:] = contact
            return
        mj, m, d = self.mj, self.model, self.data
        mj.mj_rnePostConstraint(m, d)
        ss, root = self.sensor_site, int(m.body_rootid[self.body])
        wrist_wrench(d.cfrc_int[self.body], d.subtree_com[root], d.site_xpos[ss],
                     d.site_xmat[ss].reshape(3, 3), d.site_xpos[self.site], self._sensor, out)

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
                                    pos=b.position, quat=mujoco_quat(b.rotation), **common)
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
        lib = mujoco_library()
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
            "sensor_site": self.sensor_site,
        }
        ptr = np.array([table[k] for k in PTR_FIELDS], dtype=np.int64)
        arrays = tuple(np.ascontiguousarray(getattr(d, k)).reshape(-1) for k in ARRAY_FIELDS)
        for k, a in zip(ARRAY_FIELDS, arrays, strict=True):
            if not np.shares_memory(a, getattr(d, k)):
                raise RtdicError(f"MuJoCo's mjData.{k} is not a contiguous view")
        EW = np.zeros(engine_floats(m.nv))
        EW[12 * m.nv:12 * m.nv + FR_FN] = self._friction[:FR_FN]  # the law's parameters
        EW[EW.size - len(SENSOR_FIELDS):] = self._sensor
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
