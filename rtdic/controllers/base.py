"""What every controller shares: the driving interface, timing checks, the null-space term.

A controller is built from a :class:`~rtdic.model.robot.Robot` (its *model* of the robot, which need
not be the plant) and its parameters, then driven by any plant::

    ctrl.reset(q, v)
    tau = ctrl.step(t, q, v, f_e, ref)    # every ctrl.period seconds, t = t0 + k·period

``f_e`` is the measured interaction force in task coordinates and ``ref`` a
:class:`~rtdic.model.task_space.Reference`. A controller keeps its own history and never sees the
plant's true state or acceleration. After each step, :attr:`Controller.signals` is a typed
record of that step's internal signals (views of the controller's state, current on every
backend); :attr:`Controller.backend` says which backend runs the law and why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rtdic.controllers.signals import ImpedanceSignals, TdeSignals
from rtdic.errors import DimensionError, ParameterError, RtdicError
from rtdic.jit.backend import BackendChoice
from rtdic.model.robot import Robot
from rtdic.model.task_space import Reference
from rtdic.validation import as_vector


@dataclass(frozen=True)
class NullSpaceGains:
    """Joint-space posture stiffness and damping projected into the task's null space.

    Attributes:
        stiffness: posture stiffness per joint [N·m/rad].
        damping: joint damping per joint [N·m·s/rad].
        posture: target posture ``(nq,)``; ``None`` holds the configuration given to ``reset``.
    """

    stiffness: np.ndarray
    damping: np.ndarray
    posture: np.ndarray | None = None

    @classmethod
    def create(
        cls, robot: Robot, stiffness: object = 10.0, damping: object = 2.0,
        posture: object | None = None,
    ) -> NullSpaceGains:
        """Validated gains; scalars broadcast to every joint."""
        k = as_vector(stiffness, robot.nv, "nullspace.stiffness")
        d = as_vector(damping, robot.nv, "nullspace.damping")
        if np.any(k < 0) or np.any(d < 0):
            raise ParameterError("nullspace stiffness and damping must be >= 0")
        p = None if posture is None else as_vector(posture, robot.nq, "nullspace.posture")
        return cls(stiffness=k, damping=d, posture=p)


class Controller:
    """Base class: timing, references, the null-space posture and the backend record.

    Args:
        robot: the controller's model of the robot.
        period: sampling period [s].
        nullspace: null-space gains (used only when the task is redundant); ``None`` uses
            :meth:`NullSpaceGains.create` defaults for redundant robots.
        name: a label for logs.
    """

    #: The ``type`` of experiment files that builds this controller.
    type_name = "base"

    def __init__(
        self, robot: Robot, period: float, nullspace: NullSpaceGains | None = None,
        name: str | None = None,
    ):
        self.robot = robot
        self.period = float(period)
        self.name = name or self.type_name
        self.dim = robot.task.dim
        self._mshape = (self.dim,)
        self.nullspace = nullspace
        if robot.is_redundant and nullspace is None:
            self.nullspace = NullSpaceGains.create(robot)
        self._k = -1
        self._plain_joints = robot.nq == robot.nv  # q ⊖ q_n = q − q_n for 1-DoF joints
        self._t0 = 0.0
        self._posture = robot.q_neutral
        self._redundant = robot.is_redundant and self.nullspace is not None
        self._pose_task = robot.task.orientation  # a pose reference must carry a rotation
        self._perr = np.zeros(robot.nv)  # q_n ⊖ q of the last step (redundant tasks)
        self._backend = BackendChoice("python", "python", "base class")

    @property
    def signals(self) -> TdeSignals | ImpedanceSignals:
        """Internal signals of the last step (views of the controller's state, always current)."""
        raise NotImplementedError

    @property
    def backend(self) -> BackendChoice:
        """Which backend runs :meth:`step`, and why."""
        return self._backend

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Forget all history; the next :meth:`step` is sample 0."""
        self.robot.check_state(q, v)
        self._k = -1
        ns = self.nullspace
        self._posture = np.array(q, float) if ns is None or ns.posture is None else ns.posture

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """Joint torques ``τ`` [N·m] for this sample, held until the next one."""
        raise NotImplementedError

    def _check_inputs(self, f_e: np.ndarray, ref: Reference) -> None:
        """Shape checks of the measured force and the reference (cheap: the hot path)."""
        shape = self._mshape
        try:
            ok = f_e.shape == ref.x.shape == ref.xdot.shape == ref.xddot.shape == shape
        except AttributeError:
            ok = False
        if ok:
            return
        for name, a in (("f_e", f_e), ("ref.x", ref.x), ("ref.xdot", ref.xdot),
                        ("ref.xddot", ref.xddot)):
            if np.shape(a) != shape:
                raise DimensionError(name, shape, np.shape(a))

    def _tick(self, t: float) -> None:
        """Advance the sample counter; raise when ``t`` is not on the sampling grid."""
        if self._k < 0:
            self._t0 = t
        elif abs(t - (self._t0 + (self._k + 1) * self.period)) > 1e-6 * self.period + 1e-12:
            raise RtdicError(
                f"{self.name}: step called at t = {t:.9g} s, expected "
                f"{self._t0 + (self._k + 1) * self.period:.9g} s (period {self.period} s); "
                "call step once per period, without skipping samples"
            )
        self._k += 1

    def _posture_error(self, q: np.ndarray, out: np.ndarray) -> None:
        """``q_n ⊖ q`` into ``out`` [rad | m] (the null-space posture error, tangent space)."""
        if self._plain_joints:
            np.subtract(self._posture, q, out=out)
        else:
            out[:] = pin.difference(self.robot.model, q, self._posture)
