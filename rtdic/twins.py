"""The registry of twins: the only places where one algorithm has two implementations.

A top-level module (it names functions of every layer, by dotted path, and imports none).

Every equation and algorithm of rtdic has one source that every backend runs
(:func:`rtdic.jit.compile.source_modules`). A second implementation exists only where a
backend cannot run the first: the compiled plant cannot call Pinocchio, and the plain-Python
plant should not run an ABA written for the compiler. Each such pair is listed here, and
``tests/jit/test_twins.py`` runs every pair on random inputs and states (≤ 1e-12 relative).
That test also fails for a compiled entry point whose source is not a kernel source module,
for a compiled interface function without a twin entry, and for numba used outside
:mod:`rtdic.jit`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Twin:
    """Two implementations of one algorithm.

    Attributes:
        name: the algorithm.
        reference: dotted path of the reference implementation.
        implementation: dotted path of the second implementation (a kernel source).
        why: why two are needed.
    """

    name: str
    reference: str
    implementation: str
    why: str


_PLANT = ("the compiled loop cannot call Pinocchio; the python loop uses Pinocchio, which "
          "handles every joint type")

_MUJOCO = ("the compiled loop calls MuJoCo's C functions by address (rtdic.jit.ccall); the "
           "python loop calls them through the mujoco package; compared on random states and "
           "bitwise against mj_step in tests/sim/test_mujoco_engine.py")

#: Every pair of implementations in rtdic.
TWINS: tuple[Twin, ...] = (
    Twin("forward dynamics (ABA) with an end-effector wrench",
         "rtdic.sim.engine.PinocchioEngine.forward_dynamics",
         "rtdic.sim.dynamics.chain_forward_dynamics", _PLANT),
    Twin("frame kinematics (position, rotation, velocity)",
         "rtdic.sim.engine.PinocchioEngine.kinematics",
         "rtdic.sim.dynamics.chain_kinematics", _PLANT),
    Twin("frame classical acceleration", "rtdic.sim.engine.PinocchioEngine.frame_acceleration",
         "rtdic.sim.dynamics.chain_frame_acceleration", _PLANT),
    Twin("frame Jacobian", "rtdic.sim.engine.PinocchioEngine.frame_jacobian",
         "rtdic.sim.dynamics.chain_frame_jacobian", _PLANT),
    Twin("engine contact wrench", "rtdic.sim.engine.PinocchioEngine.contact_wrench",
         "rtdic.sim.dynamics.chain_contact_wrench", _PLANT),
    Twin("the plant engine on MuJoCo (kinematics, Jacobian, q̈ under a wrench, frame "
         "acceleration)", "rtdic.sim.engine.PinocchioEngine",
         "rtdic.sim.mujoco_engine.MujocoEngine",
         "plant.engine: mujoco evaluates the same rigid-body model with MuJoCo, for geometric "
         "contact; compared with Pinocchio on random states in "
         "tests/sim/test_mujoco_engine.py"),
    Twin("configuration integration", "rtdic.sim.engine.PinocchioEngine.integrate",
         "rtdic.sim.dynamics.chain_integrate", _PLANT),
    Twin("configuration difference (q1 ⊖ q0)", "pinocchio.difference",
         "rtdic.sim.chain.joint_difference",
         "the fused loops' null-space posture error q_n ⊖ q and every loop's null-space drift "
         "q ⊖ q0 are compiled (a continuous joint's (cos, sin) pair: Pinocchio's SO(2) log); "
         "the python controllers call pinocchio.difference"),
    Twin("the engine's force measurement (none for Pinocchio and the chain ABA)",
         "rtdic.sim.engine.PinocchioEngine.measured_wrench",
         "rtdic.sim.dynamics.chain_measured_wrench",
         "neither has geometric contact or a sensor: both read zero"),
    Twin("the engine's own integrator (none for Pinocchio and the chain ABA)",
         "rtdic.sim.engine.PinocchioEngine.advance", "rtdic.sim.dynamics.chain_advance",
         "the interface's advance exists for MuJoCo; the other engines refuse it (the plant "
         "refuses plant.integrator mujoco_* for them)"),
    *(Twin(f"the MuJoCo engine compiled: {name}", f"rtdic.sim.mujoco_engine.MujocoEngine.{name}",
           f"rtdic.sim.mujoco_kernels.mujoco_{name}", _MUJOCO)
      for name in ("kinematics", "forward_dynamics", "frame_acceleration", "frame_jacobian",
                   "integrate", "contact_wrench", "measured_wrench", "advance")),
    Twin("the nominal model's M⁻¹, C q̇ + g and J̇ q̇ (model-based law)",
         "rtdic.controllers.impedance.ModelBasedImpedanceController._compute",
         "rtdic.sim.dynamics.chain_model_terms",
         "the fused model-based loop cannot call Pinocchio's computeMinverse, "
         "nonLinearEffects and getFrameJacobianTimeVariation; the chain's CRBA and RNEA "
         "(rtdic.sim.aba) compute them in the loop"),
    Twin("log3", "pinocchio.log3", "rtdic.law.rotation.log3",
         "TaskSpace works on Pinocchio SE3 objects in Python (IK, checks, plots); the law needs "
         "log3 inside compiled code"),
)
