"""Tests of rtdic.law.sta: the super-twisting term (eq. 21–22), its gains and their validation."""

import math
import re

import numpy as np
import pytest

import rtdic
from rtdic.controllers import Sampling, StaGains, TargetImpedance, TdeImpedanceController
from rtdic.law.sta import sta_gains, super_twisting, theta_norm


class Sta:
    """The state a controller keeps for the robust term (``y``, ``Δa``, ``λ1``, ``λ2``)."""

    def __init__(self, gains, dim, period):
        self.gains, self.period = gains, period
        self.y, self.delta_a = np.zeros(dim), np.zeros(dim)
        self.lambda1 = self.lambda2 = 0.0

    def step(self, s, theta):
        """``λ1, λ2`` from ``‖Θ‖`` (eq. 22), then ``Δa[k]`` and ``y[k+1]`` (eq. 21)."""
        g = self.gains
        self.lambda1, self.lambda2 = sta_gains(g.gamma01, g.gamma02, g.gamma11, g.gamma12, theta)
        super_twisting(np.asarray(s, float), self.lambda1, self.lambda2, g.epsilon, self.period,
                       self.y, self.delta_a)
        return self.delta_a


# Scalar test loop ṡ = −Δa + σ with σ = 0.5 sin 3t, so |σ̇| ≤ L = 1.5. With γ1i = 0 the gains
# are λ1 = 2γ01 = 6 and λ2 = 2γ02 = 4; the usual STA conditions (Moreno & Osorio) are
# λ2 > L (4 > 1.5) and λ1² > 4L(λ2 + L)/(λ2 − L) (36 > 13.2): s = 0 is reached in finite time.
SIGMA_AMP, SIGMA_FREQ = 0.5, 3.0
LOOP_GAINS = StaGains(gamma01=3.0, gamma02=2.0, gamma11=0.0, gamma12=0.0)


def scalar_loop(period, gains, duration=3.0, s0=1.0):
    """Run ṡ = −Δa + σ sampled at ``period`` (Δa held, σ integrated exactly); return t, s, y."""
    sta = Sta(gains, dim=1, period=period)
    s = np.array([s0])
    n = int(round(duration / period))
    t_end = np.arange(1, n + 1) * period
    s_hist, y_hist = np.empty(n), np.empty(n)
    for k in range(n):
        t = k * period
        delta_a = sta.step(s, 0.0)
        w = SIGMA_FREQ
        sigma_integral = SIGMA_AMP * (math.cos(w * t) - math.cos(w * (t + period))) / w
        s = s - period * delta_a + sigma_integral
        s_hist[k], y_hist[k] = s[0], sta.y[0]
    return t_end, s_hist, y_hist


@pytest.mark.parametrize("period", [1e-3, 2e-4])
def test_sta_reaches_and_keeps_sliding_surface(period):
    """From s = 1, |s| < 1e-3 holds for good after t < 0.6 s, then |s| < 20 T² (2nd order)."""
    t, s, _ = scalar_loop(period, LOOP_GAINS)
    outside = np.flatnonzero(np.abs(s) >= 1e-3)
    settled_at = t[outside[-1] + 1]
    assert settled_at < 0.6
    assert np.abs(s[t > 1.0]).max() < 20 * period**2


def test_sta_integral_term_cancels_disturbance():
    """On the sliding surface the integral state y equals −σ (the equivalent control) to O(T)."""
    period = 1e-3
    t, _, y = scalar_loop(period, LOOP_GAINS)
    late = t > 1.0
    sigma = SIGMA_AMP * np.sin(SIGMA_FREQ * t[late])
    assert np.abs(y[late] + sigma).max() < 20 * period


def test_without_robust_term_surface_does_not_converge():
    """With all STA gains zero (Δa ≡ 0) the surface drifts with ∫σ and never approaches 0."""
    t, s, _ = scalar_loop(1e-3, StaGains(0.0, 0.0, 0.0, 0.0))
    assert np.abs(s[t > 1.0]).min() > 0.99
    expected = 1.0 + SIGMA_AMP * (1.0 - np.cos(SIGMA_FREQ * t)) / SIGMA_FREQ
    np.testing.assert_allclose(s, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("s", [np.zeros(2), np.array([1e-300, 0.0]), np.array([5e-324, -5e-324])])
def test_zero_surface_gives_finite_output(s):
    """At s = 0 (and at subnormal s) Δa and y are finite: no 0/0 in s/‖s‖^½ or s/‖s‖."""
    sta = Sta(StaGains(15.0, 0.1, 0.03, 0.03), dim=2, period=1e-3)
    delta_a = sta.step(s, theta=0.5)
    assert np.all(np.isfinite(delta_a))
    assert np.all(np.isfinite(sta.y))
    assert np.abs(delta_a).max() < 1e-100
    assert np.abs(sta.y).max() < 1e-100


def test_one_step_matches_equations():
    """Δa = λ1 s/‖s‖^½ − y, then y ← y − T λ2 s/‖s‖, with λi = 2(γ0i + γ1i‖Θ‖) (eq. 21–22)."""
    gains = StaGains(15.0, 0.1, 0.03, 0.05)
    period = 1e-3
    sta = Sta(gains, dim=2, period=period)
    sta.y[:] = [0.2, -0.1]
    s = np.array([0.3, -0.4])  # ‖s‖ = 0.5
    theta = 2.0
    lam1, lam2 = 2 * (15.0 + 0.03 * theta), 2 * (0.1 + 0.05 * theta)
    delta_a = sta.step(s, theta).copy()
    assert sta.lambda1 == pytest.approx(lam1, rel=1e-15)
    assert sta.lambda2 == pytest.approx(lam2, rel=1e-15)
    np.testing.assert_allclose(delta_a, lam1 * s / math.sqrt(0.5) - [0.2, -0.1], rtol=1e-14)
    np.testing.assert_allclose(sta.y, [0.2, -0.1] - period * lam2 * s / 0.5, rtol=1e-14)
    np.testing.assert_array_equal(s, [0.3, -0.4])  # the surface is only read


def test_theta_norm_is_norm_of_stacked_error():
    """‖Θ‖ = ‖[e; ė]‖ (eq. 22), for task sizes of 1 to 6 coordinates."""
    rng = np.random.default_rng(4)
    for m in range(1, 7):
        e, e_dot = rng.normal(size=m), rng.normal(size=m)
        expected = np.linalg.norm(np.concatenate([e, e_dot]))
        assert theta_norm(e, e_dot) == pytest.approx(expected, rel=1e-15)
    assert theta_norm(np.array([3.0]), np.array([4.0])) == 5.0


def test_unit_vector_is_linear_inside_epsilon_ball():
    """For ‖s‖ < ε the y update uses s/ε (documented regularisation), not s/‖s‖."""
    sta = Sta(StaGains(1.0, 1.0, 0.0, 0.0, epsilon=1e-6), dim=1, period=1e-3)
    sta.step(np.array([1e-8]), 0.0)
    np.testing.assert_allclose(sta.y, [-1e-3 * 2.0 * 1e-8 / 1e-6], rtol=1e-14)


def test_zero_gains_give_zero_delta_a():
    """All-zero gains give Δa ≡ 0 and y ≡ 0 whatever s (the TDIC special case)."""
    sta = Sta(StaGains(0.0, 0.0, 0.0, 0.0), dim=2, period=1e-3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        np.testing.assert_array_equal(sta.step(rng.standard_normal(2), 3.0), 0.0)
    np.testing.assert_array_equal(sta.y, 0.0)


def _sta_controller(robot, backend):
    return TdeImpedanceController(
        robot, TargetImpedance.create(1.0, 35.0, 60.0, 2), Sampling.create(1e-3, 2e-3),
        m_bar=0.01, sta=StaGains(15.0, 0.1, 0.03, 0.05), backend=backend,
    )


def _drive(ctrl, robot, n):
    """Step ``ctrl`` ``n`` times about a fixed configuration, with a moving reference."""
    q0 = np.array([0.4, 1.2])
    x0 = robot.kinematics(q0, np.zeros(2)).x
    ctrl.reset(q0, np.zeros(2))
    for k in range(n):
        t = k * 1e-3
        q, v = q0 + 0.05 * np.sin([2 * t, 3 * t]), 0.05 * np.array([2 * np.cos(2 * t), 0.0])
        ref = rtdic.Reference(x0 + [0.01, -0.02], np.array([0.1, 0.0]), np.zeros(2))
        ctrl.step(t, q, v, np.array([1.0, -0.5]), ref)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_controller_gains_follow_theta(two_link_robot, backend):
    """In the controller, λ1, λ2 are eq. (22) at ‖Θ‖ of its own e, ė, and Δa is eq. (21)."""
    ctrl = _sta_controller(two_link_robot, backend)
    _drive(ctrl, two_link_robot, 20)
    sig = ctrl.signals
    lam1, lam2 = sta_gains(15.0, 0.1, 0.03, 0.05, theta_norm(sig.e, sig.e_dot))
    assert sig.lambda1[0] == pytest.approx(lam1, rel=1e-14)
    assert sig.lambda2[0] == pytest.approx(lam2, rel=1e-14)
    assert lam1 - 30.0 > 1e-3  # the state-dependent part γ11‖Θ‖ is exercised
    # Δa = λ1 s/‖s‖^½ − y[k], and y[k] = y[k+1] + T λ2 s/max(‖s‖, ε)
    s = sig.s
    norm = np.linalg.norm(s)
    y_k = sig.y + 1e-3 * lam2 * s / max(norm, 1e-9)
    np.testing.assert_allclose(sig.delta_a, lam1 * s / math.sqrt(norm) - y_k, rtol=0,
                               atol=1e-12 * np.abs(sig.delta_a).max())


def test_controller_reset_clears_sta_state(two_link_robot):
    """Resetting the controller sets y, Δa, λ1 and λ2 back to zero."""
    ctrl = _sta_controller(two_link_robot, "auto")
    _drive(ctrl, two_link_robot, 5)
    assert np.abs(ctrl.signals.y).max() > 0
    assert np.abs(ctrl.signals.delta_a).max() > 0
    ctrl.reset(np.array([0.4, 1.2]), np.zeros(2))
    for name in ("y", "delta_a", "lambda1", "lambda2"):
        np.testing.assert_array_equal(ctrl.signals[name], 0.0, err_msg=name)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gamma01": -1.0}, "sta.gamma01 must be a number >= 0 (eq. 22), got -1.0"),
        ({"gamma12": float("nan")}, "sta.gamma12 must be a number >= 0 (eq. 22), got nan"),
        ({"gamma02": float("inf")}, "sta.gamma02 must be a number >= 0 (eq. 22), got inf"),
        ({"gamma11": "0.1"}, "sta.gamma11 must be a number >= 0 (eq. 22), got '0.1'"),
        ({"epsilon": 0.0}, "sta.epsilon must be > 0, got 0.0"),
    ],
)
def test_gains_validated(kwargs, message):
    """Negative, non-finite or non-numeric gains and ε ≤ 0 raise ParameterError."""
    params = {"gamma01": 15.0, "gamma02": 0.1, "gamma11": 0.03, "gamma12": 0.03, **kwargs}
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(message)}$"):
        StaGains(**params)


def test_gains_accept_integers():
    """Integer gains (as YAML gives them) are accepted."""
    gains = StaGains(15, 0, 0, 0)
    assert gains.gamma01 == 15


@pytest.mark.parametrize("value", [np.int64(15), np.float32(0.5)])
def test_gains_accept_numpy_scalars(value):
    """Numpy scalar gains (from arrays or configs) are accepted like Python numbers."""
    gains = StaGains(value, 0.1, 0.03, 0.03)
    assert gains.gamma01 == pytest.approx(float(value))
