"""Robot: a fixed-base Pinocchio model, an end-effector frame and a task space.

One ``Robot`` holds one ``pin.Model`` and one reused ``pin.Data``. Its methods are the *state*
queries every other part of rtdic needs: task kinematics (cheap, one Pinocchio call) for the
TDE controllers, and the analytical Cartesian model (eq. 5–7, :mod:`rtdic.model.cartesian`) for the
model-based baseline and for checks.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rtdic.errors import DimensionError, FrameError, RtdicError, UrdfError, shown
from rtdic.jit import Backend
from rtdic.model.cartesian import CartesianModel, cartesian_model, jacobian6
from rtdic.model.examples import (
    EXAMPLE_DEFAULTS,
    ExampleDefaults,
    default_ee_frame,
    example_files,
)
from rtdic.model.task_space import TaskSpace, TaskSpec
from rtdic.model.urdf_check import validate_urdf_string
from rtdic.model.urdf_text import read_urdf
from rtdic.validation import as_real_array, check_finite, real_numbers


class TaskKinematics(NamedTuple):
    """Task-space kinematics at one state.

    Attributes:
        placement: end-effector frame placement in the world (a copy).
        x: task coordinates, shape ``(m,)`` (see :meth:`TaskSpace.coordinates`).
        xdot: task velocity ``J v``, shape ``(m,)``.
        J: task Jacobian ``(m, nv)`` (``LOCAL_WORLD_ALIGNED`` rows).
    """

    placement: pin.SE3
    x: np.ndarray
    xdot: np.ndarray
    J: np.ndarray


@dataclass
class _Source:
    """Where a model came from, so that a plant can be rebuilt from an edited URDF."""

    urdf_xml: str
    path: str
    package_dirs: list[str] = field(default_factory=list)
    locked_joints: tuple[str, ...] = ()
    example: str | None = None
    q_reference: np.ndarray | None = None


MAX_DOF = 100
"""Most degrees of freedom of a robot. Pinocchio's ``Data`` allocates four ``nv³`` tensors of
second derivatives (``d2tau_dqdq`` …): 32 MB and 0.04 s at ``nv = 100``, 1.8 GB and 1.9 s at
300, 32 GB at 1000. Links joined by fixed joints are not degrees of freedom: loading stays
linear in links (:data:`~rtdic.model.urdf_check.MAX_URDF_LINKS`)."""

NO_VELOCITY = object()
"""The default of :meth:`Robot.check_state`'s ``v``: check ``q`` alone."""


class Robot:
    """A fixed-base manipulator with a chosen end-effector frame and task space.

    Args:
        model: a fixed-base Pinocchio model (it is not copied; do not share it).
        ee_frame: name of the end-effector frame.
        task: task specification (see :meth:`TaskSpace.from_spec`).
        q_neutral: a reference configuration (posture), defaults to ``pin.neutral``.
        cond_limit: largest accepted condition number of ``J M⁻¹ Jᵀ`` in
            :meth:`cartesian_model`; beyond it :class:`~rtdic.errors.SingularityError` is raised.

    Raises:
        FrameError: if ``ee_frame`` is not a frame of ``model``.
        TaskSpaceError: for an unknown task.
        RtdicError: if the model has more task coordinates than joints or a floating base.
    """

    def __init__(
        self,
        model: pin.Model,
        ee_frame: str,
        task: TaskSpec | TaskSpace,
        *,
        q_neutral: np.ndarray | None = None,
        cond_limit: float = 1e8,
        name: str | None = None,
        source: _Source | None = None,
    ):
        if model.nv > MAX_DOF:  # before createData, which would take minutes and gigabytes
            raise RtdicError(
                f"{name or model.name}: {model.nv} degrees of freedom; rtdic handles at most "
                f"{MAX_DOF}: Pinocchio's Data holds nv x nv x nv second-derivative tensors "
                f"(32 nv^3 bytes: {32 * model.nv**3 / 1e9:.3g} GB here) and takes time to match; "
                "lock joints (lock_joints) or make them fixed in the URDF")
        self.model = model
        self.data = model.createData()
        self.task = TaskSpace.from_spec(task)
        self.name = name or model.name
        self.source = source
        #: Facts about the URDF a user must know (accepted oddities), set by :meth:`from_source`.
        self.notes: tuple[str, ...] = ()
        self.cond_limit = float(cond_limit)
        if not (ee_frame and model.existFrame(ee_frame)):
            raise FrameError(ee_frame, self.frame_names)
        # a URDF may give a link and the fixed joint above it one name (Z1's gripperStator);
        # Pinocchio then refuses an untyped lookup: take the link
        ids = [i for i, f in enumerate(model.frames) if f.name == ee_frame]
        bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
        self.frame_id = (bodies or ids)[0]
        self.ee_frame = ee_frame
        if model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer":
            raise RtdicError(f"{self.name}: floating-base models are not supported (fixed base)")
        if self.task.dim > model.nv:
            raise RtdicError(
                f"{self.name}: task {list(self.task.names)} has {self.task.dim} coordinates but "
                f"the robot has only {model.nv} joints; choose fewer task axes"
            )
        q0 = pin.neutral(model) if q_neutral is None else np.array(q_neutral, dtype=float)
        self.q_neutral = self._checked("q_neutral", q0, model.nq)
        self.q_neutral.flags.writeable = False
        self._rows = self.task.rows

    # ----------------------------------------------------------------------------- loading
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        ee_frame: str,
        task: TaskSpec | TaskSpace,
        gravity: Sequence[float] | None = None,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        *,
        lock_joints: Sequence[str] = (),
        q_neutral: np.ndarray | None = None,
        cond_limit: float = 1e8,
    ) -> Robot:
        """Load a fixed-base robot from a URDF file.

        The file is validated first (:func:`rtdic.model.urdf_check.validate_urdf_string`) so that a
        malformed file fails with its real reason instead of Pinocchio's generic error.

        Args:
            path: URDF file.
            ee_frame: end-effector frame name (a link or a fixed joint of the URDF).
            task: ``["x", "y"]``-style axis list, ``"position"`` or ``"pose"``.
            gravity: gravity vector in the world ``[m/s²]``; ``None`` keeps ``[0, 0, -9.81]``.
            package_dirs: folders where ``package://`` mesh paths resolve (visuals only).
            lock_joints: joints to lock at ``q_neutral`` (e.g. gripper fingers).
            q_neutral: reference configuration of the full model (before locking).
            cond_limit: see :class:`Robot`.
        """
        path = Path(path)
        xml = read_urdf(path)
        source = _Source(
            urdf_xml=xml,
            path=str(path),
            package_dirs=[str(p) for p in (package_dirs or [path.parent])],
            locked_joints=tuple(lock_joints),
            q_reference=None if q_neutral is None else np.asarray(q_neutral, dtype=float),
        )
        return cls.from_source(source, ee_frame, task, gravity=gravity, cond_limit=cond_limit)

    @classmethod
    def from_source(
        cls,
        source: _Source,
        ee_frame: str,
        task: TaskSpec | TaskSpace,
        *,
        gravity: Sequence[float] | None = None,
        q_neutral: np.ndarray | None = None,
        cond_limit: float = 1e8,
    ) -> Robot:
        """Build a robot from URDF text (used for plants rebuilt from an edited URDF)."""
        notes = validate_urdf_string(source.urdf_xml, source.path, locked=source.locked_joints)
        full = _build_model(source.urdf_xml, source.path)
        if gravity is not None:
            g = real_numbers(gravity, "gravity")
            if g.shape != (3,):
                raise DimensionError("gravity", (3,), g.shape)
            check_finite(g, "gravity")
            full.gravity.linear = g
        if q_neutral is None:
            q_neutral = source.q_reference
        q_full = pin.neutral(full) if q_neutral is None else np.asarray(q_neutral, dtype=float)
        if q_full.shape != (full.nq,):
            raise DimensionError("q_neutral", (full.nq,), q_full.shape)
        model, q0 = full, q_full
        if source.locked_joints:
            ids = []
            for jn in source.locked_joints:
                if not full.existJointName(jn):
                    names = [n for n in full.names][1:]
                    raise RtdicError(f"cannot lock unknown joint {shown(jn)}; joints are: {names}")
                ids.append(full.getJointId(jn))
            try:
                model = pin.buildReducedModel(full, ids, q_full)
            except (ValueError, RuntimeError) as e:
                raise RtdicError(
                    f"{source.path}: Pinocchio cannot lock joints {list(source.locked_joints)}: "
                    f"{e}"
                ) from e
            keep = [full.getJointId(n) for n in model.names[1:]]
            q0 = np.concatenate(
                [q_full[full.idx_qs[j] : full.idx_qs[j] + full.nqs[j]] for j in keep]
            )
        if ee_frame is None:
            ee_frame = default_ee_frame(model)
        robot = cls(
            model, ee_frame, task, q_neutral=q0, cond_limit=cond_limit, source=source,
            name=source.example or model.name,
        )
        robot.notes = tuple(notes)
        return robot

    @classmethod
    def from_example(
        cls,
        name: str,
        ee_frame: str | None = None,
        task: TaskSpec | TaskSpace = "pose",
        gravity: Sequence[float] | None = None,
        *,
        lock_joints: Sequence[str] | None = None,
        cond_limit: float = 1e8,
    ) -> Robot:
        """Load a fixed-base arm shipped by example-robot-data (no download).

        Args:
            name: loader name, e.g. ``"ur5"``, ``"panda"``, ``"kinova"``.
            ee_frame: end-effector frame; ``None`` uses :data:`EXAMPLE_DEFAULTS` or, for a
                serial chain, the last frame of the chain (a tree raises ``FrameError``).
            task: task specification.
            gravity: world gravity ``[m/s²]``; ``None`` keeps ``[0, 0, -9.81]``.
            lock_joints: joints to lock at the reference posture; ``None`` uses the defaults
                of :data:`EXAMPLE_DEFAULTS` (Panda's fingers, Z1's gripper, ...).
            cond_limit: see :class:`Robot`.
        """
        try:
            from example_robot_data.robots_loader import ROBOTS
        except ImportError as e:  # pragma: no cover - a dependency of the package
            raise RtdicError("example-robot-data-loaders is not installed") from e
        if name not in ROBOTS:
            raise RtdicError(f"unknown example robot {shown(name)}; available: {sorted(ROBOTS)}")
        loader_cls = ROBOTS[name]
        if name == "ur3" and loader_cls.__name__ == "UR5Loader":
            # example-robot-data registers "ur3" with the UR5 loader; take the UR3 one
            from example_robot_data.robots_loader import UR3Loader

            loader_cls = UR3Loader
        defaults = EXAMPLE_DEFAULTS.get(name, ExampleDefaults(None))
        if getattr(loader_cls, "free_flyer", False) and not defaults.fixed_base:
            raise RtdicError(f"example robot {shown(name)} has a floating base; rtdic needs "
                             "fixed base")
        if not getattr(loader_cls, "urdf_filename", ""):
            raise RtdicError(f"example robot {shown(name)} has no URDF (SDF only)")
        df_path, model_path, q_srdf = example_files(loader_cls)
        if defaults.posture is not None:
            q_reference = np.asarray(defaults.posture, float)
        else:
            q_reference = q_srdf
            if defaults.fixed_base:  # drop the loader's free-flyer coordinates
                q_reference = q_reference[7:]
        source = _Source(
            urdf_xml=read_urdf(df_path),
            path=os.path.normpath(df_path),
            package_dirs=[os.path.normpath(os.path.join(model_path, "../.."))],
            locked_joints=tuple(defaults.lock_joints if lock_joints is None else lock_joints),
            example=name,
            q_reference=q_reference,
        )
        default_frame = defaults.ee_frame
        return cls.from_source(
            source, ee_frame or default_frame, task, gravity=gravity,  # type: ignore[arg-type]
            cond_limit=cond_limit,
        )

    # ----------------------------------------------------------------------------- queries
    @property
    def nq(self) -> int:
        """Size of the configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of joint velocities (degrees of freedom)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """The names of the model's joints, in the order of ``v`` (one per DoF for 1-DoF joints)."""
        return [self.model.names[j] for j in range(1, self.model.njoints)]

    @property
    def frame_names(self) -> list[str]:
        """Names of all frames of the model."""
        return [f.name for f in self.model.frames]

    @property
    def is_redundant(self) -> bool:
        """True when the task has fewer coordinates than the robot has joints."""
        return self.task.dim < self.nv

    def check_state(self, q: np.ndarray, v: object = NO_VELOCITY) -> None:
        """Raise unless ``q`` (and ``v``, when given) are finite real vectors of the model's sizes.

        ``v=None`` is a bad velocity, not an absent one: leave ``v`` out to check ``q`` alone.

        Raises:
            DimensionError: for a wrong length.
            ParameterError: for values that are not real numbers (``None``, strings, objects),
                or not finite.
        """
        self._checked("q", q, self.nq)
        if v is not NO_VELOCITY:
            self._checked("v", v, self.nv)

    @staticmethod
    def _checked(name: str, a: object, n: int) -> np.ndarray:
        arr = as_real_array(a, (n,), name)
        check_finite(arr, name)
        return arr

    def placement(self, q: np.ndarray) -> pin.SE3:
        """End-effector placement in the world at ``q`` (a copy)."""
        self.check_state(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.frame_id].copy()

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> TaskKinematics:
        """Task coordinates, task velocity and task Jacobian: one Pinocchio call.

        Raises:
            DimensionError: for a wrong-length ``q`` or ``v``.
            ParameterError: for ``q`` or ``v`` not real or not finite.
        """
        if not (type(q) is np.ndarray and type(v) is np.ndarray and q.dtype == np.float64
                and v.dtype == np.float64 and q.shape == (self.model.nq,)
                and v.shape == (self.model.nv,) and math.isfinite(q @ q + v @ v)):
            q, v = self._checked("q", q, self.nq), self._checked("v", v, self.nv)
        J6 = jacobian6(pin.computeFrameJacobian(
            self.model, self.data, q, self.frame_id, pin.LOCAL_WORLD_ALIGNED
        ))
        J = J6[self._rows]
        placement = self.data.oMf[self.frame_id].copy()
        return TaskKinematics(placement, self.task.coordinates(placement), J @ v, J)

    def cartesian_model(
        self, q: np.ndarray, v: np.ndarray, backend: Backend = "auto"
    ) -> CartesianModel:
        """The analytical Cartesian model at ``(q, v)`` (eq. 5–7); see :mod:`rtdic.model.cartesian`.

        Raises:
            DimensionError: for a wrong-length ``q`` or ``v``.
            SingularityError: when ``cond(J M⁻¹ Jᵀ)`` exceeds :attr:`cond_limit`.
        """
        return cartesian_model(self, q, v, backend)

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, ee_frame={self.ee_frame!r}, "
            f"task={self.task.spec()!r})"
        )


def _build_model(xml: str, path: str) -> pin.Model:
    """Pinocchio model from URDF text; Pinocchio's vague errors become :class:`UrdfError`."""
    try:
        return pin.buildModelFromXML(xml)
    except (ValueError, RuntimeError) as e:
        raise UrdfError(path, f"Pinocchio could not build a model from it: {e}") from e


