"""Tests of rtdic.estimation: delay buffers, ẍ(t−h) estimators, and the TDE of N (eq. 16–18)."""

import re

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.controllers import Sampling, TargetImpedance, TdeImpedanceController
from rtdic.estimation import AccelerationEstimator, DelayBuffer
from rtdic.robust import StaGains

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


def make_controller(robot, m_bar, delay_steps, estimator, sta=True):
    return TdeImpedanceController(
        robot,
        TargetImpedance.create(1.0, 35.0, 60.0, 2),
        Sampling.create(PERIOD, delay_steps * PERIOD),
        m_bar=m_bar,
        sta=StaGains(15.0, 0.1, 0.03, 0.03) if sta else None,
        estimator=estimator,
    )


def test_point_mass_plant_has_constant_N(point_mass):
    """The point-mass plant has M = m I, J = I, x = q and gravity torque N = [0, m g]."""
    q, v = np.array([0.3, -0.2]), np.array([0.5, 0.1])
    cm = point_mass.cartesian_model(q, v)
    np.testing.assert_allclose(cm.M, MASS * np.eye(2), atol=1e-14)
    np.testing.assert_allclose(cm.J, np.eye(2), atol=1e-14)
    np.testing.assert_allclose(cm.x, q, atol=1e-14)
    np.testing.assert_allclose(cm.g, [0.0, MASS * GRAVITY], atol=1e-12)


@pytest.mark.parametrize("delay_steps", [1, 3])
def test_tde_recovers_N_velocity_difference(point_mass, delay_steps):
    """With M̄ = m, the velocity-difference TDE gives N̂ = N exactly from sample d on (0 before)."""
    ctrl = make_controller(point_mass, MASS, delay_steps, "velocity_difference")
    n_hat, _, _ = run_point_mass(point_mass, ctrl, 0.5)
    np.testing.assert_array_equal(n_hat[:delay_steps], 0.0)
    n_true = np.broadcast_to([0.0, MASS * GRAVITY], n_hat[delay_steps:].shape)
    np.testing.assert_allclose(n_hat[delay_steps:], n_true, rtol=0, atol=1e-9)


@pytest.mark.parametrize("delay_steps", [1, 3])
@pytest.mark.parametrize("sta", [False, True])
def test_tde_recovers_N_position_difference(point_mass, delay_steps, sta):
    """Position-difference TDE: N̂ = 0 for d + 1 samples, then N̂ = N exactly (with or without STA).

    The central second difference averages the accelerations of the hold intervals of
    F_u[k−d−1] and F_u[k−d]; the controller pairs it with their mean, so for ZOH input on
    M̄ ẍ + N = F_u the estimate is exact even when F_u changes every sample (STA).
    """
    ctrl = make_controller(point_mass, MASS, delay_steps, "position_difference", sta=sta)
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


def test_delay_buffer_ring_semantics():
    """ago(i) is the sample pushed i pushes ago; old samples are overwritten; clear forgets."""
    buf = DelayBuffer(3, 2)
    assert not buf.has(0)
    for i in range(5):
        buf.push(np.array([i, -i]))
    assert buf.has(2) and not buf.has(3)
    np.testing.assert_array_equal(buf.ago(0), [4, -4])
    np.testing.assert_array_equal(buf.ago(2), [2, -2])
    with pytest.raises(IndexError, match=re.escape("buffer holds 3 samples, asked for 3")):
        buf.ago(3)
    buf.clear()
    assert not buf.has(0)


def test_velocity_difference_estimate_of_linear_velocity():
    """For ẋ_j = a t_j, the velocity estimator returns a exactly once d + 1 samples exist."""
    est = AccelerationEstimator("velocity_difference", 0.01, 3, 2)
    a = np.array([2.0, -0.5])
    for j in range(3):
        est.push(a * j * 0.01, None)
        assert not est.ready
        np.testing.assert_array_equal(est.estimate(), 0.0)
    est.push(a * 0.03, None)
    assert est.ready
    np.testing.assert_allclose(est.estimate(), a, rtol=1e-12)


def test_position_difference_estimate_of_quadratic_motion():
    """For x_j = ½ a t_j², the position estimator (second difference) returns a exactly."""
    period, d = 0.01, 2
    est = AccelerationEstimator("position_difference", period, d, 1)
    a = 3.0
    x_prev = None
    for j in range(d + 3):
        x = 0.5 * a * (j * period) ** 2
        est.push(np.zeros(1), None if x_prev is None else np.array([x - x_prev]))
        x_prev = x
        assert est.ready == (j >= d + 1)
    np.testing.assert_allclose(est.estimate(), [a], rtol=1e-9)


def test_low_pass_filter_discretisation():
    """With a cutoff, a step in the raw estimate is followed with factor β = 1 − exp(−2π f T)."""
    period, f = 1e-3, 20.0
    beta = 1 - np.exp(-2 * np.pi * f * period)
    est = AccelerationEstimator("velocity_difference", period, 1, 1, cutoff_hz=f)
    est.push(np.zeros(1), None)
    est.push(np.zeros(1), None)
    np.testing.assert_array_equal(est.estimate(), [0.0])
    v = 0.0
    for n in range(1, 6):
        v += 1.0 * period  # raw estimate jumps from 0 to 1
        est.push(np.array([v]), None)
        np.testing.assert_allclose(est.estimate(), [1 - (1 - beta) ** n], rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": "finite_difference"},
         "unknown acceleration estimator 'finite_difference'; use one of "
         "('velocity_difference', 'position_difference')"),
        ({"cutoff_hz": 0.0}, "estimator cutoff must be > 0 Hz, got 0.0"),
        ({"cutoff_hz": -5.0}, "estimator cutoff must be > 0 Hz, got -5.0"),
    ],
)
def test_estimator_rejects_bad_parameters(kwargs, message):
    """An unknown estimator kind or a non-positive cutoff raises ParameterError."""
    params = {"kind": "velocity_difference", "period": 1e-3, "delay_steps": 1, "dim": 2, **kwargs}
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(message)}$"):
        AccelerationEstimator(**params)
