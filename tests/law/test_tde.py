"""Tests of rtdic.law.tde: delay lines, ẍ(t−h) estimators and the TDE of N (eq. 16–18)."""

import re

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.controllers import Sampling, StaGains, TargetImpedance, TdeImpedanceController
from rtdic.law.tde import (
    ESTIMATORS,
    FILTERED,
    FU_COUNT,
    FU_HEAD,
    HAS_PREV,
    IST_FIELDS,
    U_COUNT,
    U_HEAD,
    K,
    delayed_acceleration,
    lowpass_coefficient,
    push_command,
    push_velocity_sample,
    tde_estimate,
)

MASS = 2.0
GRAVITY = 9.8
PERIOD = 1e-3

POINT_MASS_URDF = f"""<?xml version="1.0"?>
<robot name="point_mass">
  <link name="world"/>
  <joint name="slide_x" type="prismatic">
    <parent link="world"/><child link="carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="1000" velocity="100"/>
  </joint>
  <link name="carriage"/>
  <joint name="slide_y" type="prismatic">
    <parent link="carriage"/><child link="body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="1000" velocity="100"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="{MASS}"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
</robot>
"""


@pytest.fixture(scope="module")
def point_mass(tmp_path_factory):
    """A Cartesian point mass: x = q, J = I, M = m I, so M̄ q̈ + N = τ with N = [0, m g]."""
    path = tmp_path_factory.mktemp("urdf") / "point_mass.urdf"
    path.write_text(POINT_MASS_URDF)
    return rtdic.Robot.from_urdf(path, "body", ["x", "y"], gravity=[0, -GRAVITY, 0])


def circle(t):
    """A circle of radius 5 cm at 2 rad/s about (0.1, 0.2): position, velocity, acceleration."""
    c, s, w, r = np.cos(2 * t), np.sin(2 * t), 2.0, 0.05
    return rtdic.Reference(
        np.array([0.1 + r * c, 0.2 + r * s]),
        np.array([-r * w * s, r * w * c]),
        np.array([-r * w * w * c, -r * w * w * s]),
    )


def run_point_mass(robot, ctrl, duration):
    """Closed loop on the exact point-mass plant; τ is held per period, so one RK4 step is exact.

    Returns the per-sample N̂, F_u and the plant's true velocities at the samples.
    """
    data = robot.model.createData()
    q, v = circle(0.0).x.copy(), np.zeros(2)
    ctrl.reset(q, v)
    n_hat, f_u, vel = [], [], []
    for k in range(int(round(duration / PERIOD)) + 1):
        t = k * PERIOD
        tau = ctrl.step(t, q, v, np.zeros(2), circle(t))
        n_hat.append(ctrl.signals["N_hat"].copy())
        f_u.append(ctrl.signals["F_u"].copy())
        vel.append(v.copy())
        acc = pin.aba(robot.model, data, q, v, tau)  # constant over the period
        q = q + PERIOD * v + 0.5 * PERIOD**2 * acc
        v = v + PERIOD * acc
    return np.array(n_hat), np.array(f_u), np.array(vel)


def make_controller(robot, m_bar, delay_steps, estimator, sta=True, backend="auto"):
    return TdeImpedanceController(
        robot,
        TargetImpedance.create(1.0, 35.0, 60.0, 2),
        Sampling.create(PERIOD, delay_steps * PERIOD),
        m_bar=m_bar,
        sta=StaGains(15.0, 0.1, 0.03, 0.03) if sta else None,
        estimator=estimator,
        backend=backend,
    )


def test_point_mass_plant_has_constant_N(point_mass):
    """The point-mass plant has M = m I, J = I, x = q and gravity torque N = [0, m g]."""
    q, v = np.array([0.3, -0.2]), np.array([0.5, 0.1])
    cm = point_mass.cartesian_model(q, v)
    np.testing.assert_allclose(cm.M, MASS * np.eye(2), atol=1e-14)
    np.testing.assert_allclose(cm.J, np.eye(2), atol=1e-14)
    np.testing.assert_allclose(cm.x, q, atol=1e-14)
    np.testing.assert_allclose(cm.g, [0.0, MASS * GRAVITY], atol=1e-12)


@pytest.mark.parametrize("backend", ["compiled", "python"])
@pytest.mark.parametrize("delay_steps", [1, 3])
def test_tde_recovers_N_velocity_difference(point_mass, delay_steps, backend):
    """With M̄ = m, the velocity-difference TDE gives N̂ = N exactly from sample d on (0 before)."""
    ctrl = make_controller(point_mass, MASS, delay_steps, "velocity_difference", backend=backend)
    assert ctrl.backend.used == backend
    n_hat, _, _ = run_point_mass(point_mass, ctrl, 0.5)
    np.testing.assert_array_equal(n_hat[:delay_steps], 0.0)
    n_true = np.broadcast_to([0.0, MASS * GRAVITY], n_hat[delay_steps:].shape)
    np.testing.assert_allclose(n_hat[delay_steps:], n_true, rtol=0, atol=1e-9)


@pytest.mark.parametrize("backend", ["compiled", "python"])
@pytest.mark.parametrize("delay_steps", [1, 3])
@pytest.mark.parametrize("sta", [False, True])
def test_tde_recovers_N_position_difference(point_mass, delay_steps, sta, backend):
    """Position-difference TDE: N̂ = 0 for d + 1 samples, then N̂ = N exactly (with or without STA).

    The central second difference averages the accelerations of the hold intervals of
    F_u[k−d−1] and F_u[k−d]; the controller pairs it with their mean, so for ZOH input on
    M̄ ẍ + N = F_u the estimate is exact even when F_u changes every sample (STA).
    """
    ctrl = make_controller(point_mass, MASS, delay_steps, "position_difference", sta=sta,
                           backend=backend)
    n_hat, _, _ = run_point_mass(point_mass, ctrl, 0.5)
    n_true = np.array([0.0, MASS * GRAVITY])
    np.testing.assert_array_equal(n_hat[: delay_steps + 1], 0.0)
    late = n_hat[delay_steps + 1 :]
    np.testing.assert_allclose(late, np.broadcast_to(n_true, late.shape), rtol=0, atol=1e-8)


@pytest.mark.parametrize("delay_steps", [1, 3])
def test_tde_error_is_inertia_mismatch_times_delayed_acceleration(point_mass, delay_steps):
    """With M̄ ≠ m, N̂ − N = (m − M̄) ẍ(t−h), ẍ the mean acceleration of the delayed period."""
    m_bar = 0.5 * MASS
    ctrl = make_controller(point_mass, m_bar, delay_steps, "velocity_difference")
    n_hat, _, vel = run_point_mass(point_mass, ctrl, 0.3)
    d = delay_steps
    k = np.arange(d, len(n_hat))
    acc_delayed = (vel[k - d + 1] - vel[k - d]) / PERIOD
    expected = np.array([0.0, MASS * GRAVITY]) + (MASS - m_bar) * acc_delayed
    np.testing.assert_allclose(n_hat[k], expected, rtol=0, atol=1e-8)
    assert np.abs(acc_delayed).max() > 1.0  # the mismatch term is really exercised


# ------------------------------------------------------------------ the law functions alone
class Estimator:
    """The estimator state a TDE controller keeps, driven as :func:`tde_step` drives it.

    Holds the velocity ring buffer of ``d + 1`` samples, the integer state, the previous pose
    (position estimator) and the estimate ``ẍ̂(t − dT)``.
    """

    def __init__(self, kind, period, d, dim, cutoff_hz=None, axes=None, orientation=False):
        assert kind in ESTIMATORS
        self.position = kind == "position_difference"
        self.period, self.d, self.dim = period, d, dim
        self.beta = lowpass_coefficient(np.inf if cutoff_hz is None else cutoff_hz, period)
        self.u_buf = np.zeros((d + 1, dim))
        self.ist = np.zeros(len(IST_FIELDS), dtype=np.int64)
        self.axes = np.arange(dim if axes is None else axes, dtype=np.int64)
        self.orientation = orientation
        self.prev_p, self.prev_R = np.zeros(3), np.eye(3)
        self.estimate = np.zeros(dim)
        self.ready = False

    def push(self, xdot=None, p=None, R=None):
        """One sample: append ``u_k``, then ``ẍ̂(t_k − dT)`` (unchanged until ready)."""
        xdot = np.zeros(self.dim) if xdot is None else np.asarray(xdot, float)
        p = np.zeros(3) if p is None else np.asarray(p, float)
        R = np.eye(3) if R is None else np.asarray(R, float)
        push_velocity_sample(self.position, self.period, xdot, p, R, self.prev_p, self.prev_R,
                             self.axes, self.orientation, self.u_buf, self.ist)
        self.ready = delayed_acceleration(self.d, self.period, self.beta, self.u_buf, self.ist,
                                          self.estimate)
        if self.position:
            self.prev_p[:], self.prev_R[:] = p, R
            self.ist[HAS_PREV] = 1
        self.ist[K] += 1
        return self.estimate


def test_velocity_difference_estimate_of_linear_velocity():
    """For ẋ_j = a t_j, the velocity estimator returns a exactly once d + 1 samples exist."""
    est = Estimator("velocity_difference", 0.01, 3, 2)
    a = np.array([2.0, -0.5])
    for j in range(3):
        est.push(xdot=a * j * 0.01)
        assert not est.ready
        np.testing.assert_array_equal(est.estimate, 0.0)
    est.push(xdot=a * 0.03)
    assert est.ready
    np.testing.assert_allclose(est.estimate, a, rtol=1e-12)
    assert est.u_buf.shape == (4, 2) and est.ist[U_COUNT] == 4 and est.ist[FILTERED] == 1


def test_velocity_difference_uses_the_delayed_interval():
    """The estimate is (u[k−d+1] − u[k−d]) / T: the mean acceleration of the delayed period."""
    period, d = 1e-3, 3
    est = Estimator("velocity_difference", period, d, 1)
    u = np.sin(np.arange(20) * 0.7)  # any velocity sequence
    for k in range(20):
        est.push(xdot=[u[k]])
        if k >= d:
            np.testing.assert_allclose(est.estimate, [(u[k - d + 1] - u[k - d]) / period],
                                       rtol=1e-13)
    assert est.ist[U_HEAD] == 20 % (d + 1)  # the first sample went to slot 1


def test_position_difference_estimate_of_quadratic_motion():
    """For x_j = ½ a t_j², the position estimator (second difference) returns a exactly."""
    period, d = 0.01, 2
    est = Estimator("position_difference", period, d, 1)
    a = 3.0
    for j in range(d + 3):
        x = 0.5 * a * (j * period) ** 2
        est.push(p=[x, 0.0, 0.0])
        assert est.ready == (j >= d + 1)
        assert est.ist[U_COUNT] == j  # nothing is pushed at the first position sample
    np.testing.assert_allclose(est.estimate, [a], rtol=1e-9)


def test_position_difference_estimate_of_pose_motion():
    """Pose task: with p = ½ a t² and R = exp3(n ½ α t²), the estimate is [a; α n] (log3 part)."""
    period, d = 0.01, 1
    a = np.array([1.0, -2.0, 0.5])
    n = np.array([1.0, 2.0, -2.0]) / 3.0
    alpha = 4.0
    est = Estimator("position_difference", period, d, 6, axes=3, orientation=True)
    for j in range(6):
        t = j * period
        est.push(p=0.5 * a * t**2, R=pin.exp3(n * 0.5 * alpha * t**2))
    assert est.ready
    np.testing.assert_allclose(est.estimate, np.concatenate([a, alpha * n]), rtol=0, atol=1e-9)


def test_low_pass_filter_discretisation():
    """With a cutoff, a step in the raw estimate is followed with factor β = 1 − exp(−2π f T)."""
    period, f = 1e-3, 20.0
    beta = 1 - np.exp(-2 * np.pi * f * period)
    assert lowpass_coefficient(f, period) == pytest.approx(beta, rel=1e-15)
    assert lowpass_coefficient(np.inf, period) == 1.0  # no cutoff: no filter
    est = Estimator("velocity_difference", period, 1, 1, cutoff_hz=f)
    est.push(xdot=np.zeros(1))
    est.push(xdot=np.zeros(1))
    np.testing.assert_array_equal(est.estimate, [0.0])
    v = 0.0
    for n in range(1, 6):
        v += 1.0 * period  # raw estimate jumps from 0 to 1
        est.push(xdot=np.array([v]))
        np.testing.assert_allclose(est.estimate, [1 - (1 - beta) ** n], rtol=1e-12)


@pytest.mark.parametrize("fu_mean", [False, True])
def test_command_delay_line_gives_delayed_command(fu_mean):
    """N̂[k] = F_u[k−d] − M̄ ẍ̂ (the mean of F_u[k−d−1], F_u[k−d] with fu_mean), 0 before.

    The delay line is a ring of d + 1 commands: older ones are overwritten, nothing grows.
    """
    d, m = 3, 2
    fu_buf, ist = np.zeros((d + 1, m)), np.zeros(len(IST_FIELDS), dtype=np.int64)
    m_bar = np.array([[2.0, 0.5], [0.5, 1.0]])  # a full M̄_x
    xdd = np.array([0.3, -0.7])
    n_hat = np.full(m, np.nan)
    history = []
    for k in range(12):
        tde_estimate(d, True, fu_mean, m_bar, xdd, fu_buf, ist, n_hat)
        if k < (d + 1 if fu_mean else d):
            np.testing.assert_array_equal(n_hat, 0.0)
        else:
            f_d = 0.5 * (history[k - d] + history[k - d - 1]) if fu_mean else history[k - d]
            np.testing.assert_allclose(n_hat, f_d - m_bar @ xdd, rtol=1e-14)
        f_u = np.array([k**2 + 1.0, -3.0 * k])
        history.append(f_u)
        push_command(f_u, fu_buf, ist)
    assert fu_buf.shape == (d + 1, m)
    assert ist[FU_COUNT] == 12 and ist[FU_HEAD] == 12 % (d + 1)
    tde_estimate(d, False, fu_mean, m_bar, xdd, fu_buf, ist, n_hat)  # estimator not ready
    np.testing.assert_array_equal(n_hat, 0.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"estimator": "finite_difference"},
         "unknown acceleration estimator 'finite_difference'; use one of "
         "('velocity_difference', 'position_difference')"),
        ({"cutoff_hz": 0.0}, "estimator cutoff must be > 0 Hz, got 0.0"),
        ({"cutoff_hz": -5.0}, "estimator cutoff must be > 0 Hz, got -5.0"),
    ],
)
def test_estimator_rejects_bad_parameters(point_mass, kwargs, message):
    """An unknown estimator kind or a non-positive cutoff raises ParameterError."""
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(message)}$"):
        TdeImpedanceController(point_mass, TargetImpedance.create(1.0, 35.0, 60.0, 2),
                               Sampling.create(PERIOD), m_bar=MASS, **kwargs)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_controller_cutoff_filters_the_estimate(point_mass, backend):
    """A controller cutoff f_c filters ẍ̂ with β = 1 − exp(−2π f_c T) (same as the law alone)."""
    f = 30.0
    ctrl = TdeImpedanceController(point_mass, TargetImpedance.create(1.0, 35.0, 60.0, 2),
                                  Sampling.create(PERIOD, 2 * PERIOD), m_bar=MASS,
                                  cutoff_hz=f, backend=backend)
    est = Estimator("velocity_difference", PERIOD, 2, 2, cutoff_hz=f)
    q0 = circle(0.0).x
    ctrl.reset(q0, np.zeros(2))
    for k in range(30):
        t = k * PERIOD
        v = np.array([np.sin(40 * t), t**2])
        ctrl.step(t, q0 + 0.01 * t, v, np.zeros(2), circle(t))
        est.push(xdot=v)
        np.testing.assert_allclose(ctrl.signals.xddot_delayed, est.estimate, rtol=1e-12,
                                   atol=1e-12)
    assert np.abs(est.estimate).max() > 1.0
