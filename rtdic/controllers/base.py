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

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from rtdic.controllers.nullspace import NullSpaceGains
from rtdic.controllers.signals import ImpedanceSignals, TdeSignals
from rtdic.errors import (
    NumericalError,
    ParameterError,
    RtdicError,
    TaskSpaceError,
    shown,
)
from rtdic.jit import Kernel, choose_backend
from rtdic.jit.backend import BackendChoice
from rtdic.law.guard import BAD_INPUT, BAD_SHAPE, OK
from rtdic.model.robot import Robot
from rtdic.model.task_space import Reference
from rtdic.validation import INPUT_LIMIT, as_real_array, as_rotation, check_finite

_F64 = np.dtype(np.float64)


def _writable(a: np.ndarray) -> np.ndarray:
    """``a``, or a copy of it when it is read-only (a compiled law takes writable arrays)."""
    return a if a.flags.writeable else a.copy()


class LawBuffers(NamedTuple):
    """The law's state and what a loop that runs the law itself needs (:mod:`rtdic.sim.fused`).

    Attributes:
        W, iw, meta: the buffers the law's step advances (``meta`` empty for a law without).
        posture: the null-space posture ``q_n`` of the last :meth:`reset`.
        redundant: whether the null-space term runs.
        R_d_fixed: the identity for position tasks (their reference orientation is unused),
            ``None`` for pose tasks (the reference's own).
    """

    W: np.ndarray
    iw: np.ndarray
    meta: np.ndarray
    posture: np.ndarray
    redundant: bool
    R_d_fixed: np.ndarray | None


class Controller:
    """Base class: timing, references, the null-space posture and the backend record.

    Args:
        robot: the controller's model of the robot.
        period: sampling period [s].
        nullspace: null-space gains (used only when the task is redundant); ``None`` scales
            them from the model at its reference posture (:meth:`NullSpaceGains.auto`);
            :meth:`NullSpaceGains.off` turns the term off.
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
            self.nullspace = NullSpaceGains.auto(robot, robot.q_neutral, period)
        self._k = -1
        self._plain_joints = robot.nq == robot.nv  # q ⊖ q_n = q − q_n for 1-DoF joints
        self._t0 = 0.0
        self._posture = robot.q_neutral
        self._redundant = robot.is_redundant and self.nullspace is not None
        self._pose_task = robot.task.orientation  # a pose reference must carry a rotation
        self._perr = np.zeros(robot.nv)  # q_n ⊖ q of the last step (redundant tasks)
        self._backend = BackendChoice("python", "python", "base class")
        self._t_tol = 1e-6 * self.period + 1e-12  # |t − (t0 + k·period)| accepted
        self._t_next = math.nan  # t0 + k·period of the next sample (none before the first)
        self._qshape, self._vshape = (robot.nq,), (robot.nv,)
        self._eye3 = np.eye(3)
        #: Whether :meth:`_compute` checks the input lengths itself (the compiled laws do;
        #: a subclass's Python law, or the python backend, gets every input checked first).
        self._law_checks_shapes = False

    def _use_kernel(self, law_kernel: Kernel, backend: object) -> None:
        """Run the law as ``law_kernel`` on the chosen backend (the one switch of every law).

        Records the :class:`BackendChoice`; the python backend calls the plain function, the
        compiled one swaps its dispatcher in on the first step (compiled or loaded then, not at
        construction), and the compiled law checks the input lengths itself.
        """
        self._backend = choose_backend(backend, f"controller {self.name!r}")
        self._kernel = law_kernel
        self._law_checks_shapes = self._backend.used == "compiled"
        self._step_fn: Callable[..., Any] = (law_kernel.python if self._backend.used == "python"
                                             else self._first_compiled_step)

    def _first_compiled_step(self, *args: object) -> Any:
        """Swap in the compiled kernel (compiled or loaded now, not at construction)."""
        self._step_fn = self._kernel.dispatcher
        return self._step_fn(*args)

    #: The fused closed loop of :mod:`rtdic.sim.fused` that can run this class's law in place
    #: of :meth:`step` (``None``: none; see :meth:`fused_law`).
    FUSED_LAW: str | None = None

    def fused_law(self) -> str | None:
        """Which fused closed loop may run this controller's law instead of :meth:`step`.

        ``FUSED_LAW`` of the class that declares it, when the law runs compiled and no subclass
        changed how a step is computed (a subclass's own law must run through :meth:`step`);
        else ``None``. What :func:`rtdic.sim.loop.simulate` asks before fusing a run.
        """
        if self.FUSED_LAW is None or self._backend.used != "compiled":
            return None
        cls = type(self)
        owner = next(c for c in cls.__mro__ if "FUSED_LAW" in vars(c))
        unchanged = (cls.step is Controller.step and cls._advance is Controller._advance
                     and cls._compute is owner._compute)  # type: ignore[attr-defined]
        return self.FUSED_LAW if unchanged else None

    def law_buffers(self) -> LawBuffers:
        """The law's buffers, for a loop that runs the law itself (see :meth:`fused_law`)."""
        raise NotImplementedError(f"{type(self).__name__} has no fused law")

    @property
    def signals(self) -> TdeSignals | ImpedanceSignals:
        """Internal signals of the last step (views of the controller's state, always current)."""
        raise NotImplementedError

    @property
    def backend(self) -> BackendChoice:
        """Which backend runs :meth:`step`, and why."""
        return self._backend

    def applied_torque(self, q: np.ndarray, tau: np.ndarray) -> None:
        """The robot got ``tau`` [N·m] instead of the last step's torque (a limit acted).

        A law that remembers what it commanded (TDE, eq. 18) takes the applied torque into
        its history; the others ignore it (this default).
        """

    def run_info(self) -> dict[str, object]:
        """What a run log's ``info`` records of this controller beyond its backend (``{}``)."""
        return {}

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Forget all history; the next :meth:`step` is sample 0.

        Raises:
            ParameterError: ``q`` or ``v`` missing, not real or not finite.
            DimensionError: a wrong length.
        """
        if q is None or v is None:
            raise ParameterError(f"{self.name}: reset needs both q and v")
        self.robot.check_state(q, v)
        self._k = -1
        self._t_next = math.nan
        ns = self.nullspace
        self._posture = np.array(q, float) if ns is None or ns.posture is None else ns.posture

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> np.ndarray:
        """Joint torques ``τ`` [N·m] for this sample, held until the next one.

        The inputs are checked at this boundary, the same way for every controller: ``t`` a
        finite real on the sampling grid (``t0 + k·period``, ``t0`` the first sample's); ``q``,
        ``v`` and ``f_e`` arrays (lists and tuples are converted) of the robot's and the
        task's sizes, of real numbers, finite; ``ref`` a :class:`Reference` of the task's size
        (with a 3×3 rotation for pose tasks). A rejected call changes nothing: the next valid
        sample is accepted as if the bad one had never been made.

        Raises:
            ParameterError: ``t`` off the grid or not a finite real; an input not real, not
                finite (naming it and the entry), or ``ref`` not a :class:`Reference`.
            DimensionError: an input of the wrong shape, naming it.
            NumericalError: finite inputs so large that the torques overflow (state kept).
        """
        if self._law_checks_shapes and type(ref) is Reference:
            # the fast path: what the law cannot check itself (types, dtypes, ranks, the time);
            # the law checks the lengths and the values, and refuses before touching its state
            x, xdot, xddot, R_d = ref
            try:
                fast = (type(t) is float and -self._t_tol <= t - self._t_next <= self._t_tol
                        and q.dtype is _F64 and v.dtype is _F64 and f_e.dtype is _F64
                        and x.dtype is _F64 and xdot.dtype is _F64 and xddot.dtype is _F64
                        and q.ndim == 1 and v.ndim == 1 and f_e.ndim == 1 and x.ndim == 1
                        and xdot.ndim == 1 and xddot.ndim == 1
                        and (R_d is None or R_d.dtype is _F64 and R_d.ndim == 2))
            except AttributeError:  # not an array: a list, a tuple, None, ...
                fast = False
            if fast:
                try:
                    return self._advance(t, q, v, f_e, x, xdot, xddot, R_d)
                except RtdicError:
                    raise
                except (TypeError, ValueError):
                    pass  # refused by Pinocchio or the kernel's signature: the slow path says why
        t, q, v, f_e, ref = self._checked_inputs(t, q, v, f_e, ref)
        x, xdot, xddot, R_d = ref
        return self._advance(t, q, v, f_e, x, xdot, xddot, R_d)

    def _advance(
        self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, x: np.ndarray,
        xdot: np.ndarray, xddot: np.ndarray, R_d: np.ndarray | None,
    ) -> np.ndarray:
        """:meth:`step` after its checks: run the law, raise what it refuses, count the sample."""
        if R_d is None or not self._pose_task:
            if self._pose_task:
                raise TaskSpaceError("a 'pose' task needs a reference with a rotation")
            R_d = self._eye3
        tau = np.empty(self._vshape)
        status = self._compute(q, v, f_e, x, xdot, xddot, R_d, tau)
        if status != OK:
            self._reject(status, q, v, f_e, Reference(x, xdot, xddot, R_d))
        k = self._k + 1
        if k == 0:
            self._t0 = t
        self._k = k
        self._t_next = self._t0 + (k + 1) * self.period
        return tau

    def _compute(
        self, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, x: np.ndarray, xdot: np.ndarray,
        xddot: np.ndarray, R_d: np.ndarray, tau: np.ndarray,
    ) -> int:
        """Run the law on checked inputs into ``tau``; a :mod:`rtdic.law.guard` status."""
        raise NotImplementedError

    def _samples_done(self, k: int, t0: float) -> None:
        """Record that samples ``0 … k`` (the first at ``t0``) were run outside :meth:`step`.

        For a closed loop that ran this controller's law itself (:mod:`rtdic.sim.fused`):
        the next :meth:`step` is then sample ``k + 1``, on the same grid.
        """
        if k < 0:
            return
        self._t0, self._k = t0, k
        self._t_next = t0 + (k + 1) * self.period

    def _checked_inputs(
        self, t: object, q: object, v: object, f_e: object, ref: object
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, Reference]:
        """The slow path of :meth:`step`: convert what can be, raise a typed error otherwise."""
        if isinstance(t, bool) or not isinstance(t, int | float | np.integer | np.floating):
            raise ParameterError(
                f"{self.name}: t must be a real number [s], got {type(t).__name__} {shown(t)}"
            )
        t = float(t)
        if not math.isfinite(t):
            raise ParameterError(f"{self.name}: t must be finite, got {t}")
        if self._k >= 0:
            expected = self._t_next
            if abs(t - expected) > self._t_tol:
                raise ParameterError(
                    f"{self.name}: step called at t = {t:.9g} s, expected {expected:.9g} s "
                    f"(period {self.period} s); call step once per period, without skipping "
                    "samples"
                )
        q, v, f_e, ref = self._check_arrays(q, v, f_e, ref)
        for name, a in self._named_inputs(q, v, f_e, ref):
            check_finite(a, name)
        if self._pose_task:
            as_rotation(ref.rotation, "ref.rotation")
        return t, q, v, f_e, ref

    def _named_inputs(
        self, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> list[tuple[str, np.ndarray]]:
        """The array inputs of a step with the names errors give them."""
        named = [("q", q), ("v", v), ("f_e", f_e), ("ref.x", ref.x), ("ref.xdot", ref.xdot),
                 ("ref.xddot", ref.xddot)]
        if self._pose_task and ref.rotation is not None:
            named.append(("ref.rotation", ref.rotation))
        return named

    def _check_arrays(
        self, q: object, v: object, f_e: object, ref: object
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, Reference]:
        """Types, dtypes and shapes of the array inputs; C-contiguous writable float64 copies."""
        q = _writable(as_real_array(q, self._qshape, "q"))
        v = _writable(as_real_array(v, self._vshape, "v"))
        f_e = _writable(as_real_array(f_e, self._mshape, "f_e"))
        if not isinstance(ref, Reference):
            raise ParameterError(
                f"{self.name}: ref must be a rtdic Reference (x, xdot, xddot, rotation), got "
                f"{type(ref).__name__}"
            )
        rotation = ref.rotation
        if self._pose_task:
            if rotation is None:
                raise TaskSpaceError("a 'pose' task needs a reference with a rotation")
            rotation = _writable(as_real_array(rotation, (3, 3), "ref.rotation"))
        m = self._mshape
        ref = Reference(_writable(as_real_array(ref.x, m, "ref.x")),
                        _writable(as_real_array(ref.xdot, m, "ref.xdot")),
                        _writable(as_real_array(ref.xddot, m, "ref.xddot")), rotation)
        return q, v, f_e, ref

    def _reject(
        self, status: int, q: np.ndarray, v: np.ndarray, f_e: np.ndarray, ref: Reference
    ) -> None:
        """Raise the typed error for a step the law refused (its state is as before)."""
        arrays = self._named_inputs(q, v, f_e, ref)
        if status == BAD_SHAPE:
            self._check_arrays(q, v, f_e, ref)  # raises the DimensionError naming the input
            raise RtdicError(f"{self.name}: the law refused the input lengths")  # not reached
        if status == BAD_INPUT:
            for name, a in arrays:
                check_finite(a, name)
            if self._pose_task:
                as_rotation(ref.rotation, "ref.rotation")
            raise ParameterError(
                f"{self.name}: the robot model at q = {shown(q.tolist())} (with this v) gives "
                f"values that are not finite or beyond ±{INPUT_LIMIT:g} (Jacobian, M⁻¹ or "
                "nonlinear effects)"
            )
        name, a = max(arrays, key=lambda item: float(np.max(np.abs(item[1]))))
        raise NumericalError(
            f"{self.name}: the step's torques overflow for finite inputs (largest: {name} with "
            f"|{name}| = {float(np.max(np.abs(a))):.3g}); the controller's state is unchanged"
        )

    def _posture_error(self, q: np.ndarray, out: np.ndarray) -> None:
        """``q_n ⊖ q`` into ``out`` [rad | m] (the null-space posture error, tangent space)."""
        if self._plain_joints:
            np.subtract(self._posture, q, out=out)
        else:
            out[:] = pin.difference(self.robot.model, q, self._posture)
