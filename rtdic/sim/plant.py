"""The simulated robot: its own model (may differ from the controller's), contact, integrator.

A :class:`Plant` chooses its engine once (``PlantSettings.engine``: ``pinocchio``, or
``mujoco`` in :mod:`rtdic.sim.mujoco_engine`; a third engine is one more module with the
methods of :mod:`rtdic.sim.engine`'s interface and one more branch here) and its backend
(:class:`~rtdic.jit.backend.BackendChoice`): the compiled chain ABA where every joint is a
revolute, continuous or prismatic one, Pinocchio in the python loop otherwise (or when asked;
:data:`PYTHON_LOOP_COST` says what that costs). The closed loop (:mod:`rtdic.sim.loop`) runs
the same source with either.

The plant models the joints' friction from the URDF (``<dynamics damping friction>``, see
:mod:`rtdic.sim.friction`) unless ``joint_friction="none"``; :attr:`Plant.friction` says what is
modelled, for the run's header and ``summary.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import ParameterError, RtdicError, shown
from rtdic.jit import Backend, BackendChoice, choose_backend
from rtdic.model.robot import Robot
from rtdic.sim.chain import ChainModel, joint_layout, pack_chain
from rtdic.sim.contact import ContactParams
from rtdic.sim.engine import PinocchioEngine
from rtdic.sim.environment import Disturbance, Environment, environment_params
from rtdic.sim.friction import STABILITY_LIMIT, friction_stiffness
from rtdic.sim.interval import INTEGRATOR_CODES, NATIVE
from rtdic.sim.mujoco_engine import MujocoEngine
from rtdic.sim.scene import Scene

INTEGRATORS = tuple(INTEGRATOR_CODES)
#: rtdic's own integrators (every engine); the others are MuJoCo's (``plant.engine: mujoco``).
OWN_INTEGRATORS = tuple(k for k, code in INTEGRATOR_CODES.items() if code < NATIVE)

ENGINES = ("pinocchio", "mujoco")
"""Plant engines: ``pinocchio`` (the chain ABA compiled, or Pinocchio's ``aba`` in the python
loop) or ``mujoco`` (:mod:`rtdic.sim.mujoco_engine`; compiled, its C functions called from the
loop, :mod:`rtdic.sim.mujoco_kernels`; optional extra)."""

JOINT_FRICTION = ("urdf", "none")
"""``urdf``: the plant applies the URDF's joint damping and Coulomb friction; ``none``: ignored."""

FRICTION_VELOCITY_MIN = 0.01
"""Smallest ``v_s`` that ``friction_velocity=None`` (auto) chooses [rad/s | m/s]."""

STIFFNESS_SAFETY = 0.5
"""Fraction of the integrator's stability limit the friction's ``κ`` may use at the reference
posture: ``M(q)⁻¹`` changes along a motion (its largest eigenvalue by up to 2.3× over random
postures of talos_arm and z1)."""


PYTHON_LOOP_COST = "python loop (~20x slower)"
"""The head of the plant's backend reason when ``auto`` falls back on a joint the chain does not
model. Measured: the Reach Bravo 7 wall study (6 joints, pose task, 3 s at T = 1 ms, plant.dt =
0.5 ms, RK4) takes 2.0 s per controller on the python plant, 0.08-0.1 s on the compiled chain
(fused loops; 19-26x for the proposed, TDIC and model-based controllers)."""

MAX_SEED = 2**63 - 1
"""Largest noise seed (NumPy's generators take any non-negative integer; JSON and C take this)."""


@dataclass(frozen=True)
class PlantSettings:
    """How the plant is simulated.

    Attributes:
        dt: integrator step [s]; the control period must be a whole multiple of it.
        integrator: rtdic's own ``"rk4"`` (default), ``"semi_implicit_euler"`` or ``"euler"``
            (every stage evaluated by the loop, the contact and friction laws included), or,
            with ``engine="mujoco"``, MuJoCo's own ``"mujoco_rk4"``,
            ``"mujoco_implicitfast"`` or ``"mujoco_euler"`` (the loop evaluates one forward
            pass per plant step, MuJoCo integrates; rtdic's wall, disturbance and joint
            friction are then held over each plant step).
        force_noise_std: standard deviation of the measured-force noise per axis [N].
        seed: seed of the noise generator, an integer from 0 to ``2**63 - 1``.
        max_velocity: a joint speed beyond which the run is declared diverged [rad/s].
        max_torque: a joint torque beyond which the run is declared diverged [N·m].
        backend: ``"auto"`` (compiled chain ABA where it applies, else Pinocchio),
            ``"compiled"`` (an error where it does not apply) or ``"python"`` (Pinocchio's
            dynamics and the loop's source uncompiled).
        joint_friction: ``"urdf"`` (default: the URDF's joint damping and Coulomb friction act
            on the plant, :mod:`rtdic.sim.friction`) or ``"none"`` (ignored).
        friction_velocity: the Coulomb regularisation velocity ``v_s`` [rad/s | m/s], or
            ``None`` (auto): the smallest ``v_s ≥`` :data:`FRICTION_VELOCITY_MIN` whose
            stiffness ``κ`` stays within :data:`STIFFNESS_SAFETY` of the integrator's limit.
        engine: ``"pinocchio"`` (default) or ``"mujoco"`` (:data:`ENGINES`; compiled, the loop
            calls MuJoCo's C functions, :mod:`rtdic.sim.mujoco_kernels`).
    """

    dt: float = 0.0005
    integrator: str = "rk4"
    force_noise_std: float = 0.0
    seed: int = 0
    max_velocity: float = 1e3
    max_torque: float = 1e6
    backend: Backend = "auto"
    joint_friction: str = "urdf"
    friction_velocity: float | None = None
    engine: str = "pinocchio"

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise ParameterError(f"unknown plant.engine {shown(self.engine)}; use {ENGINES}")
        if not self.dt > 0:
            raise ParameterError(f"plant.dt must be > 0 s, got {self.dt}")
        if self.integrator not in INTEGRATORS:
            raise ParameterError(f"unknown integrator {shown(self.integrator)}; use {INTEGRATORS}")
        if self.integrator.startswith("mujoco_") and self.engine != "mujoco":
            raise ParameterError(f"plant.integrator {self.integrator} is MuJoCo's own: it needs "
                                 "plant.engine: mujoco")
        if self.force_noise_std < 0:
            raise ParameterError("plant.force_noise_std must be >= 0")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not (
                0 <= seed <= MAX_SEED):
            raise ParameterError(f"plant.seed must be an integer from 0 to 2**63 - 1, got "
                                 f"{shown(seed)}")
        choose_backend(self.backend, "plant")  # an unknown name fails here
        if self.joint_friction not in JOINT_FRICTION:
            raise ParameterError(f"unknown plant.joint_friction {shown(self.joint_friction)}; use "
                                 f"{JOINT_FRICTION}")
        fv = self.friction_velocity
        if fv is not None and not (isinstance(fv, int | float) and math.isfinite(fv) and fv > 0):
            raise ParameterError(f"plant.friction_velocity must be a number > 0 rad/s (or auto), "
                                 f"got {shown(fv)}")


@dataclass(frozen=True)
class JointFriction:
    """The joint friction a plant applies (:mod:`rtdic.sim.friction`), and what it left out.

    Attributes:
        mode: ``"urdf"`` or ``"none"`` (:attr:`PlantSettings.joint_friction`).
        joints: the plant's joint names, one per velocity DOF.
        urdf_damping: the URDF's ``d`` per DOF [N·m·s/rad | N·s/m] (locked joints removed).
        urdf_coulomb: the URDF's ``F`` per DOF [N·m | N].
        velocity_scale: ``v_s`` [rad/s | m/s] (``None`` when there is no Coulomb term).
        velocity_source: ``"given"`` or ``"auto"``.
        stiffness: ``κ`` at the reference posture (0 when nothing is modelled).
    """

    mode: str
    joints: tuple[str, ...]
    urdf_damping: np.ndarray
    urdf_coulomb: np.ndarray
    velocity_scale: float | None
    velocity_source: str
    stiffness: float

    @property
    def in_urdf(self) -> bool:
        """Whether the URDF gives any joint damping or friction."""
        return bool(np.any(self.urdf_damping) or np.any(self.urdf_coulomb))

    @property
    def modelled(self) -> bool:
        """Whether the plant applies a friction torque."""
        return self.mode == "urdf" and self.in_urdf

    def describe(self) -> str:
        """One line for ``rtdic check`` and the run's header."""
        if not self.in_urdf:
            return "joint friction: none in the URDF"
        per_joint = ", ".join(
            f"{n} d={d:g} F={f:g}" for n, d, f in
            zip(self.joints, self.urdf_damping, self.urdf_coulomb, strict=True) if d or f)
        if not self.modelled:
            return (f"joint friction: IGNORED (plant.joint_friction: none); the URDF gives "
                    f"{per_joint}")
        vs = "" if self.velocity_scale is None else (
            f"; Coulomb F tanh(qdot/v_s), v_s = {self.velocity_scale:.3g} "
            f"({self.velocity_source})")
        return (f"joint friction modelled by the plant (tau_f = -d qdot - F tanh(qdot/v_s), "
                f"d [N m s/rad], F [N m]): {per_joint}{vs}; stiffness dt*lambda = "
                f"{self.stiffness:.3g}; the TDE controllers see it as unknown dynamics, the "
                f"model-based controller's nominal model leaves it out")

    def pack(self, out: np.ndarray) -> None:
        """Fill the loop's friction block ``(4, nv)``: ``d``, ``F``, ``v_s`` (if modelled)."""
        if self.modelled:
            out[0], out[1] = self.urdf_damping, self.urdf_coulomb
            out[2] = 1.0 if self.velocity_scale is None else self.velocity_scale

    def as_dict(self) -> dict[str, Any]:
        """The ``summary.json`` entry (``plant.joint_friction``)."""
        return {
            "mode": self.mode, "in_urdf": self.in_urdf, "modelled": self.modelled,
            "law": "tau_f = -d*qdot - F*tanh(qdot/v_s)",
            "joints": {n: {"damping": float(d), "coulomb": float(f)} for n, d, f in
                       zip(self.joints, self.urdf_damping, self.urdf_coulomb, strict=True)},
            "friction_velocity": self.velocity_scale,
            "friction_velocity_source": self.velocity_source,
            "stiffness_dt_lambda": self.stiffness,
            "nominal_model_includes_friction": False,
        }


def joint_friction(robot: Robot, settings: PlantSettings) -> JointFriction:
    """What the plant of ``robot`` applies under ``settings`` (and its ``v_s`` if auto).

    Raises:
        ParameterError: the modelled friction is too stiff for ``dt`` and the integrator
            (``κ`` above :data:`STIFFNESS_SAFETY` of :data:`~rtdic.sim.friction.STABILITY_LIMIT`
            at ``robot.q_neutral``), with the remedies.
    """
    model = robot.model
    names = tuple(model.names[i] for i in range(1, model.njoints) for _ in range(model.nvs[i]))
    d, f = np.array(model.damping, float), np.array(model.friction, float)
    if np.any(d < 0) or np.any(f < 0) or not np.all(np.isfinite(d + f)):
        raise ParameterError(f"{robot.name}: joint damping and friction must be finite and "
                             f">= 0, the URDF gives damping {d.tolist()}, friction {f.tolist()}")
    base = JointFriction(settings.joint_friction, names, d, f, None, "none", 0.0)
    if not base.modelled:
        return base
    M = pin.crba(model, robot.model.createData(), robot.q_neutral)
    with np.errstate(all="ignore"):
        try:
            inv_mass = np.linalg.inv(np.triu(M) + np.triu(M, 1).T)
        except np.linalg.LinAlgError:
            inv_mass = np.full_like(M, np.nan)
    if not np.all(np.isfinite(inv_mass)):  # absurd masses or inertias: no stiffness to speak of
        raise ParameterError(f"{robot.name}: the plant's joint-space inertia M(q) at the "
                             "reference posture is singular or overflows; check the URDF's "
                             "masses and inertias (and plant.mass_scale, plant.payload)")
    dt, limit = settings.dt, STIFFNESS_SAFETY * STABILITY_LIMIT[settings.integrator]

    def kappa(vs: float) -> float:
        return friction_stiffness(inv_mass, d, f, vs, dt)

    vs: float | None = None
    source = "none"
    if np.any(f):
        source = "given" if settings.friction_velocity is not None else "auto"
        if settings.friction_velocity is not None:
            vs = float(settings.friction_velocity)
        elif kappa(FRICTION_VELOCITY_MIN) <= limit:
            vs = FRICTION_VELOCITY_MIN
        elif kappa(math.inf) < limit:  # bisect log(v_s): κ decreases with v_s
            lo, hi = math.log(FRICTION_VELOCITY_MIN), math.log(FRICTION_VELOCITY_MIN)
            while kappa(math.exp(hi)) > limit:
                hi += 1.0
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if kappa(math.exp(mid)) > limit else (lo, mid)
            vs = math.exp(hi)
    k = kappa(math.inf if vs is None else vs)  # κ of the damping alone without a v_s
    if k > limit or (vs is None and np.any(f)):
        damping_only = kappa(math.inf)
        raise ParameterError(
            f"{robot.name}: the URDF's joint friction is too stiff for plant.dt = {dt:g} s with "
            f"{settings.integrator}: dt*lambda_max(M^-1 diag(d + F/v_s)) = "
            f"{k:.3g} at the reference posture, above "
            f"{limit:.3g} ({STIFFNESS_SAFETY:g} x the integrator's stability limit "
            f"{STABILITY_LIMIT[settings.integrator]:g}); the damping alone gives "
            f"{damping_only:.3g}. Use plant.dt <= {dt * limit / k:.2g} s"
            + (", a larger plant.friction_velocity (or auto)" if damping_only < limit else "")
            + ", or plant.joint_friction: none (the run then ignores the URDF's friction)")
    return JointFriction(settings.joint_friction, names, d, f, vs, source, k)


class Plant:
    """The simulated robot, its environment and disturbance, and its engine.

    Args:
        robot: the *true* robot.
        settings: integration settings (and the backend).
        environment: contact model.
        disturbance: ``d_x(t)``.

    Raises:
        BackendError: for ``backend="compiled"`` on a robot the chain ABA does not model
            (a spherical, planar or free-flyer joint).
        ParameterError: the URDF's joint friction is too stiff for the integrator
            (:func:`joint_friction`).
    """

    def __init__(
        self, robot: Robot, settings: PlantSettings, environment: Environment,
        disturbance: Disturbance,
    ):
        self.robot = robot
        self.settings = settings
        self.environment = environment
        self.disturbance = disturbance
        self.contact: ContactParams = environment_params(environment, robot.task)
        chain, obstacle = None, None
        scene = environment if isinstance(environment, Scene) else None
        if settings.engine != "mujoco":
            if scene is not None:
                raise ParameterError("environment type scene (geometric contact) needs "
                                     "plant.engine: mujoco; the pinocchio engine simulates "
                                     "only force-law environments (spring_wall, plane_wall)")
            try:
                chain = ChainModel.from_robot(robot)
            except RtdicError as e:
                obstacle = str(e)
        self.backend: BackendChoice = choose_backend(settings.backend, "plant", obstacle)
        if obstacle is not None and self.backend.requested == "auto":
            self.backend = BackendChoice("auto", "python", f"{PYTHON_LOOP_COST}: {obstacle}")
        #: Where each velocity coordinate sits in ``q`` (:func:`~rtdic.sim.chain.joint_layout`).
        self.dofs: np.ndarray = joint_layout(robot.model)
        self.chain = chain if self.backend.used == "compiled" else None
        #: The joint friction the plant applies (or ignores), see :func:`joint_friction`.
        self.friction: JointFriction = joint_friction(robot, settings)
        #: The python loop's engine object (:mod:`rtdic.sim.engine`'s interface).
        self.engine: Any = (MujocoEngine(robot, scene, settings.integrator, settings.dt)
                            if settings.engine == "mujoco"
                            else PinocchioEngine(robot.model, robot.frame_id))
        notes = getattr(self.engine, "notes", [])
        why = ("requested" if settings.engine == "mujoco" else
               "default" + ("" if self.chain is None else ": its compiled chain ABA"))
        #: Which engine runs the plant, and why (``summary.json``'s ``backend.engine``).
        self.engine_info: dict[str, str] = {
            "requested": settings.engine, "used": settings.engine,
            "reason": why + ("; " + "; ".join(notes) if notes else "")}

    def engine_buffers(self) -> tuple[object, np.ndarray, np.ndarray]:
        """``(engine, EW, EI)`` for the loop.

        Compiled: ``0`` and the chain's buffers, or MuJoCo's compiled engine
        (:meth:`~rtdic.sim.mujoco_engine.MujocoEngine.compiled_engine`); python: the engine
        object.
        """
        if self.chain is not None:
            frame = self.robot.model.frames[self.robot.frame_id]
            EW, EI = pack_chain(self.chain, np.asarray(frame.placement.rotation))
            return 0, EW, EI
        if self.backend.used == "compiled":
            return self.engine.compiled_engine()
        if hasattr(self.engine, "reset_contact"):  # a run starts without a contact state
            self.engine.reset_contact()
        return self.engine, np.zeros(1), np.zeros(1, dtype=np.int64)
