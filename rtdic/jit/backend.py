"""Backends: which implementation runs a controller, the Cartesian model or the simulator.

``"compiled"`` runs the kernels that :mod:`rtdic.jit` compiles from the one-source functions;
``"python"`` runs the same functions uncompiled (and, for the simulator's plant, Pinocchio's
dynamics, the registered twin of the compiled ABA); ``"auto"`` takes the compiled backend where
it applies and says why when it does not. Every choice is recorded as a :class:`BackendChoice`
(run log, ``summary.json``); asking for ``"compiled"`` where it cannot apply raises
:class:`~rtdic.errors.BackendError` with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from rtdic.errors import BackendError, ParameterError, shown

Backend = Literal["auto", "compiled", "python"]
BACKENDS: tuple[str, ...] = ("auto", "compiled", "python")


@dataclass(frozen=True)
class BackendChoice:
    """Which backend ran and why.

    Attributes:
        requested: ``"auto"``, ``"compiled"`` or ``"python"``.
        used: ``"compiled"`` or ``"python"``.
        reason: why ``used`` was taken.
    """

    requested: str
    used: str
    reason: str

    def as_dict(self) -> dict[str, str]:
        """``{"requested", "used", "reason"}`` for logs and ``summary.json``."""
        return {"requested": self.requested, "used": self.used, "reason": self.reason}


def choose_backend(requested: object, what: str, obstacle: str | None = None) -> BackendChoice:
    """Resolve ``requested`` for ``what``; ``obstacle`` says why compiled cannot apply, if so.

    Raises:
        ParameterError: for an unknown backend name.
        BackendError: for ``"compiled"`` when ``obstacle`` is given.
    """
    if requested not in BACKENDS:
        raise ParameterError(f"{what}: unknown backend {shown(requested)}; use one of {BACKENDS}")
    if requested == "python":
        return BackendChoice("python", "python", "requested")
    if obstacle is not None:
        if requested == "compiled":
            raise BackendError(f"{what}: the compiled backend cannot run this: {obstacle}")
        return BackendChoice("auto", "python", f"compiled backend not applicable: {obstacle}")
    reason = "requested" if requested == "compiled" else "auto: the compiled kernels apply"
    return BackendChoice(str(requested), "compiled", reason)
