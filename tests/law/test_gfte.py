"""Tests of rtdic.law.gfte: the filtered error, the integral surface and ``a`` (eq. 12–15, 20)."""

import numpy as np
import pytest

from rtdic.law.gfte import filter_coefficients, gfte_sample

G1, G2, INV_MM = np.array([30.0, 20.0]), np.array([2.0, 5.0]), np.array([1.0, 0.5])
T = 1e-3


class Gfte:
    """The GFTE state a controller keeps, with ``gfte_sample`` run once per sample."""

    def __init__(self):
        phi, gain = filter_coefficients(G2, T)
        self.prm = np.vstack([G1, G2, phi, gain, INV_MM])
        self.e_f, self.int_alpha = np.zeros(2), np.zeros(2)
        self.alpha0, self.alpha_prev = np.zeros(2), np.zeros(2)
        self.alpha, self.e_f_used, self.s, self.a = (np.zeros(2) for _ in range(4))
        self.k = 0

    def step(self, e, e_dot, f_e, xddot_d):
        """One sample of eq. (12)–(15), (20); keeps α[k] for the next trapezoid."""
        gfte_sample(self.k, T, np.asarray(e, float), np.asarray(e_dot, float),
                    np.asarray(f_e, float), np.asarray(xddot_d, float), self.prm, self.e_f,
                    self.int_alpha, self.alpha0, self.alpha_prev, self.alpha, self.e_f_used,
                    self.s, self.a)
        self.alpha_prev[:] = self.alpha
        self.k += 1


def test_filter_coefficients_are_exact_zoh():
    """φ = exp(−Γ2 T) and (1 − φ)/Γ2, the exact step of ė_f = −Γ2 e_f + u for constant u."""
    phi, gain = filter_coefficients(G2, T)
    np.testing.assert_allclose(phi, np.exp(-G2 * T), rtol=1e-15)
    np.testing.assert_allclose(gain, (1 - np.exp(-G2 * T)) / G2, rtol=1e-15)


def test_first_sample_sets_alpha0_and_zero_surface():
    """At k = 0: α = ė + Γ1 e + e_f, α[0] = α, s = 0, ∫α = 0, a = ẍ_d + Γ1ė + ė_f + Γ2α."""
    g = Gfte()
    e, e_dot, f_e, xdd = [0.1, -0.2], [0.3, 0.4], [2.0, -1.0], [0.5, 0.6]
    g.step(e, e_dot, f_e, xdd)
    alpha = np.add(e_dot, G1 * e)
    np.testing.assert_allclose(g.alpha, alpha, rtol=1e-15)
    np.testing.assert_array_equal(g.alpha0, g.alpha)
    np.testing.assert_array_equal(g.s, 0.0)
    np.testing.assert_array_equal(g.int_alpha, 0.0)
    np.testing.assert_array_equal(g.e_f_used, 0.0)
    ef_dot = INV_MM * f_e  # e_f = 0
    np.testing.assert_allclose(g.a, np.add(xdd, G1 * e_dot) + ef_dot + G2 * alpha, rtol=1e-14)
    np.testing.assert_allclose(g.e_f, (1 - np.exp(-G2 * T)) / G2 * INV_MM * f_e, rtol=1e-14)


def test_surface_integrates_alpha_by_trapezoids():
    """s[k] = α[k] − α[0] + Γ2 Σ T(α[j] + α[j−1])/2 over any sequence of samples (eq. 15)."""
    rng = np.random.default_rng(0)
    g = Gfte()
    alphas, integral = [], np.zeros(2)
    for k in range(30):
        g.step(rng.normal(size=2), rng.normal(size=2), rng.normal(size=2), rng.normal(size=2))
        alphas.append(g.alpha.copy())
        if k:
            integral += 0.5 * T * (alphas[k] + alphas[k - 1])
        np.testing.assert_allclose(g.int_alpha, integral, rtol=1e-13)
        np.testing.assert_allclose(g.s, alphas[k] - alphas[0] + G2 * integral, rtol=1e-12,
                                   atol=1e-15)


@pytest.mark.parametrize("n", [1, 10, 500])
def test_filter_step_response_is_exact(n):
    """For a constant F_e, e_f[n] = M_m⁻¹F_e (1 − exp(−Γ2 nT))/Γ2 (eq. 13 with ZOH), any n."""
    g = Gfte()
    f_e = np.array([3.0, -2.0])
    for _ in range(n):
        g.step(np.zeros(2), np.zeros(2), f_e, np.zeros(2))
    expected = INV_MM * f_e / G2 * (1 - np.exp(-G2 * n * T))
    np.testing.assert_allclose(g.e_f, expected, rtol=1e-12)
    # with e = ė = 0: α = e_f[n−1], and a = ė_f + Γ2 α = (M_m⁻¹F_e − Γ2 e_f) + Γ2 e_f
    np.testing.assert_array_equal(g.alpha, g.e_f_used)
    np.testing.assert_allclose(g.a, INV_MM * f_e, rtol=1e-12)
