"""The plant engine interface of the closed loop, and its Pinocchio implementation.

The closed loop (:mod:`rtdic.sim.interval`) is one source for every backend; it reaches the
robot's dynamics only through the functions below, whose first argument is an *engine*:

* ``"python"`` backend: an engine object whose methods the functions call: a
  :class:`PinocchioEngine` (Pinocchio's kinematics and ``aba``) or, with ``plant.engine:
  mujoco``, a :class:`~rtdic.sim.mujoco_engine.MujocoEngine` (a third engine is one more class
  with these methods, chosen in :mod:`rtdic.sim.plant`);
* ``"compiled"`` backend: the kernels compile these functions as the chain ABA of
  :mod:`rtdic.sim.dynamics` (:data:`COMPILED` names the implementation of each; the engine is
  a :class:`~rtdic.sim.dynamics.ChainEngine` opened from packed buffers; with ``plant.engine:
  mujoco``, MuJoCo's C functions called from the kernels, :mod:`rtdic.sim.mujoco_kernels`).

The two implementations are twins, registered in :mod:`rtdic.twins` and compared on
random states by ``tests/jit/test_twins.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError
from rtdic.model.cartesian import jacobian6

KERNEL_SOURCE = True  # rtdic.jit compiles this module's functions from this one source

#: The compiled implementation of each interface function, per compiled engine: the chain ABA
#: (:mod:`rtdic.sim.dynamics`, ``engine`` an integer) or MuJoCo's C functions
#: (:mod:`rtdic.sim.mujoco_kernels`, ``engine`` a tuple); the kernels pick one by the type of
#: the engine they are compiled for (:func:`rtdic.jit.compile.type_switch`).
COMPILED = {
    "open_engine": {"int": "rtdic.sim.dynamics.open_chain",
                    "tuple": "rtdic.sim.mujoco_kernels.open_mujoco"},
    **{name: {"ChainHandle": f"rtdic.sim.dynamics.chain_{name}",
              "MujocoHandle": f"rtdic.sim.mujoco_kernels.mujoco_{name}"}
       for name in ("kinematics", "forward_dynamics", "frame_acceleration", "frame_jacobian",
                    "integrate", "contact_wrench", "measured_wrench", "advance")},
}


def open_engine(engine: Any, EW: np.ndarray, EI: np.ndarray) -> Any:
    """The engine of a step: ``engine`` itself (compiled: the chain opened from ``EW, EI``)."""
    return engine


def kinematics(eng: Any, q: np.ndarray, v: np.ndarray, p: np.ndarray, R: np.ndarray,
               vel: np.ndarray) -> None:
    """Kinematics at ``(q, v)``: the frame's world position [m], rotation and ``[v; ω]``."""
    eng.kinematics(q, v, p, R, vel)


def forward_dynamics(eng: Any, tau: np.ndarray, wrench: np.ndarray, qdd: np.ndarray) -> None:
    """``q̈`` under ``τ + Jᵀ wrench`` at the state of the last :func:`kinematics` call."""
    eng.forward_dynamics(tau, wrench, qdd)


def frame_acceleration(eng: Any, qdd: np.ndarray, out: np.ndarray) -> None:
    """The frame's classical acceleration ``[p̈; ω̇]`` (world) under ``qdd``."""
    eng.frame_acceleration(qdd, out)


def frame_jacobian(eng: Any, J6: np.ndarray) -> None:
    """The frame's ``LOCAL_WORLD_ALIGNED`` Jacobian at the last :func:`kinematics` state."""
    eng.frame_jacobian(J6)


def integrate(eng: Any, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
    """``out = q ⊕ dq`` on the configuration manifold."""
    eng.integrate(q, dq, out)


def contact_wrench(eng: Any, out: np.ndarray) -> None:
    """The engine's own (geometric) contact wrench on the tool, world axes [N, N·m].

    ``[force; moment about the frame point]`` at the last :func:`forward_dynamics` call; zero
    for an engine without geometric contact (Pinocchio's, the chain ABA's).
    """
    eng.contact_wrench(out)


def measured_wrench(eng: Any, contact: np.ndarray, out: np.ndarray) -> None:
    """What the engine's force measurement reads (world axes, moment about the frame point).

    ``contact``: the contact wrench just read (:func:`contact_wrench`), which is the reading
    unless the engine has a wrist sensor (MuJoCo): then the sensor's reading at the same
    instant, the tool's weight and inertia included (compensated or not).
    """
    eng.measured_wrench(contact, out)


def advance(eng: Any, q: np.ndarray, v: np.ndarray) -> None:
    """One step of the engine's own integrator (``plant.integrator: mujoco_*``), in place.

    From the state and the applied forces of the last :func:`kinematics` and
    :func:`forward_dynamics` calls, at ``(q, v)``: the new ``(q, v)`` one ``plant.dt`` later.
    Only MuJoCo has an integrator of its own (the plant refuses the others such integrators).
    """
    eng.advance(q, v)


class PinocchioEngine:
    """The ``"python"`` plant engine: Pinocchio's kinematics and ``aba`` on one reused ``Data``.

    Handles every joint Pinocchio models (``nq ≠ nv`` included).

    Args:
        model: the plant's Pinocchio model.
        frame_id: the end-effector frame.
    """

    def __init__(self, model: pin.Model, frame_id: int):
        self.model, self.data, self.frame_id = model, model.createData(), frame_id
        self._q = np.zeros(model.nq)
        self._v = np.zeros(model.nv)
        self._J6 = np.zeros((6, model.nv))

    def kinematics(self, q: np.ndarray, v: np.ndarray, p: np.ndarray, R: np.ndarray,
                   vel: np.ndarray) -> None:
        """See :func:`kinematics`."""
        self._q, self._v = q, v
        self._J6 = jacobian6(pin.computeFrameJacobian(self.model, self.data, q, self.frame_id,
                                                      pin.LOCAL_WORLD_ALIGNED))
        placement = self.data.oMf[self.frame_id]
        p[:] = placement.translation
        R[:] = placement.rotation
        vel[:] = self._J6 @ v

    def forward_dynamics(self, tau: np.ndarray, wrench: np.ndarray, qdd: np.ndarray) -> None:
        """See :func:`forward_dynamics`."""
        qdd[:] = pin.aba(self.model, self.data, self._q, self._v, tau + self._J6.T @ wrench)

    def frame_acceleration(self, qdd: np.ndarray, out: np.ndarray) -> None:
        """See :func:`frame_acceleration`."""
        pin.forwardKinematics(self.model, self.data, self._q, self._v, qdd)
        out[:] = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame_id,
                                                   pin.LOCAL_WORLD_ALIGNED).vector

    def frame_jacobian(self, J6: np.ndarray) -> None:
        """See :func:`frame_jacobian`."""
        J6[:] = self._J6

    def integrate(self, q: np.ndarray, dq: np.ndarray, out: np.ndarray) -> None:
        """See :func:`integrate`."""
        out[:] = pin.integrate(self.model, q, dq)

    def contact_wrench(self, out: np.ndarray) -> None:
        """See :func:`contact_wrench`: zero (contact is an external force law here)."""
        out[:] = 0.0

    def measured_wrench(self, contact: np.ndarray, out: np.ndarray) -> None:
        """See :func:`measured_wrench`: ``contact`` (no sensor)."""
        out[:] = contact

    def advance(self, q: np.ndarray, v: np.ndarray) -> None:
        """See :func:`advance`: Pinocchio has no integrator of its own.

        Raises:
            RtdicError: always (:class:`~rtdic.sim.plant.PlantSettings` refuses the case).
        """
        raise RtdicError("the pinocchio engine has no integrator of its own; plant.integrator "
                         "mujoco_* needs plant.engine: mujoco")
