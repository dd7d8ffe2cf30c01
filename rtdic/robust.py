"""Robust terms ``Δa`` of the proposed law: the super-twisting algorithm (eq. 21–22).

``Δa = λ1 s/‖s‖^½ − y``, ``ẏ = −λ2 s/‖s‖``, ``λ_i = 2(γ0i + γ1i‖Θ‖)``, ``Θ = [e; ė]``.

Well-defined at ``s → 0`` (a documented choice):

* ``s/‖s‖^½`` is continuous with limit 0; it is computed as ``s ‖s‖^{-½}`` for ``‖s‖ > 0``
  and is exactly 0 at ``s = 0``.
* ``s/‖s‖`` (the unit vector) has no limit; it is computed as ``s / max(‖s‖, ε)``, i.e. linear
  inside a ball of radius ``ε`` (``epsilon``, default 1e-9, far below any surface value a run
  reaches), so no NaN and no division by zero can occur.

``y`` is integrated by forward Euler at the control period: ``y[k+1] = y[k] − T λ2 s/‖s‖``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from rtdic.errors import ParameterError


@dataclass(frozen=True)
class StaGains:
    """Gains of eq. (22) and the regularisation ``ε`` of ``s/‖s‖``.

    All four are ``≥ 0`` (the paper asks ``> 0``; zero switches a part off, and all zero
    gives ``Δa ≡ 0``, i.e. TDIC).

    Attributes:
        gamma01: ``γ01`` [m/s² per √(m/s)] (constant part of ``λ1``).
        gamma02: ``γ02`` (constant part of ``λ2``).
        gamma11: ``γ11`` (state-dependent part of ``λ1``).
        gamma12: ``γ12`` (state-dependent part of ``λ2``).
        epsilon: radius of the linear zone of ``s/‖s‖``.
    """

    gamma01: float
    gamma02: float
    gamma11: float
    gamma12: float
    epsilon: float = 1e-9

    def __post_init__(self) -> None:
        for name in ("gamma01", "gamma02", "gamma11", "gamma12"):
            value = getattr(self, name)
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
            if not (ok and math.isfinite(value) and value >= 0):
                raise ParameterError(f"sta.{name} must be a number >= 0 (eq. 22), got {value!r}")
            object.__setattr__(self, name, float(value))
        if not self.epsilon > 0:
            raise ParameterError(f"sta.epsilon must be > 0, got {self.epsilon}")


class SuperTwisting:
    """The super-twisting robust term with state-dependent gains (eq. 21–22).

    Args:
        gains: :class:`StaGains`.
        dim: number of task coordinates.
        period: control period ``T`` [s] used to integrate ``y``.
    """

    def __init__(self, gains: StaGains, dim: int, period: float):
        self.gains = gains
        self.period = period
        self.y = np.zeros(dim)
        self.delta_a = np.zeros(dim)
        self.lambda1 = 0.0
        self.lambda2 = 0.0

    def reset(self) -> None:
        """``y = 0``."""
        self.y[:] = 0.0
        self.delta_a[:] = 0.0
        self.lambda1 = self.lambda2 = 0.0

    def step(self, s: np.ndarray, theta_norm: float) -> np.ndarray:
        """``Δa`` at this sample from the surface ``s`` and ``‖Θ‖``; then advance ``y``."""
        g = self.gains
        self.lambda1 = 2.0 * (g.gamma01 + g.gamma11 * theta_norm)
        self.lambda2 = 2.0 * (g.gamma02 + g.gamma12 * theta_norm)
        norm = math.sqrt(float(s @ s))
        half = s / math.sqrt(norm) if norm > 0.0 else 0.0 * s
        np.subtract(self.lambda1 * half, self.y, out=self.delta_a)
        self.y -= (self.period * self.lambda2 / max(norm, g.epsilon)) * s
        return self.delta_a
