"""Typed internal signals of the controllers: one truth, views of the controller's own state.

A controller's :attr:`~rtdic.controllers.base.Controller.signals` is one of these frozen
records. Its arrays are views of the buffers the law writes, whichever backend runs it, so the
record is current after every step (and stays valid across steps and resets). Mapping access
(``signals["s"]``, ``signals.get("s")``) is kept for code that looks signals up by name.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, fields

import numpy as np


class SignalRecord:
    """Mapping-style access to the fields of a signal record (cheap: the loop's hot path)."""

    _names: frozenset[str] = frozenset()

    def __init_subclass__(cls) -> None:
        super().__init_subclass__()
        cls._names = frozenset()  # filled by _register once the dataclass exists

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._names:
            raise KeyError(name)
        return getattr(self, name)

    def get(self, name: str, default: object = None) -> object:
        """The signal ``name``, or ``default``."""
        return getattr(self, name) if name in self._names else default

    def keys(self) -> tuple[str, ...]:
        """The signal names."""
        return tuple(f.name for f in fields(self))  # type: ignore[arg-type]

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())

    def __contains__(self, name: object) -> bool:
        return name in self._names


def _register(cls: type[SignalRecord]) -> type[SignalRecord]:
    """Record the field names of a signal dataclass for the fast lookups."""
    cls._names = frozenset(f.name for f in fields(cls))  # type: ignore[arg-type]
    return cls


@_register
@dataclass(frozen=True)
class TdeSignals(SignalRecord):
    """Signals of the TDE controllers (proposed law, TDIC) at the last step, task coordinates.

    Attributes:
        e: task error ``x_d − x`` [m | rad].
        e_dot: its rate ``ẋ_d − ẋ`` [m/s | rad/s].
        x: task coordinates [m | rad].
        xdot: task velocity ``J q̇`` [m/s | rad/s].
        alpha: GFTE ``α`` (eq. 12) [m/s | rad/s].
        s: integral surface ``s`` (eq. 15) [m/s | rad/s].
        e_f: the GFTE filter state used at this step (eq. 13) [m/s | rad/s].
        a: auxiliary command ``a`` (eq. 20) [m/s² | rad/s²].
        delta_a: robust term ``Δa`` (eq. 21; zero for TDIC) [m/s² | rad/s²].
        N_hat: TDE ``N̂`` (eq. 18) [N | N·m].
        xddot_delayed: the estimate of ``ẍ(t − h)`` [m/s² | rad/s²].
        F_u: commanded task force (eq. 19) [N | N·m].
        y: super-twisting integral state after this step (eq. 21) [m/s² | rad/s²].
        lambda1: ``λ1`` of eq. (22), shape ``(1,)``.
        lambda2: ``λ2`` of eq. (22), shape ``(1,)``.
    """

    e: np.ndarray
    e_dot: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    alpha: np.ndarray
    s: np.ndarray
    e_f: np.ndarray
    a: np.ndarray
    delta_a: np.ndarray
    N_hat: np.ndarray
    xddot_delayed: np.ndarray
    F_u: np.ndarray
    y: np.ndarray
    lambda1: np.ndarray
    lambda2: np.ndarray


@_register
@dataclass(frozen=True)
class ImpedanceSignals(SignalRecord):
    """Signals of the model-based impedance controller at the last step.

    Attributes:
        e: task error ``x_d − x`` [m | rad].
        e_dot: its rate [m/s | rad/s].
        x: task coordinates [m | rad].
        xdot: task velocity [m/s | rad/s].
        a: target acceleration ``ẍ_d + K_d ė + K_p e + M_m⁻¹F_e`` [m/s² | rad/s²].
        F_u: commanded task force [N | N·m].
    """

    e: np.ndarray
    e_dot: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    a: np.ndarray
    F_u: np.ndarray
