"""When and how :func:`rtdic.sim.loop.simulate` runs a controller fused (:mod:`rtdic.sim.fused`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from rtdic.controllers.base import Controller
from rtdic.errors import RtdicError
from rtdic.jit import kernel
from rtdic.sim.buffers import FUSED_SCRATCH
from rtdic.sim.chain import ChainModel, pack_chain
from rtdic.sim.fused import model_based_chunk, tde_chunk
from rtdic.sim.plant import Plant
from rtdic.sim.trajectory import TaskTrajectory

_TDE_CHUNK = kernel(tde_chunk)
_MODEL_BASED_CHUNK = kernel(model_based_chunk)
#: The fused loops, by the name a controller's :meth:`~Controller.fused_law` gives.
FUSED_CHUNKS = ("tde", "model_based")


def fusable(plant: Plant, controller: Controller) -> bool:
    """Whether :func:`simulate` runs ``controller`` fused (:mod:`rtdic.sim.fused`).

    True on a compiled plant for a controller whose :meth:`~Controller.fused_law` names one of
    :data:`FUSED_CHUNKS` (rtdic's own compiled TDE and model-based laws).
    """
    return _fusable_chain(plant, controller) is not None


def _fusable_chain(plant: Plant, controller: Controller) -> ChainModel | None:
    """The controller's nominal chain when the run can be fused, else ``None``."""
    if plant.backend.used != "compiled" or controller.fused_law() not in FUSED_CHUNKS:
        return None
    try:
        return ChainModel.from_robot(controller.robot)
    except RtdicError:
        return None


Runner = Callable[..., tuple[int, int, int, np.ndarray]]


def fusion(plant: Plant, controller: Controller, trajectory: TaskTrajectory, W: np.ndarray,
            iw: np.ndarray, LOG: np.ndarray, engine: object, EW: np.ndarray, EI: np.ndarray,
            fuse: bool = True) -> tuple[Runner | None, str]:
    """The runner of this loop's fused chunk and the kernel's name, or ``(None, "")``."""
    chain = _fusable_chain(plant, controller) if fuse else None
    if chain is None:
        return None, ""
    robot = controller.robot
    buf = controller.law_buffers()
    R_d = buf.R_d_fixed if buf.R_d_fixed is not None else trajectory.rotation
    if R_d is None:
        return None, ""  # a pose task without a reference rotation: step() says so
    CW, CI = pack_chain(chain, np.asarray(robot.model.frames[robot.frame_id].placement.rotation))
    nv = robot.nv
    scratch, out = np.zeros(FUSED_SCRATCH.size(nv=nv)), np.zeros(3, dtype=np.int64)
    tau = FUSED_SCRATCH.views(scratch, FUSED_SCRATCH.table(nv=nv))["tau"]
    R_d = np.ascontiguousarray(R_d, dtype=float)
    if controller.fused_law() == "tde":
        chunk = _TDE_CHUNK.dispatcher

        def run(k0: int, ks: int, k1: int, G: np.ndarray, RF: np.ndarray,
                ) -> tuple[int, int, int, np.ndarray]:
            chunk(k0, ks, k1, W, iw, LOG, G, RF, engine, EW, EI, CW, CI, buf.W, buf.iw,
                  buf.meta, R_d, buf.posture, buf.redundant, scratch, out)
            return int(out[0]), int(out[1]), int(out[2]), tau

        return run, "rtdic.sim.fused.tde_chunk"
    mb_chunk = _MODEL_BASED_CHUNK.dispatcher

    def run_model_based(k0: int, ks: int, k1: int, G: np.ndarray, RF: np.ndarray,
                        ) -> tuple[int, int, int, np.ndarray]:
        mb_chunk(k0, ks, k1, W, iw, LOG, G, RF, engine, EW, EI, CW, CI, buf.W, buf.iw, R_d,
                 buf.posture, buf.redundant, scratch, out)
        return int(out[0]), int(out[1]), int(out[2]), tau

    return run_model_based, "rtdic.sim.fused.model_based_chunk"
