"""The limit cycle of the robust term against the TDE's lag, on a reduced model of the loop.

One axis, constant inertia ``M_x``, the TDE with ``d = 1``: the realised acceleration of each
interval is ``ẍ[k] = μ (a[k] + Δa[k]) + (1 − μ) ẍ[k−1]`` (``μ = M̄_x/M_x``, a first-order lag of
time constant ``τ = −T/ln(1 − μ)``), ``a = −K_p x − K_d ẋ`` (``M_m = 1``, regulation), the
surface ``s = ∫(a − ẍ)``. This model reproduces the closed loop: a 1-DoF slider of 5.48 kg
with the full controller measured rms η 23.8 / 2.67 / 0.26 / 0.044 m/s² at γ01 = 15 / 5 / 1.5 /
0.5 (TDIC 0.03); the model gives 23.4 / 2.61 / 0.24 / 0.027. Findings asserted here:

* the lag alone (the surface driven by the lagged robust term, no impedance feedback) shows no
  limit cycle: the cycle needs the impedance loop;
* with it, a limit cycle appears once ``τ`` exceeds about the impedance's damping time
  ``M_m/D_m`` (for ``D_m`` = 17.5, 35 and 70), whatever the period;
* its amplitude grows as ``γ01²``; the gains ``sta.gains: auto`` chooses at the tuned study's
  54 ms lag cut it by two orders of magnitude (the 1-D model sits at the worst lag all the
  time, so it is not removed there: see README, "The robust term").
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtdic.controllers import StaGains
from rtdic.law.sta import super_twisting_implicit

KP = 60.0


def reduced_loop(gains: StaGains, tau: float, T: float = 1e-3, kd: float = 35.0,
                 feedback: bool = True, duration: float = 8.0) -> float:
    """The rms η over the second half of a run of the reduced loop (module docstring)."""
    mu = 1.0 - math.exp(-T / tau)
    lam1, lam2 = 2.0 * gains.gamma01, 2.0 * gains.gamma02  # γ1i Θ is negligible here
    x, v, acc = 0.05, 0.0, 0.0
    s, y, da = np.zeros(1), np.zeros(1), np.zeros(1)
    n = int(duration / T)
    etas = np.empty(n)
    for k in range(n):
        a = -KP * x - kd * v if feedback else 0.0
        eta = a - acc
        s[0] += T * eta
        super_twisting_implicit(s, lam1, lam2, T, y, da)
        # the lagged realisation, plus slowly varying unknown dynamics the TDE tracks
        acc = mu * (a + da[0]) + (1.0 - mu) * acc + 0.5 * math.cos(k * T) * T * mu
        x, v = x + T * v + 0.5 * T * T * acc, v + T * acc
        etas[k] = eta
    return float(np.sqrt(np.mean(etas[n // 2:] ** 2)))


TABLE_I = StaGains(15.0, 0.1, 0.03, 0.03, discretization="implicit")


def _scaled(c: float) -> StaGains:
    return StaGains(15.0 * c, 0.1 * c, 0.03 * c, 0.03 * c, discretization="implicit")


def test_the_lag_alone_makes_no_limit_cycle():
    """Without the impedance feedback, Table I's gains and a 54 ms lag: η settles to ~0."""
    assert reduced_loop(TABLE_I, 0.054, feedback=False) < 1e-3


@pytest.mark.parametrize("kd", [17.5, 35.0, 70.0])
def test_limit_cycle_appears_beyond_the_impedance_damping_time(kd):
    """τ < 0.7 M_m/D_m: no cycle (η ≤ 1e-5); τ > 1.4 M_m/D_m: a cycle (η > 1e-2)."""
    t_d = 1.0 / kd
    gains = _scaled(0.1)
    for tau in (0.35 * t_d, 0.7 * t_d):
        assert reduced_loop(gains, tau, kd=kd) < 1e-5
    for tau in (1.4 * t_d, 2.1 * t_d):
        assert reduced_loop(gains, tau, kd=kd) > 1e-2


@pytest.mark.parametrize("T", [5e-4, 1e-3, 2e-3])
def test_the_cycle_depends_on_tau_not_on_the_period(T):
    """At τ = 54 ms the cycle's η is the same within 15 % for periods 0.5–2 ms."""
    ref = reduced_loop(_scaled(0.1), 0.054, T=1e-3)
    assert reduced_loop(_scaled(0.1), 0.054, T=T) == pytest.approx(ref, rel=0.15)


def test_amplitude_grows_as_gamma01_squared_and_auto_gains_cut_it():
    """3× γ01 gives ~9× η (8–10); the auto gains at 54 ms give ≥ 50× less than Table I's."""
    lo, hi = reduced_loop(_scaled(0.5 / 15), 0.054), reduced_loop(_scaled(1.5 / 15), 0.054)
    assert 8.0 < hi / lo < 10.0
    auto = StaGains.for_lag(0.054, "implicit")
    assert reduced_loop(TABLE_I, 0.054) > 50 * reduced_loop(auto, 0.054)
