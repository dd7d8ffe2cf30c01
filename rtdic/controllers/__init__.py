"""Controllers: the proposed robust TDE impedance law, TDIC and model-based impedance."""

from rtdic.controllers.base import Controller, NullSpaceGains
from rtdic.controllers.check import TdeConditionReport, tde_condition
from rtdic.controllers.gains import GfteGains, Sampling, TargetImpedance
from rtdic.controllers.impedance import ModelBasedImpedanceController
from rtdic.controllers.tde import TdeImpedanceController

#: Controller ``type`` names of experiment files.
CONTROLLER_TYPES = ("rtdic", "tdic", "impedance")

__all__ = [
    "CONTROLLER_TYPES",
    "Controller",
    "GfteGains",
    "ModelBasedImpedanceController",
    "NullSpaceGains",
    "Sampling",
    "TargetImpedance",
    "TdeConditionReport",
    "TdeImpedanceController",
    "tde_condition",
]
