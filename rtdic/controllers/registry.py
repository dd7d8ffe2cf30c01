"""The registry of controller types: what a ``type:`` of an experiment file builds.

One entry per type, with the class it builds and the keys its YAML section accepts; the
experiment builder (:mod:`rtdic.experiments.experiment`) reads its choices and key lists
from here, so a new controller type is added in one place.
"""

from __future__ import annotations

from dataclasses import dataclass

from rtdic.controllers.base import Controller
from rtdic.controllers.impedance import ModelBasedImpedanceController
from rtdic.controllers.tde import TdeImpedanceController

_COMMON = ("name", "type", "period", "nullspace", "backend")
_TDE = ("delay", "m_bar", "gamma1", "gamma2", "estimator")


@dataclass(frozen=True)
class ControllerType:
    """One controller type of experiment files.

    Attributes:
        name: the ``type`` value.
        cls: the controller class it builds.
        keys: the keys its YAML section accepts.
        description: one line for listings.
    """

    name: str
    cls: type[Controller]
    keys: tuple[str, ...]
    description: str


#: Controller types by ``type`` name, in the order the README lists them.
CONTROLLER_TYPES: dict[str, ControllerType] = {
    t.name: t
    for t in (
        ControllerType("rtdic", TdeImpedanceController, _COMMON + _TDE + ("sta",),
                       "the proposed law: TDE + GFTE + super-twisting (eq. 19-23)"),
        ControllerType("tdic", TdeImpedanceController, _COMMON + _TDE,
                       "the paper's baseline: the same law without the robust term"),
        ControllerType("impedance", ModelBasedImpedanceController, _COMMON,
                       "model-based Cartesian impedance control with the nominal model"),
    )
}
