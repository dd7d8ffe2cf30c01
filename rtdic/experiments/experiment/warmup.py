"""Compiling the controllers' (and the fused loop's) kernels in a second process.

The first run of an experiment after an install or an edit compiles the closed-loop kernel
(the biggest) and each controller type's step. Compiled one after the other that takes longer
than running the study; on a machine with two or more cores :func:`start` compiles the
controllers' steps in a background process (into the shared, source-keyed kernel cache) while
the caller goes on and compiles the loop, then loads the steps from the cache. Nothing is
started when the cache already holds this install's kernels (:func:`rtdic.jit.compile.is_warm`).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Sequence
from multiprocessing.process import BaseProcess

import numpy as np

from rtdic.controllers.impedance import MODEL_BASED_STEP, ModelBasedImpedanceController
from rtdic.controllers.tde import TDE_STEP, TdeImpedanceController
from rtdic.experiments.experiment import load_experiment
from rtdic.jit import kernel
from rtdic.jit.compile import QUIET_ENV, is_warm
from rtdic.model.task_space import Reference
from rtdic.sim.dynamics import ChainHandle, ChainModel, chain_model_terms, pack_chain
from rtdic.sim.fusion import fusable
from rtdic.sim.loop import IDEAL_CHUNK

_MODEL_TERMS = kernel(chain_model_terms)


def start(config: str | os.PathLike[str], overrides: Sequence[str],
          names: Sequence[str]) -> BaseProcess | None:
    """Start compiling the steps of controllers ``names`` of ``config`` in the background.

    Returns the process (join it when done), or ``None`` when the cache is warm or the
    machine has a single core.
    """
    if is_warm() or (os.cpu_count() or 1) < 2:
        return None
    ctx = multiprocessing.get_context("spawn")
    proc = ctx.Process(target=_compile_steps, args=(str(config), list(overrides), list(names)),
                       daemon=True)
    proc.start()
    return proc


def _compile_steps(config: str, overrides: list[str], names: list[str]) -> None:
    """One step of each controller, with the argument types of the closed loop."""
    os.environ[QUIET_ENV] = "1"
    exp = load_experiment(config, overrides)
    m = exp.robot.task.dim
    r = exp.trajectory.sample(0.0)
    ref = Reference(np.array(r.x, dtype=float), np.array(r.xdot, dtype=float),
                    np.array(r.xddot, dtype=float), exp.trajectory.rotation)
    # the ideal response's kernel first (the foreground needs it at its first run's first
    # chunk): its arguments' types do not depend on the robot
    IDEAL_CHUNK.precompile(0, 1, np.zeros(1), np.zeros(1, dtype=np.int64), np.zeros(1),
                           np.zeros((1, 1, 1, 1)))
    # rtdic's TDE controllers run fused (rtdic.sim.fused): the foreground compiles that
    # kernel with the interval it calls; its law, tde_step, with the fused loop's argument
    # types (all C-contiguous writable arrays) is compiled here, and found in the cache there
    fused = [n for n in names if fusable(exp.plant, exp.controllers[n])]
    tde = exp.controllers[fused[0]] if fused else None
    if isinstance(tde, TdeImpedanceController):
        buf = tde.law_buffers()
        nv = exp.robot.nv
        TDE_STEP.precompile(np.zeros((6, nv)), np.zeros(3), np.eye(3), np.zeros(exp.robot.nq),
                            np.zeros(nv), np.zeros(nv), np.zeros(m), np.zeros(m), np.zeros(m),
                            np.zeros(m), np.eye(3), buf.W.copy(), buf.iw.copy(),
                            buf.meta.copy(), np.zeros(nv))
    # the model-based law fused: its law and the chain's model terms, with the fused types
    mb = next((exp.controllers[n] for n in fused
               if isinstance(exp.controllers[n], ModelBasedImpedanceController)), None)
    if isinstance(mb, ModelBasedImpedanceController):
        buf = mb.law_buffers()
        nv = exp.robot.nv
        chain = ChainModel.from_robot(mb.robot)
        CW, CI = pack_chain(chain, np.eye(3))
        _MODEL_TERMS.precompile(ChainHandle(CW, CI), np.zeros((nv, nv)), np.zeros((nv, nv)),
                                np.zeros(nv), np.zeros(6))
        MODEL_BASED_STEP.precompile(
            np.zeros((nv, nv)), np.zeros((6, nv)), np.zeros(6), np.zeros(nv), np.zeros(3),
            np.eye(3), np.zeros(nv), np.zeros(exp.robot.nq), np.zeros(nv), np.zeros(m),
            np.zeros(m), np.zeros(m), np.zeros(m), np.eye(3), buf.W.copy(), buf.iw.copy(),
            np.zeros(nv))
    # then the steps of the controllers that run per sample
    for name in names:
        if name in fused:
            continue
        ctrl = exp.controllers[name]
        ctrl.reset(exp.q0.copy(), exp.v0.copy())
        ctrl.step(0.0, exp.q0.copy(), exp.v0.copy(), np.zeros(m), ref)
