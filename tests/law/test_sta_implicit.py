"""The implicit super-twisting realisation on its normal form ``s[k+1] = s[k] − T(Δa[k] + δ)``.

Against the explicit (forward-Euler) realisation as the contrast: with ``δ = 0`` the implicit law
reaches ``s = 0`` in finitely many samples (to round-off: 1e-15 of ``s0``) and stays, with ``y``
and ``Δa`` at 0, for gains from 1× to 1000× Table I's and periods from 0.1 to 10 ms, while the
explicit law chatters with an amplitude that grows with gain·T; with a bounded ``δ`` (its ZOH
integral exact) the implicit law settles at ``s[k] = T δ[k−1]``, ``Δa[k] = δ[k−1]``: steady
``|s| ≤ T max|δ|``, first order in ``T`` (asserted at four ``T``); the vector law keeps the
direction of ``s``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rtdic.law.sta import super_twisting, super_twisting_implicit

TABLE1 = (2 * 15.0, 2 * 0.1)  # λ1, λ2 of Table I's γ01, γ02 (γ1i = 0)


def run(implicit, lam1, lam2, T, s0, n, delta=None):
    """``n`` samples of the normal form; ``delta(t0, t1)`` is ``∫δ dt`` over a sample."""
    s = np.array(s0, dtype=float)
    y, da = np.zeros_like(s), np.zeros_like(s)
    S, Y, DA = [], [], []
    for k in range(n):
        if implicit:
            super_twisting_implicit(s, lam1, lam2, T, y, da)
        else:
            super_twisting(s, lam1, lam2, 1e-9, T, y, da)
        s = s - T * da + (0.0 if delta is None else delta(k * T, (k + 1) * T))
        S.append(s.copy())
        Y.append(y.copy())
        DA.append(da.copy())
    return np.array(S), np.array(Y), np.array(DA)


@pytest.mark.parametrize("scale", [1.0, 10.0, 100.0, 1000.0])
@pytest.mark.parametrize("T", [1e-4, 1e-3, 1e-2])
def test_implicit_reaches_zero_exactly_and_stays(scale, T):
    """δ = 0: s, y and Δa are exactly 0 after finitely many samples; explicit keeps chattering."""
    lam1, lam2 = scale * TABLE1[0], scale * TABLE1[1]
    n = 4000
    S, Y, DA = run(True, lam1, lam2, T, [0.2], n)
    tiny = 1e-15 * 0.2
    settled = ((np.abs(S[:, 0]) <= tiny) & (np.abs(DA[:, 0]) <= tiny / T)
               & (np.abs(Y[:, 0]) <= tiny / T))
    assert settled.any(), "never reached 0"
    first = int(np.argmax(settled))
    assert first < n // 2 and settled[first:].all()
    Se, _, _ = run(False, lam1, lam2, T, [0.2], n)
    assert np.abs(Se[n // 2:]).max() > 0.0  # the explicit law never settles exactly


def test_explicit_chattering_grows_with_gain_times_period():
    """The explicit law's steady |s| grows with λ·T; the implicit one's is exactly 0."""
    amplitudes = []
    for scale, T in [(1.0, 1e-4), (1.0, 1e-3), (10.0, 1e-3), (100.0, 1e-3)]:
        lam1, lam2 = scale * TABLE1[0], scale * TABLE1[1]
        S, _, _ = run(False, lam1, lam2, T, [0.2], 6000)
        amplitudes.append(np.abs(S[3000:]).max())
        Si, _, _ = run(True, lam1, lam2, T, [0.2], 6000)
        assert np.abs(Si[3000:]).max() <= 1e-15
    assert all(b > 2 * a for a, b in zip(amplitudes, amplitudes[1:], strict=False)), amplitudes


def _sine_integral(amplitude, omega):
    def delta(t0, t1):
        return amplitude * (math.cos(omega * t0) - math.cos(omega * t1)) / omega
    return delta


def test_implicit_accuracy_under_a_perturbation_is_first_order_in_the_period():
    """δ = 0.5 sin 3t: steady max |s| = T max|δ| to 1 %, halving with T (order 1.0 ± 0.05)."""
    lam1, lam2 = 6.0, 4.0  # λ2 > L = 1.5 (Moreno & Osorio), as tests/law/test_sta.py
    steady = []
    periods = [4e-3, 2e-3, 1e-3, 5e-4]
    for T in periods:
        n = int(6.0 / T)
        S, _, DA = run(True, lam1, lam2, T, [0.05], n, _sine_integral(0.5, 3.0))
        steady.append(np.abs(S[n // 2:]).max())
        assert steady[-1] == pytest.approx(0.5 * T, rel=0.01)
        t = (np.arange(n) - 1) * T
        np.testing.assert_allclose(DA[n // 2:, 0], 0.5 * np.sin(3.0 * t[n // 2:]), atol=2 * T)
    orders = [math.log2(a / b) for a, b in zip(steady, steady[1:], strict=False)]
    assert all(0.95 <= p <= 1.05 for p in orders), (steady, orders)


def test_vector_law_keeps_the_direction_of_s():
    """From s0 with y0 = 0 and δ = 0, every s[k] and Δa[k] is a multiple of s0.

    ``s`` may cross 0 along that line: ``y`` keeps its momentum until the sign term drains it.
    """
    s0 = np.array([0.3, -0.1, 0.05])
    S, _, DA = run(True, *TABLE1, 1e-3, s0, 500)
    unit = s0 / np.linalg.norm(s0)
    for s, da in zip(S, DA, strict=True):
        np.testing.assert_allclose(s - (s @ unit) * unit, 0.0, atol=1e-15)
        np.testing.assert_allclose(da - (da @ unit) * unit, 0.0, atol=1e-12)


def test_one_implicit_step_satisfies_the_backward_euler_relations():
    """Outside the ball: s̃ = s − TΔa and Δa = λ1 s̃/‖s̃‖^½ − y[k+1], y[k+1] = y − Tλ2 s̃/‖s̃‖."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        s, y0 = rng.normal(size=3), rng.normal(size=3)
        lam1, lam2, T = rng.uniform(0.1, 50), rng.uniform(0.1, 50), rng.uniform(1e-4, 1e-2)
        y, da = y0.copy(), np.zeros(3)
        super_twisting_implicit(s, lam1, lam2, T, y, da)
        st = s - T * da
        n = np.linalg.norm(st)
        if n == 0.0:
            assert np.linalg.norm(s + T * y0) <= T * T * lam2 * (1 + 1e-12)
            continue
        np.testing.assert_allclose(y, y0 - T * lam2 * st / n, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(da, lam1 * st / math.sqrt(n) - y, rtol=1e-9, atol=1e-10)
