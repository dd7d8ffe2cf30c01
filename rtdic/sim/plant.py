"""The simulated robot: its own model (may differ from the controller's), contact, integrator.

A :class:`Plant` chooses its engine once (:class:`~rtdic.jit.backend.BackendChoice`): the
compiled chain ABA where every joint is a 1-DoF revolute or prismatic one, Pinocchio
otherwise (or when asked). The closed loop (:mod:`rtdic.sim.loop`) runs the same source with
either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtdic.errors import ParameterError, RtdicError
from rtdic.jit import Backend, BackendChoice, choose_backend
from rtdic.model.robot import Robot
from rtdic.sim.chain import ChainModel, pack_chain
from rtdic.sim.contact import ContactParams
from rtdic.sim.engine import PinocchioEngine
from rtdic.sim.environment import Disturbance, Environment, environment_params
from rtdic.sim.interval import INTEGRATOR_CODES

INTEGRATORS = tuple(INTEGRATOR_CODES)


MAX_SEED = 2**63 - 1
"""Largest noise seed (NumPy's generators take any non-negative integer; JSON and C take this)."""


@dataclass(frozen=True)
class PlantSettings:
    """How the plant is simulated.

    Attributes:
        dt: integrator step [s]; the control period must be a whole multiple of it.
        integrator: ``"rk4"`` (default), ``"semi_implicit_euler"`` or ``"euler"``.
        force_noise_std: standard deviation of the measured-force noise per axis [N].
        seed: seed of the noise generator, an integer from 0 to ``2**63 - 1``.
        max_velocity: a joint speed beyond which the run is declared diverged [rad/s].
        max_torque: a joint torque beyond which the run is declared diverged [N·m].
        backend: ``"auto"`` (compiled chain ABA where it applies, else Pinocchio),
            ``"compiled"`` (an error where it does not apply) or ``"python"`` (Pinocchio's
            dynamics and the loop's source uncompiled).
    """

    dt: float = 0.0005
    integrator: str = "rk4"
    force_noise_std: float = 0.0
    seed: int = 0
    max_velocity: float = 1e3
    max_torque: float = 1e6
    backend: Backend = "auto"

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ParameterError(f"plant.dt must be > 0 s, got {self.dt}")
        if self.integrator not in INTEGRATORS:
            raise ParameterError(f"unknown integrator {self.integrator!r}; use {INTEGRATORS}")
        if self.force_noise_std < 0:
            raise ParameterError("plant.force_noise_std must be >= 0")
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not (
                0 <= seed <= MAX_SEED):
            raise ParameterError(f"plant.seed must be an integer from 0 to 2**63 - 1, got {seed!r}")
        choose_backend(self.backend, "plant")  # an unknown name fails here


class Plant:
    """The simulated robot, its environment and disturbance, and its engine.

    Args:
        robot: the *true* robot.
        settings: integration settings (and the backend).
        environment: contact model.
        disturbance: ``d_x(t)``.

    Raises:
        BackendError: for ``backend="compiled"`` on a robot the chain ABA does not model.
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
        try:
            chain = ChainModel.from_robot(robot)
        except RtdicError as e:
            obstacle = str(e)
        self.backend: BackendChoice = choose_backend(settings.backend, "plant", obstacle)
        self.chain = chain if self.backend.used == "compiled" else None
        self.pinocchio = PinocchioEngine(robot.model, robot.frame_id)

    def engine_buffers(self) -> tuple[object, np.ndarray, np.ndarray]:
        """``(engine, EW, EI)`` for the loop: ``0`` and the chain's buffers, or Pinocchio."""
        if self.chain is not None:
            frame = self.robot.model.frames[self.robot.frame_id]
            EW, EI = pack_chain(self.chain, np.asarray(frame.placement.rotation))
            return 0, EW, EI
        return self.pinocchio, np.zeros(1), np.zeros(1, dtype=np.int64)
