"""Tests of rtdic.controllers: TDE impedance law (eq. 12–23), model-based baseline, checks."""

import re

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.controllers import (
    ImpedanceSignals,
    ModelBasedImpedanceController,
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
    TdeSignals,
    tde_condition,
)
from rtdic.law import proposed
from rtdic.law.rotation import log3
from tests.helpers import (
    CENTER,
    OMEGA,
    Q0,
    RADIUS,
    circle,
    contact_force,
    joint_trajectory,
)

# the two-link arm of tests/helpers.py (TWO_LINK_URDF, eq. 52-54): masses, lengths [kg, m]
M1, M2, L1, L2 = 0.8, 0.7, 0.6, 0.5
TABLE1_STA = StaGains(15.0, 0.1, 0.03, 0.03)


@pytest.fixture(scope="module")
def table1():
    return TargetImpedance.create(1.0, 35.0, 60.0, 2)


# ----------------------------------------------------------------------------- helpers
def two_link_ik(p):
    """Elbow-up inverse kinematics of the two-link arm (eq. 52)."""
    c2 = (p @ p - L1**2 - L2**2) / (2 * L1 * L2)
    q2 = np.arccos(c2)
    q1 = np.arctan2(p[1], p[0]) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.array([q1, q2])


def closed_loop(robot, ctrl, duration, period=1e-3, dt=1e-4):
    """Two-link plant: RK4 on pin.aba at dt, torque and Jᵀ F_e held over each control period."""
    model, data = robot.model, robot.model.createData()
    q, v = two_link_ik(circle(0.0).x), np.zeros(2)
    ctrl.reset(q, v)
    n_sub = int(round(period / dt))
    taus, errors = [], []
    for k in range(int(round(duration / period)) + 1):
        t = k * period
        f_e = contact_force(t)
        tau = ctrl.step(t, q, v, f_e, circle(t))
        taus.append(tau.copy())
        errors.append(ctrl.signals["e"].copy())
        tau_total = tau + robot.kinematics(q, v).J.T @ f_e

        def f(q_, v_, tau_total=tau_total):
            return v_, pin.aba(model, data, q_, v_, tau_total)

        for _ in range(n_sub):
            k1q, k1v = f(q, v)
            k2q, k2v = f(q + 0.5 * dt * k1q, v + 0.5 * dt * k1v)
            k3q, k3v = f(q + 0.5 * dt * k2q, v + 0.5 * dt * k2v)
            k4q, k4v = f(q + dt * k3q, v + dt * k3v)
            q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return np.array(taus), np.array(errors)


def task_trajectory(t):
    """x, ẋ, ẍ of the two-link tip along joint_trajectory, in closed form."""
    q, v, a = joint_trajectory(t)
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    v1, v12 = v[..., 0], v[..., 0] + v[..., 1]
    a1, a12 = a[..., 0], a[..., 0] + a[..., 1]
    c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q12), np.sin(q12)
    x = np.stack([L1 * c1 + L2 * c12, L1 * s1 + L2 * s12], -1)
    xd = np.stack([-L1 * s1 * v1 - L2 * s12 * v12, L1 * c1 * v1 + L2 * c12 * v12], -1)
    xdd = np.stack([
        -L1 * (c1 * v1**2 + s1 * a1) - L2 * (c12 * v12**2 + s12 * a12),
        L1 * (-s1 * v1**2 + c1 * a1) + L2 * (-s12 * v12**2 + c12 * a12),
    ], -1)
    return x, xd, xdd


def reference_arrays(t):
    t = np.asarray(t, float)[..., None]
    c, s = np.cos(OMEGA * t), np.sin(OMEGA * t)
    cs, sc = np.concatenate([c, s], -1), np.concatenate([-s, c], -1)
    return CENTER + RADIUS * cs, RADIUS * OMEGA * sc, -RADIUS * OMEGA**2 * cs


def drive_open_loop(ctrl, period, duration, force):
    """Feed the controller the known trajectory (no plant); return times and per-step signals."""
    n = int(round(duration / period))
    tk = np.arange(n + 1) * period
    q, v, _ = joint_trajectory(tk)
    xr, xdr, xddr = reference_arrays(tk)
    ctrl.reset(q[0], v[0])
    out = {"s": [], "a": [], "e": [], "e_dot": []}
    for k in range(n + 1):
        ctrl.step(tk[k], q[k], v[k], force(tk[k]), rtdic.Reference(xr[k], xdr[k], xddr[k]))
        for key in out:
            out[key].append(np.array(ctrl.signals[key], copy=True))
    return tk, {key: np.array(val) for key, val in out.items()}


def integral_of_eta(gains, t_end, n_fine, force):
    """∫₀ᵗ η dt with η = ë + K_d ė + K_p e + M_m⁻¹F_e (M_m = 1): trapezoidal rule, fine grid."""
    h = t_end / n_fine
    tf = np.arange(n_fine + 1) * h
    x, xd, xdd = task_trajectory(tf)
    xr, xdr, xddr = reference_arrays(tf)
    kp, kd = gains.gamma1 * gains.gamma2, gains.gamma1 + gains.gamma2
    eta = (xddr - xdd) + kd * (xdr - xd) + kp * (xr - x) + force(tf)
    integral = np.concatenate([np.zeros((1, 2)), np.cumsum(0.5 * h * (eta[1:] + eta[:-1]), 0)])
    return tf, integral


def contact_force_array(t):
    t = np.asarray(t, float)
    return np.stack([2.0 * np.sin(3.0 * t), 1.5 * np.cos(2.0 * t)], -1)


def no_force(t):
    return np.zeros(np.shape(t) + (2,))


# ----------------------------------------------------------------------------- tests
def test_zero_sta_gains_reproduce_tdic_exactly(two_link_robot, table1):
    """Δa ≡ 0 (all STA gains 0) and sta=None give bit-identical torques in the same closed loop."""
    sampling = Sampling.create(1e-3, 5e-3)
    tdic = TdeImpedanceController(two_link_robot, table1, sampling, m_bar=0.1)
    zero = TdeImpedanceController(
        two_link_robot, table1, sampling, m_bar=0.1, sta=StaGains(0.0, 0.0, 0.0, 0.0)
    )
    assert (tdic.type_name, zero.type_name) == ("tdic", "rtdic")
    tau_tdic, err = closed_loop(two_link_robot, tdic, 0.5)
    tau_zero, _ = closed_loop(two_link_robot, zero, 0.5)
    assert np.all(np.isfinite(tau_tdic))
    np.testing.assert_array_equal(tau_zero, tau_tdic)
    # a sensible loop: the error stays near the impedance offset |F_e|/K_m ≈ 0.03 m
    assert np.abs(err[-100:]).max() < 0.05


def test_robust_term_changes_the_torques(two_link_robot, table1):
    """With the Table I STA gains the torques differ from TDIC (the robust term is active)."""
    sampling = Sampling.create(1e-3, 5e-3)
    tdic = TdeImpedanceController(two_link_robot, table1, sampling, 0.01)
    tau_tdic, _ = closed_loop(two_link_robot, tdic, 0.1)
    rtdic_ctrl = TdeImpedanceController(two_link_robot, table1, sampling, 0.01, sta=TABLE1_STA)
    tau_rtdic, _ = closed_loop(two_link_robot, rtdic_ctrl, 0.1)
    assert np.abs(tau_rtdic - tau_tdic).max() > 1e-3


@pytest.mark.parametrize(
    ("force", "force_array", "rtol"),
    [(lambda t: np.zeros(2), no_force, 1e-5), (contact_force, contact_force_array, 1e-3)],
    ids=["free", "contact"],
)
def test_surface_equals_integral_of_eta(two_link_robot, table1, force, force_array, rtol):
    """Surface s = α − α(0) + Γ2∫α equals ∫η dt (eq. 15) along a known trajectory, T = 1 ms.

    The trapezoidal ∫α is second order (rtol 1e-5 without force, measured 4e-7); with a force
    the GFTE filter sees F_e held over each period (ZOH), a first-order error (rtol 1e-3,
    measured 1e-4). ∫η is the trapezoidal rule on a grid 10 times finer.
    """
    period, duration = 1e-3, 0.5
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(period), m_bar=0.01)
    tk, sig = drive_open_loop(ctrl, period, duration, force)
    _, integral = integral_of_eta(ctrl.gains, duration, 10 * len(tk) - 10, force_array)
    expected = integral[::10]
    assert np.abs(expected).max() > 1.0
    np.testing.assert_allclose(sig["s"], expected, rtol=0, atol=rtol * np.abs(expected).max())


def test_surface_error_shrinks_with_period(two_link_robot, table1):
    """The ZOH error of s with a force is first order: halving T halves it (ratio 1.8–2.2)."""
    errs = []
    for period in (1e-3, 5e-4):
        ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(period), m_bar=0.01)
        tk, sig = drive_open_loop(ctrl, period, 0.3, contact_force)
        _, integral = integral_of_eta(ctrl.gains, 0.3, 10 * len(tk) - 10, contact_force_array)
        errs.append(np.abs(sig["s"] - integral[::10]).max())
    assert 1.8 < errs[0] / errs[1] < 2.2


def test_acceleration_command_expands_to_impedance(two_link_robot, table1):
    """Command a = ẍ_d + Γ1ė + ė_f + Γ2α equals ẍ_d + K_d ė + K_p e + M_m⁻¹F_e (eq. 20)."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    tk, sig = drive_open_loop(ctrl, 1e-3, 0.2, contact_force)
    kp, kd = ctrl.gains.K_p, ctrl.gains.K_d
    _, _, xddr = reference_arrays(tk)
    expected = xddr + kd * sig["e_dot"] + kp * sig["e"] + contact_force_array(tk)
    np.testing.assert_allclose(sig["a"], expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_gfte_filter_step_response_is_exact(two_link_robot, table1):
    """For a constant F_e, e_f(kT) = M_m⁻¹F_e (1 − exp(−Γ2 kT))/Γ2 exactly (eq. 13, ZOH)."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    f_e = np.array([3.0, -2.0])
    g2 = ctrl.gains.gamma2
    e_f = []
    q, v, _ = joint_trajectory(np.arange(300) * 1e-3)
    ctrl.reset(q[0], v[0])
    for k in range(300):
        ctrl.step(k * 1e-3, q[k], v[k], f_e, circle(k * 1e-3))
        e_f.append(ctrl.signals["e_f"].copy())  # signals are views
    t = np.arange(300)[:, None] * 1e-3
    expected = f_e / g2 * (1.0 - np.exp(-g2 * t))
    np.testing.assert_allclose(np.array(e_f), expected, rtol=0, atol=1e-12)


def test_surface_starts_at_zero(two_link_robot, table1):
    """s(0) = 0 whatever the initial error."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    ctrl.reset(Q0, np.zeros(2))
    ctrl.step(0.0, Q0, np.array([0.3, -0.2]), np.ones(2), circle(0.0))
    np.testing.assert_array_equal(ctrl.signals["s"], 0.0)


def _array_shapes(obj, prefix="ctrl", depth=3):
    """Shapes of every numpy array and lengths of every container reachable from obj."""
    out = {}
    for name, value in vars(obj).items():
        key = f"{prefix}.{name}"
        if isinstance(value, np.ndarray):
            out[key] = value.shape
        elif isinstance(value, list | tuple | set | dict):
            out[key] = len(value)
            if isinstance(value, dict):
                for k, item in value.items():
                    if isinstance(item, np.ndarray):
                        out[f"{key}[{k}]"] = item.shape
        elif (
            depth > 0
            and type(value).__module__.startswith("rtdic")
            and not isinstance(value, rtdic.Robot)
            and hasattr(value, "__dict__")
        ):
            out.update(_array_shapes(value, key, depth - 1))
    return out


@pytest.mark.parametrize("estimator", ["velocity_difference", "position_difference"])
def test_no_history_grows_with_run_length(two_link_robot, table1, estimator):
    """Array sizes reachable from the controller are the same after 100 and after 5000 steps."""
    ctrl = TdeImpedanceController(
        two_link_robot, table1, Sampling.create(1e-3, 3e-3), m_bar=0.01, sta=TABLE1_STA,
        estimator=estimator,
    )
    W, iw = ctrl._W, ctrl._iw
    shapes = []
    for n in (100, 5000):
        tk = np.arange(n) * 1e-3
        q, v, _ = joint_trajectory(tk)
        ctrl.reset(q[0], v[0])
        for k in range(n):
            ctrl.step(tk[k], q[k], v[k], np.zeros(2), circle(tk[k]))
        shapes.append(_array_shapes(ctrl))
    # the whole state: one float and one integer buffer of fixed size, never reallocated
    W0, iw0, _ = proposed.tde_buffers(2, 2, 2, 3, False)  # the task's two position axes
    assert shapes[0]["ctrl._W"] == W0.shape
    assert shapes[0]["ctrl._iw"] == iw0.shape
    assert "ctrl._signals.y" in shapes[0]  # the signal record is walked too
    assert ctrl._W is W and ctrl._iw is iw
    for name in ctrl.signals.keys():
        assert np.shares_memory(ctrl.signals[name], W), name
    assert shapes[0] == shapes[1]


def _pose_reference(robot, q, offset):
    placement = robot.placement(q)
    x = np.concatenate([placement.translation + offset, pin.log3(placement.rotation)])
    return rtdic.Reference(x, np.zeros(6), np.zeros(6), placement.rotation.copy())


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_tde_null_space_torque_is_invisible_to_task(panda_robot, backend):
    """Panda pose (redundant): the posture torque satisfies pinv(J)ᵀ τ_null = 0 (Moore–Penrose)."""
    imp = TargetImpedance.create(1.0, 35.0, 60.0, 6)
    ctrl = TdeImpedanceController(panda_robot, imp, Sampling.create(1e-3), m_bar=0.01,
                                  sta=TABLE1_STA, backend=backend)
    assert ctrl.nullspace is not None
    q0 = panda_robot.q_neutral.copy()
    q = q0 + np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.15, 0.1])
    ctrl.reset(q0, np.zeros(7))  # the posture held is q0
    ref = _pose_reference(panda_robot, q, [0.01, 0, 0])
    tau = ctrl.step(0.0, q, np.zeros(7), np.zeros(6), ref)
    J = panda_robot.kinematics(q, np.zeros(7)).J
    tau_null = tau - J.T @ ctrl.signals["F_u"]
    assert np.linalg.norm(tau_null) > 1e-2
    np.testing.assert_allclose(np.linalg.pinv(J).T @ tau_null, 0.0, atol=1e-10)
    # and it is the projected posture torque (I − Jᵀ J♯ᵀ) K_n (q_n − q), q̇ = 0
    tau0 = ctrl.nullspace.stiffness * (q0 - q)
    expected = tau0 - J.T @ np.linalg.pinv(J).T @ tau0
    np.testing.assert_allclose(tau_null, expected, rtol=0, atol=1e-10 * np.abs(tau0).max())


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_model_based_null_space_torque_is_dynamically_consistent(panda_robot, backend):
    """Panda pose: the model-based posture torque satisfies J̄ᵀ τ_null = 0 (J̄ = M⁻¹JᵀM_x)."""
    imp = TargetImpedance.create(1.0, 35.0, 60.0, 6)
    ctrl = ModelBasedImpedanceController(panda_robot, imp, Sampling.create(1e-3), backend=backend)
    q0 = panda_robot.q_neutral.copy()
    q = q0 + np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.15, 0.1])
    ctrl.reset(q0, np.zeros(7))
    ref = _pose_reference(panda_robot, q, [0.01, 0, 0])
    tau = ctrl.step(0.0, q, np.zeros(7), np.zeros(6), ref)
    cm = panda_robot.cartesian_model(q, np.zeros(7))
    tau_null = tau - cm.J.T @ ctrl.signals["F_u"]
    assert np.linalg.norm(tau_null) > 1e-2
    np.testing.assert_allclose(cm.J_bar.T @ tau_null, 0.0, atol=1e-10)


def test_square_task_has_no_null_space_term(two_link_robot, table1):
    """For the two-link arm (square J) τ = Jᵀ F_u exactly."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    assert ctrl.nullspace is None
    q = two_link_ik(circle(0.0).x)
    ctrl.reset(q, np.zeros(2))
    tau = ctrl.step(0.0, q, np.array([0.1, 0.2]), np.ones(2), circle(0.0))
    J = two_link_robot.kinematics(q, np.zeros(2)).J
    np.testing.assert_array_equal(tau, J.T @ ctrl.signals["F_u"])


@pytest.mark.parametrize("robot_name", ["two_link", "panda"])
def test_model_based_control_realises_target_acceleration(robot_name, two_link_robot, panda_robot):
    """With the exact model, the plant's task acceleration equals the commanded a (eq. 10–11)."""
    robot = two_link_robot if robot_name == "two_link" else panda_robot
    m = robot.task.dim
    ctrl = ModelBasedImpedanceController(
        robot, TargetImpedance.create(1.0, 35.0, 60.0, m), Sampling.create(1e-3)
    )
    rng = np.random.default_rng(5)
    if robot_name == "two_link":
        q = np.array([0.3, 1.4])
        ref = circle(0.0)
    else:
        q = robot.q_neutral + rng.uniform(-0.2, 0.2, robot.nv)
        ref = _pose_reference(robot, q, [0.02, -0.01, 0.03])
    v = rng.uniform(-0.5, 0.5, robot.nv)
    f_e = rng.uniform(-3.0, 3.0, m)
    ctrl.reset(q, v)
    tau = ctrl.step(0.0, q, v, f_e, ref)
    cm = robot.cartesian_model(q, v)
    qdd = pin.aba(robot.model, robot.model.createData(), q, v, tau + cm.J.T @ f_e)
    xdd = cm.J @ qdd + cm.Jdot @ v
    a = ctrl.signals["a"]
    np.testing.assert_allclose(xdd, a, rtol=0, atol=1e-8 * max(1.0, np.abs(a).max()))


def _closed_form_inverse_task_inertia(q):
    """J M⁻¹ Jᵀ of the two-link arm from eq. 52 (closed-form M and J)."""
    c2 = np.cos(q[1])
    M = np.array([
        [(M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2, M2 * L2**2 + M2 * L1 * L2 * c2],
        [M2 * L2**2 + M2 * L1 * L2 * c2, M2 * L2**2],
    ])
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    J = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])
    return J @ np.linalg.solve(M, J.T)


TDE_CONFIGS = [np.array([q1, q2]) for q1 in (-1.0, 0.0, 1.0) for q2 in (0.5, 1.0, 2.0, 2.8)]


def test_tde_condition_small_m_bar(two_link_robot):
    """M̄ = 0.01 I: Ω = 1 − 0.01 λmin(M_x⁻¹) at each configuration, in (0.9, 1): satisfied."""
    report = tde_condition(two_link_robot, 0.01, TDE_CONFIGS)
    expected = [
        np.linalg.norm(0.01 * _closed_form_inverse_task_inertia(q) - np.eye(2), 2)
        for q in TDE_CONFIGS
    ]
    np.testing.assert_allclose(report.omega, expected, rtol=1e-10)
    lam_min = [np.linalg.eigvalsh(_closed_form_inverse_task_inertia(q))[0] for q in TDE_CONFIGS]
    np.testing.assert_allclose(report.omega, 1 - 0.01 * np.array(lam_min), rtol=1e-10)
    assert 0.9 < report.max_omega < 1.0
    assert report.satisfied
    np.testing.assert_array_equal(report.q_worst, TDE_CONFIGS[report.argmax])
    assert "satisfied" in report.describe()


def test_tde_condition_large_m_bar_violated(two_link_robot):
    """M̄ = 10 I exceeds twice the smallest task inertia: Ω > 1, reported as violated."""
    report = tde_condition(two_link_robot, 10.0, TDE_CONFIGS)
    assert report.max_omega > 1.0
    assert not report.satisfied
    assert "the paper's condition ||M_x^-1 M_bar - I|| < 1 VIOLATED" in report.describe()


@pytest.mark.parametrize("t_bad", [0.0015, 0.002, 0.0])
def test_step_off_sampling_grid_raises(two_link_robot, table1, t_bad):
    """Calling step at a time other than t0 + k·T (late, skipped, repeated) raises RtdicError."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    q = two_link_ik(circle(0.0).x)
    ctrl.reset(q, np.zeros(2))
    ctrl.step(0.0, q, np.zeros(2), np.zeros(2), circle(0.0))
    msg = (
        f"tdic: step called at t = {t_bad:.9g} s, expected 0.001 s (period 0.001 s); "
        "call step once per period, without skipping samples"
    )
    with pytest.raises(rtdic.RtdicError, match=f"^{re.escape(msg)}$"):
        ctrl.step(t_bad, q, np.zeros(2), np.zeros(2), circle(t_bad))


def test_step_on_grid_with_offset_start(two_link_robot, table1):
    """A grid starting at t0 = 2.5 s is accepted, and reset starts a new grid."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    q = two_link_ik(circle(0.0).x)
    ctrl.reset(q, np.zeros(2))
    for k in range(5):
        ctrl.step(2.5 + k * 1e-3, q, np.zeros(2), np.zeros(2), circle(0.0))
    ctrl.reset(q, np.zeros(2))
    ctrl.step(0.0, q, np.zeros(2), np.zeros(2), circle(0.0))


def test_step_rejects_wrong_force_length(two_link_robot, table1):
    """A measured force with the wrong number of task coordinates raises DimensionError."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    q = two_link_ik(circle(0.0).x)
    ctrl.reset(q, np.zeros(2))
    with pytest.raises(rtdic.DimensionError, match="must have shape"):
        ctrl.step(0.0, q, np.zeros(2), np.zeros(3), circle(0.0))


def test_step_rejects_wrong_reference_length(two_link_robot, table1):
    """A reference position with the wrong number of task coordinates raises DimensionError."""
    ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3), m_bar=0.01)
    q = two_link_ik(circle(0.0).x)
    ctrl.reset(q, np.zeros(2))
    ref = rtdic.Reference(np.array([0.6, 0.5, 0.0]), np.zeros(2), np.zeros(2))
    with pytest.raises(rtdic.DimensionError, match="must have shape"):
        ctrl.step(0.0, q, np.zeros(2), np.zeros(2), ref)


# ------------------------------------------------ backend="compiled" against backend="python"
def _random_run(robot, make, n=60, seed=11):
    """Torques and signals of a compiled and a Python-backend controller fed the same inputs."""
    rng = np.random.default_rng(seed)
    pair = [make("compiled"), make("python")]
    assert [c.backend.used for c in pair] == ["compiled", "python"]
    q0 = robot.q_neutral + rng.uniform(-0.2, 0.2, robot.nv)
    for ctrl in pair:
        ctrl.reset(q0, np.zeros(robot.nv))
    out = [[], []]
    for k in range(n):
        q = q0 + rng.uniform(-0.1, 0.1, robot.nv)
        v = rng.uniform(-0.5, 0.5, robot.nv)
        placement = robot.placement(q + 0.01)
        m = robot.task.dim
        if robot.task.orientation:
            x = np.concatenate([placement.translation, pin.log3(placement.rotation)])
            ref = rtdic.Reference(x, rng.normal(size=m), rng.normal(size=m),
                                  placement.rotation.copy())
        else:
            ref = rtdic.Reference(placement.translation[list(robot.task.axes)].copy(),
                                  rng.normal(size=m), rng.normal(size=m))
        f_e = rng.uniform(-3.0, 3.0, m)
        for i, ctrl in enumerate(pair):
            tau = ctrl.step(k * ctrl.period, q, v, f_e, ref)
            sig = ctrl.signals
            out[i].append((tau, {key: np.array(sig[key]) for key in sig.keys()}))
    return out


def _assert_runs_equal(out, rtol):
    for (tau_c, sig_c), (tau_r, sig_r) in zip(*out, strict=True):
        np.testing.assert_allclose(tau_c, tau_r, rtol=0, atol=rtol * max(1, np.abs(tau_r).max()))
        assert sig_c.keys() == sig_r.keys()
        for key in sig_r:
            np.testing.assert_allclose(sig_c[key], sig_r[key], rtol=0,
                                       atol=rtol * max(1, np.abs(sig_r[key]).max()), err_msg=key)


@pytest.mark.parametrize("estimator", ["velocity_difference", "position_difference"])
@pytest.mark.parametrize("robot_name", ["two_link", "panda"])
def test_compiled_tde_step_equals_python_step(robot_name, estimator, two_link_robot,
                                              panda_robot):
    """backend='compiled' gives the torques and signals of backend='python' (60 random samples)."""
    robot = two_link_robot if robot_name == "two_link" else panda_robot
    m = robot.task.dim
    imp = TargetImpedance.create(1.0, 35.0, 60.0, m)
    out = _random_run(robot, lambda b: TdeImpedanceController(
        robot, imp, Sampling.create(1e-3, 2e-3), m_bar=0.3, sta=TABLE1_STA,
        estimator=estimator, backend=b))
    _assert_runs_equal(out, 1e-12)


@pytest.mark.parametrize("robot_name", ["two_link", "panda"])
def test_compiled_model_based_step_equals_python_step(robot_name, two_link_robot, panda_robot):
    """The compiled model-based step (J̄ᵀ n − M_x J̇ q̇ for c_x + g_x) equals the Python one."""
    robot = two_link_robot if robot_name == "two_link" else panda_robot
    imp = TargetImpedance.create(1.0, 35.0, 60.0, robot.task.dim)
    out = _random_run(robot, lambda b: ModelBasedImpedanceController(
        robot, imp, Sampling.create(1e-3), backend=b))
    _assert_runs_equal(out, 1e-12)


def test_state_and_signals_are_current_on_both_backends(two_link_robot, table1):
    """After 50 steps, F_u, N̂ and y (properties and signals) are non-zero and backend-equal."""
    runs = {}
    for backend in ("compiled", "python"):
        ctrl = TdeImpedanceController(two_link_robot, table1, Sampling.create(1e-3, 2e-3),
                                      m_bar=0.05, sta=TABLE1_STA, backend=backend)
        assert ctrl.backend.used == backend
        sig = ctrl.signals  # taken before any step: a view, so it stays current
        tk = np.arange(50) * 1e-3
        q, v, _ = joint_trajectory(tk)
        ctrl.reset(q[0], v[0])
        for k in range(50):
            ctrl.step(tk[k], q[k], v[k], contact_force(tk[k]), circle(tk[k]))
        assert sig is ctrl.signals
        np.testing.assert_array_equal(ctrl.F_u, sig.F_u)
        np.testing.assert_array_equal(ctrl.N_hat, sig.N_hat)
        copy = ctrl.F_u
        copy[:] = np.nan  # the properties are copies
        assert np.all(np.isfinite(ctrl.F_u))
        runs[backend] = {"F_u": ctrl.F_u, "signals.F_u": sig.F_u.copy(), "N_hat": ctrl.N_hat,
                         "signals.y": sig.y.copy(), "e_f": ctrl.e_f,
                         "int_alpha": ctrl.int_alpha}
    for key, value in runs["python"].items():
        assert np.abs(value).min() > 1e-6, key
        np.testing.assert_allclose(runs["compiled"][key], value, rtol=1e-12, atol=0,
                                   err_msg=key)


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_model_based_step_reports_singularity(two_link_robot, table1, backend):
    """At the stretched arm the model-based step raises SingularityError (both backends)."""
    ctrl = ModelBasedImpedanceController(two_link_robot, table1, Sampling.create(1e-3),
                                         backend=backend)
    q = np.array([0.3, 0.0])
    ctrl.reset(q, np.zeros(2))
    with pytest.raises(rtdic.SingularityError, match="^task Jacobian is singular"):
        ctrl.step(0.0, q, np.zeros(2), np.zeros(2), circle(0.0))


def test_backend_choice_is_recorded(two_link_robot, table1):
    """backend='auto' runs compiled, 'python' runs the law uncompiled; others are rejected."""
    sampling = Sampling.create(1e-3)
    auto = TdeImpedanceController(two_link_robot, table1, sampling, m_bar=0.01)
    assert auto.backend == rtdic.BackendChoice("auto", "compiled",
                                               "auto: the compiled kernels apply")
    python = ModelBasedImpedanceController(two_link_robot, table1, sampling, backend="python")
    assert python.backend.as_dict() == {"requested": "python", "used": "python",
                                        "reason": "requested"}
    plain = TdeImpedanceController(two_link_robot, table1, sampling, m_bar=0.01,
                                   backend="python")
    assert plain._step_fn.__wrapped__ is proposed.tde_step  # the law function itself, uncompiled
    msg = ("controller 'tdic': unknown backend 'numba'; use one of "
           "('auto', 'compiled', 'python')")
    with pytest.raises(rtdic.ParameterError, match=f"^{re.escape(msg)}$"):
        TdeImpedanceController(two_link_robot, table1, sampling, m_bar=0.01, backend="numba")


def test_signal_records_by_name_and_attribute(two_link_robot, table1):
    """Signals are typed records: sig['e'] is sig.e, get() has a default, keys() lists fields."""
    sampling = Sampling.create(1e-3)
    tde = TdeImpedanceController(two_link_robot, table1, sampling, m_bar=0.01, sta=TABLE1_STA)
    imp = ModelBasedImpedanceController(two_link_robot, table1, sampling)
    q = two_link_ik(circle(0.0).x)
    for ctrl in (tde, imp):
        ctrl.reset(q, np.zeros(2))
        ctrl.step(0.0, q, np.array([0.1, -0.2]), np.ones(2), circle(0.0))
    sig = tde.signals
    assert isinstance(sig, TdeSignals) and isinstance(imp.signals, ImpedanceSignals)
    assert sig.keys() == ("e", "e_dot", "x", "xdot", "alpha", "s", "e_f", "a", "delta_a",
                          "N_hat", "xddot_delayed", "F_u", "y", "lambda1", "lambda2")
    assert imp.signals.keys() == ("e", "e_dot", "x", "xdot", "a", "F_u")
    assert sig["e"] is sig.e and sig.get("s") is sig.s and "y" in sig and list(sig) == list(
        sig.keys())
    assert sig.get("tau") is None and sig.get("tau", 0.0) == 0.0 and "tau" not in sig
    with pytest.raises(KeyError):
        sig["tau"]
    np.testing.assert_allclose(sig.e, circle(0.0).x - sig.x, atol=1e-15)
    assert sig.lambda1.shape == sig.lambda2.shape == (1,)
    with pytest.raises(AttributeError):
        sig.e = np.zeros(2)  # frozen


ANGLES = [0.0, 1e-12, 1e-9, 1e-4, 0.3, 2.0, np.pi - 1e-3, np.pi - 1e-7, np.pi - 1e-10, np.pi]


def _log3_cases(rng, per_angle=50):
    for angle in ANGLES:
        for _ in range(per_angle):
            axis = rng.normal(size=3)
            yield angle, pin.exp3(axis / np.linalg.norm(axis) * angle)
    for R in (np.eye(3), np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]),
              np.diag([-1.0, -1.0, 1.0])):  # θ = 0 and θ = π exactly
        yield float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))), R


def test_law_log3_is_pinocchios():
    """rtdic.law.rotation.log3 equals pinocchio.log3 at θ = 0, near 0, in general, near π, at π."""
    rng = np.random.default_rng(2)
    out = np.empty(3)
    for angle, R in _log3_cases(rng):
        log3(R, out)
        np.testing.assert_allclose(out, pin.log3(R), rtol=0, atol=1e-15 * max(1, angle),
                                   err_msg=f"angle {angle}")
        assert np.linalg.norm(out) == pytest.approx(angle, rel=1e-12, abs=1e-15)


def test_compiled_log3_is_pinocchios():
    """log3 compiled as the kernels compile it equals pinocchio.log3 (also for a perturbed R)."""
    import numba

    from rtdic.jit.compile import JIT_OPTIONS

    compiled = numba.njit(**JIT_OPTIONS)(log3)
    rng = np.random.default_rng(3)
    out = np.empty(3)
    for angle, R in _log3_cases(rng, per_angle=20):
        for M in (R, R + 1e-9 * rng.normal(size=(3, 3))):  # re-orthonormalised first
            compiled(M, out)
            np.testing.assert_allclose(out, pin.log3(M), rtol=0, atol=1e-15 * max(1, angle),
                                       err_msg=f"angle {angle}")
