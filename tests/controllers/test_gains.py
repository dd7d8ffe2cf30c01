"""Tests of rtdic.controllers.gains: impedance, GFTE factorisation (eq. 14), sampling."""

import re

import numpy as np
import pytest

import rtdic
from rtdic.controllers import (
    GfteGains,
    Sampling,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.validation import as_spd_matrix, as_vector
from tests.helpers import TWO_LINK_URDF

ULP_RTOL = 4 * np.finfo(float).eps


@pytest.fixture(scope="module")
def two_link():
    return rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "y"], gravity=[0, -9.8, 0])


@pytest.fixture(scope="module")
def table1():
    """The impedance of Table I: M_m = I, D_m = 35 I, K_m = 60 I."""
    return TargetImpedance.create(1.0, 35.0, 60.0, 2)


def test_impedance_gains(table1):
    """K_p = M_m⁻¹K_m and K_d = M_m⁻¹D_m (eq. 11); scalars broadcast to every axis."""
    imp = TargetImpedance.create([2.0, 4.0], 35.0, [60, 100], 2)
    np.testing.assert_array_equal(imp.K_p, [30.0, 25.0])
    np.testing.assert_array_equal(imp.K_d, [17.5, 8.75])
    np.testing.assert_array_equal(table1.D_m, [35.0, 35.0])
    assert table1.dim == 2


def test_factorisation_of_table1_impedance(table1):
    """K_m = 60, D_m = 35, M_m = 1 factor into Γ1 ≈ 33.19 > Γ2 ≈ 1.81 with Γ1Γ2 = 60, Γ1+Γ2 = 35."""
    gains = GfteGains.from_impedance(table1)
    root = np.sqrt(35.0**2 - 4 * 60.0)
    np.testing.assert_allclose(gains.gamma1, 0.5 * (35 + root), rtol=ULP_RTOL)
    np.testing.assert_allclose(gains.gamma2, 0.5 * (35 - root), rtol=ULP_RTOL)
    np.testing.assert_allclose(gains.gamma1, 33.19, atol=5e-3)
    np.testing.assert_allclose(gains.gamma2, 1.81, atol=5e-3)
    assert np.all(gains.gamma1 > gains.gamma2)
    np.testing.assert_array_equal(gains.K_p, gains.gamma1 * gains.gamma2)
    np.testing.assert_array_equal(gains.K_d, gains.gamma1 + gains.gamma2)
    # equal up to floating-point rounding of the square root (a few ulp)
    np.testing.assert_allclose(gains.K_p, table1.K_p, rtol=ULP_RTOL)
    np.testing.assert_allclose(gains.K_d, table1.K_d, rtol=ULP_RTOL)
    assert gains.factored
    assert gains.mismatch(table1) is None


def test_factorisation_critically_damped():
    """K_d² = 4K_p gives the double root Γ1 = Γ2 = K_d/2."""
    gains = GfteGains.from_impedance(TargetImpedance.create(2.0, 40.0, 200.0, 3))
    np.testing.assert_array_equal(gains.gamma1, [10.0, 10.0, 10.0])
    np.testing.assert_array_equal(gains.gamma2, [10.0, 10.0, 10.0])


def test_factorisation_under_damped_raises():
    """An under-damped impedance (K_d² < 4K_p) cannot be factored: ParameterError names the axes."""
    imp = TargetImpedance.create(1.0, [35.0, 10.0], [60.0, 100.0], 2)
    msg = (
        "cannot factor gamma1, gamma2 from the impedance: K_d^2 < 4 K_p on axes [1] "
        "(K_p = [100.0], K_d = [10.0]); the target is under-damped, give gamma1 and gamma2 "
        "explicitly"
    )
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(msg)}$"):
        GfteGains.from_impedance(imp)


def test_table1_gammas_mismatch_the_impedance(table1):
    """Γ1 = Γ2 = 10 with Table I impedance: mismatch names K_m = [100, 100] and D_m = [20, 20]."""
    gains = GfteGains.create(10, 10, 2)
    msg = gains.mismatch(table1)
    assert msg == (
        "gamma1 = [10.0, 10.0], gamma2 = [10.0, 10.0] imply K_m = [100.0, 100.0] (impedance "
        "says [60.0, 60.0]) and D_m = [20.0, 20.0] (impedance says [35.0, 35.0]); the controller "
        "realises the gammas' impedance"
    )
    implied = gains.implied_impedance(table1.M_m)
    np.testing.assert_array_equal(implied.K_m, [100.0, 100.0])
    np.testing.assert_array_equal(implied.D_m, [20.0, 20.0])


def test_consistent_explicit_gammas_have_no_mismatch():
    """Explicit Γ1 = Γ2 = 10 agree with K_m = 100, D_m = 20, M_m = 1: mismatch is None."""
    gains = GfteGains.create(10.0, 10.0, 2)
    assert gains.mismatch(TargetImpedance.create(1.0, 20.0, 100.0, 2)) is None
    assert gains.mismatch(TargetImpedance.create(2.0, 40.0, 200.0, 2)) is None
    assert not gains.factored


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((1.0, 0.0, 60.0), "D_m must be > 0 on every axis, got [0.0, 0.0]"),
        ((1.0, 35.0, -60.0), "K_m must be > 0 on every axis, got [-60.0, -60.0]"),
        (([1.0, -1.0], 35.0, 60.0), "M_m must be > 0 on every axis, got [1.0, -1.0]"),
        ((1.0, float("nan"), 60.0), "D_m must be finite, got [nan, nan]"),
        ((1.0, "stiff", 60.0), "D_m must be a number or a list of numbers, got 'stiff'"),
    ],
)
def test_impedance_rejects_bad_values(args, message):
    """Zero, negative, NaN and non-numeric impedance values raise ParameterError."""
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(message)}$"):
        TargetImpedance.create(*args, 2)


@pytest.mark.parametrize(
    ("g1", "g2", "message"),
    [
        (0.0, 10.0, "gamma1 must be > 0 on every axis, got [0.0, 0.0]"),
        (10.0, -1.0, "gamma2 must be > 0 on every axis, got [-1.0, -1.0]"),
    ],
)
def test_gammas_must_be_positive(g1, g2, message):
    """Zero or negative Γ raise ParameterError."""
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(message)}$"):
        GfteGains.create(g1, g2, 2)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: TargetImpedance.create([1, 1, 1], 35, 60, 2),
         "M_m must have shape (2,), got (3,)"),
        (lambda: GfteGains.create(10, [1, 2, 3], 2), "gamma2 must have shape (2,), got (3,)"),
        (lambda: as_vector(np.eye(2), 2, "K_m"), "K_m must have shape (2,), got (2, 2)"),
        (lambda: as_spd_matrix(np.eye(3), 2, "m_bar"), "m_bar must have shape (2, 2), got (3, 3)"),
    ],
)
def test_wrong_lengths_raise_dimension_error(call, message):
    """Vectors and matrices of the wrong size raise DimensionError with both shapes."""
    with pytest.raises(rtdic.DimensionError, match=f"^{re.escape(message)}$"):
        call()


def test_held_vectors_are_read_only_copies():
    """Gain vectors are copies of the input and cannot be modified in place."""
    k = np.array([60.0, 70.0])
    imp = TargetImpedance.create(1.0, 35.0, k, 2)
    k[0] = 0.0
    assert imp.K_m[0] == 60.0
    with pytest.raises(ValueError, match="read-only"):
        imp.K_m[0] = 1.0


def test_m_bar_not_positive_definite(two_link, table1):
    """A full M̄ with a negative eigenvalue raises ParameterError listing the eigenvalues."""
    m_bar = np.array([[0.01, 0.02], [0.02, 0.01]])  # eigenvalues -0.01 and 0.03
    with pytest.raises(rtdic.ParameterError, match=r"^m_bar must be positive definite; its eig"):
        TdeImpedanceController(two_link, table1, Sampling.create(1e-3), m_bar=m_bar)
    with pytest.raises(rtdic.ParameterError, match=r"^m_bar must be symmetric$"):
        TdeImpedanceController(
            two_link, table1, Sampling.create(1e-3), m_bar=np.array([[1.0, 0.1], [0.0, 1.0]])
        )
    with pytest.raises(rtdic.ParameterError, match=re.escape("m_bar must be > 0 on every axis")):
        TdeImpedanceController(two_link, table1, Sampling.create(1e-3), m_bar=[0.01, 0.0])


def test_m_bar_accepts_diagonal_and_full(two_link, table1):
    """M̄ given as a scalar, a diagonal or a full SPD matrix is held as that matrix."""
    full = np.array([[0.02, 0.005], [0.005, 0.01]])
    for m_bar, expected in [(0.01, 0.01 * np.eye(2)), ([0.01, 0.02], np.diag([0.01, 0.02])),
                            (full, full)]:
        ctrl = TdeImpedanceController(two_link, table1, Sampling.create(1e-3), m_bar=m_bar)
        np.testing.assert_array_equal(ctrl.m_bar, expected)


def test_controller_rejects_gains_of_wrong_dimension(two_link):
    """Impedance or Γ with a different number of axes than the task raise ParameterError."""
    imp3 = TargetImpedance.create(1.0, 35.0, 60.0, 3)
    with pytest.raises(rtdic.ParameterError, match=r"^impedance has 3 axes, the task has 2$"):
        TdeImpedanceController(two_link, imp3, Sampling.create(1e-3), m_bar=0.01)
    imp2 = TargetImpedance.create(1.0, 35.0, 60.0, 2)
    with pytest.raises(rtdic.ParameterError, match=r"^gamma1/gamma2 have 3 axes, task has 2$"):
        TdeImpedanceController(
            two_link, imp2, Sampling.create(1e-3), m_bar=0.01, gains=GfteGains.create(10, 10, 3)
        )


def test_sampling_delay_not_whole_multiple():
    """A delay of 1.5 periods raises ParameterError ('not a whole multiple')."""
    msg = "delay 0.0075 s is not a whole multiple of the period 0.005 s (nearest: 0.01 s)"
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(msg)}$"):
        Sampling.create(0.005, 0.0075)


def test_sampling_delay_steps():
    """A delay h = 5 ms at T = 1 ms is 5 periods; the default delay is one period."""
    s = Sampling.create(0.001, 0.005)
    assert s.delay_steps == 5 and isinstance(s.delay_steps, int)
    assert s.delay == pytest.approx(0.005, rel=1e-12)
    assert Sampling.create(0.001).delay_steps == 1
    assert Sampling.create(1e-3, 3e-3).delay_steps == 3


@pytest.mark.parametrize(
    ("period", "delay", "message"),
    [
        (0.0, None, "period must be > 0 s, got 0.0"),
        (-1e-3, None, "period must be > 0 s, got -0.001"),
        (1e-3, 0.0, "delay must be > 0 s, got 0.0"),
        (1e-3, 4e-4,
         "delay 0.0004 s is not a whole multiple of the period 0.001 s (nearest: 0.001 s)"),
    ],
)
def test_sampling_rejects_bad_values(period, delay, message):
    """Non-positive periods or delays and delays shorter than a period raise ParameterError."""
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(message)}$"):
        Sampling.create(period, delay)


def test_sampling_direct_construction_is_validated():
    """Sampling(period, delay_steps) rejects a delay_steps that is not a whole number >= 1."""
    with pytest.raises(rtdic.ParameterError):
        Sampling(0.001, 0.005)
