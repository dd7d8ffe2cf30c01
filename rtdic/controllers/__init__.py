"""Controllers: the proposed robust TDE impedance law, TDIC and model-based impedance.

Stateful objects that validate their parameters once, hold the state the law advances and run
the law of :mod:`rtdic.law` on a backend (``"auto" | "compiled" | "python"``).
"""

from rtdic.controllers.base import Controller
from rtdic.controllers.check import TdeConditionReport, tde_condition
from rtdic.controllers.gains import GfteGains, Sampling, StaGains, TargetImpedance
from rtdic.controllers.impedance import ModelBasedImpedanceController
from rtdic.controllers.nullspace import NullSpaceGains
from rtdic.controllers.registry import CONTROLLER_TYPES, ControllerType
from rtdic.controllers.signals import ImpedanceSignals, TdeSignals
from rtdic.controllers.tde import TdeImpedanceController

__all__ = [
    "CONTROLLER_TYPES",
    "Controller",
    "ControllerType",
    "GfteGains",
    "ImpedanceSignals",
    "ModelBasedImpedanceController",
    "NullSpaceGains",
    "Sampling",
    "StaGains",
    "TargetImpedance",
    "TdeConditionReport",
    "TdeImpedanceController",
    "TdeSignals",
    "tde_condition",
]
