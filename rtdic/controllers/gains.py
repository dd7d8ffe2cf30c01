"""Parameter objects of the controllers, validated once at construction.

* :class:`TargetImpedance` — ``M_m, D_m, K_m`` of the target impedance (eq. 10), diagonal.
* :class:`GfteGains` — ``Γ1, Γ2`` of the generalized filtered tracking error (eq. 12–14), which
  define ``K_p = Γ1Γ2`` and ``K_d = Γ1 + Γ2``. Factoring them from an impedance needs real,
  positive roots of ``λ² − K_d λ + K_p``; the larger root is taken as ``Γ1``.
* :class:`Sampling` — control period and the TDE delay ``h`` as a whole number of periods.
* :class:`StaGains` — gains of the super-twisting term (eq. 22) and its regularisation ``ε``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from rtdic.errors import ParameterError, shown
from rtdic.law.sta import DISCRETIZATIONS
from rtdic.validation import as_vector


@dataclass(frozen=True)
class TargetImpedance:
    """Diagonal target impedance ``M_m(ẍ−ẍ_d) + D_m(ẋ−ẋ_d) + K_m(x−x_d) = F_e`` (eq. 10).

    Attributes:
        M_m: target inertia per task axis [kg | kg·m²].
        D_m: target damping per task axis [N·s/m | N·m·s/rad].
        K_m: target stiffness per task axis [N/m | N·m/rad].
    """

    M_m: np.ndarray
    D_m: np.ndarray
    K_m: np.ndarray

    @classmethod
    def create(cls, M_m: object, D_m: object, K_m: object, dim: int) -> TargetImpedance:
        """Validated impedance of ``dim`` axes; scalars broadcast to every axis."""
        return cls(
            M_m=as_vector(M_m, dim, "M_m", positive=True),
            D_m=as_vector(D_m, dim, "D_m", positive=True),
            K_m=as_vector(K_m, dim, "K_m", positive=True),
        )

    @classmethod
    def from_bandwidth(cls, M_m: object, bandwidth_hz: object, damping_ratio: object,
                       dim: int) -> TargetImpedance:
        """The impedance of natural frequency ``f`` and damping ratio ``ζ`` per axis.

        ``K_m = M_m (2π f)²`` and ``D_m = 2 ζ √(K_m M_m)``: the free response of each axis is
        that of a second-order system of bandwidth ``f`` [Hz] (ζ = 1: critically damped).
        """
        M = as_vector(M_m, dim, "M_m", positive=True)
        f = as_vector(bandwidth_hz, dim, "bandwidth_hz", positive=True)
        zeta = as_vector(damping_ratio, dim, "damping_ratio", positive=True)
        K = M * (2.0 * np.pi * f) ** 2
        return cls.create(M, 2.0 * zeta * np.sqrt(K * M), K, dim)

    @property
    def dim(self) -> int:
        """Number of task axes."""
        return int(self.M_m.size)

    @property
    def K_p(self) -> np.ndarray:
        """``M_m⁻¹ K_m`` [1/s²] (eq. 11)."""
        return self.K_m / self.M_m

    @property
    def K_d(self) -> np.ndarray:
        """``M_m⁻¹ D_m`` [1/s] (eq. 11)."""
        return self.D_m / self.M_m


@dataclass(frozen=True)
class GfteGains:
    """GFTE gains ``Γ1, Γ2`` [1/s], diagonal (eq. 12–14).

    Attributes:
        gamma1: ``Γ1`` per axis.
        gamma2: ``Γ2`` per axis.
        factored: whether they were factored from a target impedance.
    """

    gamma1: np.ndarray
    gamma2: np.ndarray
    factored: bool = False

    @classmethod
    def create(cls, gamma1: object, gamma2: object, dim: int) -> GfteGains:
        """Validated explicit gains; scalars broadcast."""
        return cls(
            gamma1=as_vector(gamma1, dim, "gamma1", positive=True),
            gamma2=as_vector(gamma2, dim, "gamma2", positive=True),
        )

    @classmethod
    def from_impedance(cls, impedance: TargetImpedance) -> GfteGains:
        """Factor ``K_p = Γ1Γ2``, ``K_d = Γ1 + Γ2``; ``Γ1`` is the larger root.

        Raises:
            ParameterError: when ``K_d² < 4 K_p`` on an axis (complex roots: the target
                impedance is under-damped and cannot be written as two real first-order filters).
        """
        kp, kd = impedance.K_p, impedance.K_d
        # s² − K_d s + K_p = 0, without forming K_d² (which overflows beyond 1e154):
        # (K_d/2)² − K_p = (K_d/2 − √K_p)(K_d/2 + √K_p)
        half, sqrt_kp = 0.5 * kd, np.sqrt(kp)
        bad = np.flatnonzero(half < sqrt_kp)
        if bad.size:
            raise ParameterError(
                "cannot factor gamma1, gamma2 from the impedance: K_d^2 < 4 K_p on axes "
                f"{bad.tolist()} (K_p = {kp[bad].tolist()}, K_d = {kd[bad].tolist()}); "
                "the target is under-damped, give gamma1 and gamma2 explicitly"
            )

        with np.errstate(over="ignore"):
            disc = kd**2 - 4.0 * kp
        fits = np.isfinite(disc)
        root = np.where(fits, np.sqrt(np.abs(disc)),
                        2.0 * np.sqrt(half - sqrt_kp) * np.sqrt(half + sqrt_kp))
        g1 = 0.5 * (kd + root)
        g2 = np.where(fits, 0.5 * (kd - root), kp / g1)  # Vieta where K_d² overflows
        g1.flags.writeable = False
        g2.flags.writeable = False
        return cls(gamma1=g1, gamma2=g2, factored=True)

    @property
    def K_p(self) -> np.ndarray:
        """``Γ1Γ2`` [1/s²]."""
        return self.gamma1 * self.gamma2

    @property
    def K_d(self) -> np.ndarray:
        """``Γ1 + Γ2`` [1/s]."""
        return self.gamma1 + self.gamma2

    def implied_impedance(self, M_m: np.ndarray) -> TargetImpedance:
        """The ``K_m = M_m Γ1Γ2``, ``D_m = M_m(Γ1+Γ2)`` these gains realise for ``M_m``."""
        return TargetImpedance(M_m=M_m, D_m=M_m * self.K_d, K_m=M_m * self.K_p)

    def mismatch(self, impedance: TargetImpedance, rtol: float = 1e-6) -> str | None:
        """A sentence describing how these gains disagree with ``impedance``, or ``None``."""
        implied = self.implied_impedance(impedance.M_m)
        parts = []
        if not np.allclose(implied.K_m, impedance.K_m, rtol=rtol):
            parts.append(f"K_m = {implied.K_m.tolist()} (impedance says {impedance.K_m.tolist()})")
        if not np.allclose(implied.D_m, impedance.D_m, rtol=rtol):
            parts.append(f"D_m = {implied.D_m.tolist()} (impedance says {impedance.D_m.tolist()})")
        if not parts:
            return None
        return (
            f"gamma1 = {self.gamma1.tolist()}, gamma2 = {self.gamma2.tolist()} imply "
            + " and ".join(parts)
            + "; the controller realises the gammas' impedance"
        )


MAX_DELAY_STEPS = 100_000
"""Largest TDE delay in periods (100 s at 1 kHz); the controller keeps this many past samples."""


@dataclass(frozen=True)
class Sampling:
    """Control sampling period and TDE delay.

    Attributes:
        period: control sampling period [s].
        delay_steps: TDE delay ``h`` in whole periods (``h = delay_steps · period``), from 1 to
            :data:`MAX_DELAY_STEPS`.
    """

    period: float
    delay_steps: int

    def __post_init__(self) -> None:
        if not (isinstance(self.period, float | int) and np.isfinite(self.period)
                and self.period > 0):
            raise ParameterError(f"period must be > 0 s, got {shown(self.period)}")
        steps = self.delay_steps
        if (isinstance(steps, bool) or not isinstance(steps, int | np.integer)
                or not 1 <= steps <= MAX_DELAY_STEPS):
            raise ParameterError(
                f"delay_steps must be a whole number of periods from 1 to {MAX_DELAY_STEPS}, "
                f"got {shown(steps)} (use Sampling.create(period, delay) to give the delay in "
                "seconds)"
            )

    @classmethod
    def create(cls, period: float, delay: float | None = None) -> Sampling:
        """Validated sampling; ``delay`` [s] defaults to one period.

        Raises:
            ParameterError: for a non-positive period or delay, or a delay that is not a whole
                multiple of the period.
        """
        period = float(period)
        if not (np.isfinite(period) and period > 0):
            raise ParameterError(f"period must be > 0 s, got {period}")
        h = period if delay is None else float(delay)
        if not (np.isfinite(h) and h > 0):
            raise ParameterError(f"delay must be > 0 s, got {h}")
        if h > MAX_DELAY_STEPS * period:
            raise ParameterError(
                f"delay {h:g} s is more than {MAX_DELAY_STEPS} periods of {period:g} s; the "
                "controller keeps one past sample per period of delay"
            )
        k = round(h / period)
        if k < 1 or abs(k * period - h) > 1e-9 * max(h, period):
            raise ParameterError(
                f"delay {h} s is not a whole multiple of the period {period} s "
                f"(nearest: {max(k, 1) * period:g} s)"
            )
        return cls(period=period, delay_steps=int(k))

    @property
    def delay(self) -> float:
        """TDE delay ``h`` [s]."""
        return self.delay_steps * self.period


#: Table I's super-twisting gains ``γ01, γ02, γ11, γ12``.
TABLE_I_STA = (15.0, 0.1, 0.03, 0.03)
#: The measured gain rule of :meth:`StaGains.for_lag`: factor at the reference lag, the
#: reference lag [s] and the exponent.
AUTO_FACTOR_REF, AUTO_TAU_REF, AUTO_EXPONENT = 0.1, 0.055, 1.7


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
        epsilon: radius of the linear zone of ``s/‖s‖`` (explicit realisation only).
        discretization: ``"explicit"`` (forward Euler, the paper's law sampled as written) or
            ``"implicit"`` (backward Euler with the set-valued sign, chattering-free); see
            :mod:`rtdic.law.sta`.
    """

    gamma01: float
    gamma02: float
    gamma11: float
    gamma12: float
    epsilon: float = 1e-9
    discretization: str = "explicit"

    @classmethod
    def for_lag(cls, tau: float, discretization: str = "implicit") -> StaGains:
        """Gains for a TDE whose lag has time constant ``tau`` [s] (``sta.gains: auto``).

        Table I's four gains scaled by one factor ``c = min(1, C_REF (TAU_REF/τ)^P)``: at the
        lag of ``paper_contact_tuned.yaml`` (τ = 55 ms) ``c = 0.1``. The rule is *measured*,
        not derived: a sweep of the two-link contact study over period × ``M̄_x`` × ``γ01``
        (README, "The robust term") found the proposed law no worse than TDIC in rms η up to
        ``γ01 ≈ 3 (55 ms/τ)^1.7``; ``auto`` takes half of that.
        """
        if not (math.isfinite(tau) and tau > 0):
            raise ParameterError(f"the TDE lag must be a finite time constant > 0, got {tau}")
        c = min(1.0, AUTO_FACTOR_REF * (AUTO_TAU_REF / tau) ** AUTO_EXPONENT)
        g01, g02, g11, g12 = TABLE_I_STA
        return cls(c * g01, c * g02, c * g11, c * g12, discretization=discretization)

    def admissible_gamma01(self, tau: float) -> float:
        """The largest ``γ01`` the measured rule admits at lag ``tau`` (twice ``for_lag``'s)."""
        return 2.0 * StaGains.for_lag(tau).gamma01

    def __post_init__(self) -> None:
        for name in ("gamma01", "gamma02", "gamma11", "gamma12"):
            value = getattr(self, name)
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)
            if not (ok and math.isfinite(value) and value >= 0):
                raise ParameterError(f"sta.{name} must be a number >= 0 (eq. 22), got "
                                     f"{shown(value)}")
            object.__setattr__(self, name, float(value))
        if not self.epsilon > 0:
            raise ParameterError(f"sta.epsilon must be > 0, got {self.epsilon}")
        if self.discretization not in DISCRETIZATIONS:
            raise ParameterError(
                f"sta.discretization must be one of {DISCRETIZATIONS}, got "
                f"{shown(self.discretization)}"
            )
