"""Tests of rtdic.model.cartesian: the Cartesian model (eq. 3–7) against finite differences and ABA.

Finite differences are central with step ``EPS = 1e-6`` (truncation ~1e-12, round-off
~1e-10 on quantities of order one), so FD comparisons use ``atol = 1e-7`` scaled by the
magnitude of the compared quantity; identities that need no FD are checked to ~1e-9.
"""

import ast
import dataclasses
import inspect
import re

import numpy as np
import pinocchio as pin
import pytest

import rtdic
import rtdic.model.cartesian
from tests.helpers import TWO_LINK_URDF

EPS = 1e-6
FD_TOL = 1e-7
N_STATES = 6


def _load(name, task):
    if name == "two_link":
        return rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", task, gravity=[0, -9.8, 0])
    return rtdic.Robot.from_example(name, task=task)


@pytest.fixture(scope="module")
def robots():
    """Every (robot, task) combination of the module, loaded once."""
    combos = [
        ("two_link", ("x", "y")),
        ("ur5", "position"),
        ("ur5", "pose"),
        ("panda", "position"),
        ("panda", "pose"),
    ]
    return {(name, task): _load(name, list(task) if isinstance(task, tuple) else task)
            for name, task in combos}


def random_states(robot, n=N_STATES, seed=7):
    """Seeded random (q, v) within joint limits, away from singular configurations."""
    rng = np.random.default_rng(seed)
    lo = np.maximum(robot.model.lowerPositionLimit, -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit, np.pi)
    out = []
    while len(out) < n:
        q = rng.uniform(lo, hi)
        J = robot.kinematics(q, np.zeros(robot.nv)).J
        s = np.linalg.svd(J, compute_uv=False)
        if s[-1] < 0.05:
            continue
        out.append((q, rng.uniform(-1.0, 1.0, robot.nv)))
    return out


def position(robot, q):
    return robot.placement(q).translation[list(robot.task.axes)]


def rotation(robot, q):
    return robot.placement(q).rotation


def moved(robot, q, v, t):
    return pin.integrate(robot.model, q, t * v)


ALL = [
    ("two_link", ("x", "y")),
    ("ur5", "position"),
    ("ur5", "pose"),
    ("panda", "position"),
    ("panda", "pose"),
]
SQUARE = [("two_link", ("x", "y")), ("ur5", "pose")]
FD_IDS = ["two_link-xy", "ur5-position", "ur5-pose", "panda-position", "panda-pose"]


@pytest.mark.parametrize("key", ALL, ids=FD_IDS)
def test_jacobian_matches_finite_differences(robots, key):
    """Linear rows of J equal FD of x(q); angular rows equal FD of log3(R(q+εv) R(q−εv)ᵀ)/2ε."""
    robot = robots[key]
    n_pos = robot.task.n_position
    for q, _ in random_states(robot):
        cm = robot.cartesian_model(q, np.zeros(robot.nv))
        for direction in np.eye(robot.nv):
            qp, qm = moved(robot, q, direction, EPS), moved(robot, q, direction, -EPS)
            lin = (position(robot, qp) - position(robot, qm)) / (2 * EPS)
            np.testing.assert_allclose(cm.J[:n_pos] @ direction, lin, rtol=0, atol=FD_TOL)
            if robot.task.orientation:
                omega = pin.log3(rotation(robot, qp) @ rotation(robot, qm).T) / (2 * EPS)
                np.testing.assert_allclose(cm.J[n_pos:] @ direction, omega, rtol=0, atol=FD_TOL)


@pytest.mark.parametrize("key", ALL, ids=FD_IDS)
def test_jacobian_derivative_matches_finite_differences(robots, key):
    """J̇ equals the central FD of J(q(t)) along q(t) = q + v t, and ẋ = J q̇."""
    robot = robots[key]
    for q, v in random_states(robot):
        cm = robot.cartesian_model(q, v)
        Jp = robot.cartesian_model(moved(robot, q, v, EPS), v).J
        Jm = robot.cartesian_model(moved(robot, q, v, -EPS), v).J
        fd = (Jp - Jm) / (2 * EPS)
        scale = max(1.0, np.abs(fd).max())
        np.testing.assert_allclose(cm.Jdot, fd, rtol=0, atol=FD_TOL * scale)
        np.testing.assert_allclose(cm.xdot, cm.J @ v, rtol=0, atol=1e-12)


@pytest.mark.parametrize("key", ALL, ids=FD_IDS)
def test_jacobian_same_as_kinematics(robots, key):
    """The Cartesian model and the cheap kinematics query return the same x, ẋ and J."""
    robot = robots[key]
    for q, v in random_states(robot, n=2):
        cm = robot.cartesian_model(q, v)
        kin = robot.kinematics(q, v)
        np.testing.assert_allclose(cm.J, kin.J, rtol=0, atol=1e-14)
        np.testing.assert_allclose(cm.x, kin.x, rtol=0, atol=1e-14)
        np.testing.assert_allclose(cm.xdot, kin.xdot, rtol=0, atol=1e-14)


@pytest.mark.parametrize("key", SQUARE, ids=["two_link-xy", "ur5-pose"])
def test_cartesian_passivity_skew_symmetry(robots, key):
    """Ṁ_x − 2C_x is skew-symmetric for square J (Ṁ_x by central FD along q + v t)."""
    robot = robots[key]
    for q, v in random_states(robot):
        cm = robot.cartesian_model(q, v)
        mp = robot.cartesian_model(moved(robot, q, v, EPS), v).M_x
        mm = robot.cartesian_model(moved(robot, q, v, -EPS), v).M_x
        n = (mp - mm) / (2 * EPS) - 2 * cm.C_x
        scale = max(1.0, np.abs(cm.M_x).max(), np.abs(cm.C_x).max())
        np.testing.assert_allclose(n + n.T, 0.0, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("key", ALL, ids=FD_IDS)
def test_cartesian_dynamics_match_forward_dynamics(robots, key):
    """ẍ = J q̈ + J̇ q̇ with q̈ = ABA(q, v, τ) equals M_x⁻¹(J̄ᵀτ − c_x − g_x) for random τ."""
    robot = robots[key]
    data = robot.model.createData()
    rng = np.random.default_rng(11)
    for q, v in random_states(robot):
        tau = rng.uniform(-5.0, 5.0, robot.nv)
        qdd = pin.aba(robot.model, data, q, v, tau)
        cm = robot.cartesian_model(q, v)
        xdd = cm.J @ qdd + cm.Jdot @ v
        predicted = np.linalg.solve(cm.M_x, cm.J_bar.T @ tau - cm.c_x - cm.g_x)
        np.testing.assert_allclose(predicted, xdd, rtol=1e-9, atol=1e-9 * max(1, abs(xdd).max()))


@pytest.mark.parametrize("key", ALL, ids=FD_IDS)
def test_matrix_coriolis_without_null_space_velocity(robots, key):
    """C_x ẋ = c_x when q̇ = J̄ ẋ has no null-space component."""
    robot = robots[key]
    rng = np.random.default_rng(3)
    for q, _ in random_states(robot):
        J_bar = robot.cartesian_model(q, np.zeros(robot.nv)).J_bar
        v = J_bar @ rng.uniform(-1.0, 1.0, robot.task.dim)
        cm = robot.cartesian_model(q, v)
        scale = max(1.0, np.abs(cm.c_x).max())
        np.testing.assert_allclose(cm.C_x @ cm.xdot, cm.c_x, rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("key", SQUARE, ids=["two_link-xy", "ur5-pose"])
def test_matrix_coriolis_square_any_velocity(robots, key):
    """For square J, C_x ẋ = c_x for every q̇ and J̄ = J⁻¹."""
    robot = robots[key]
    for q, v in random_states(robot):
        cm = robot.cartesian_model(q, v)
        scale = max(1.0, np.abs(cm.c_x).max())
        np.testing.assert_allclose(cm.C_x @ cm.xdot, cm.c_x, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(cm.J_bar @ cm.J, np.eye(robot.nv), rtol=0, atol=1e-9)


def test_matrix_coriolis_differs_with_null_space_velocity(robots):
    """For Panda (redundant) a null-space q̇ makes C_x ẋ differ from c_x (c_x is the exact one)."""
    robot = robots[("panda", "pose")]
    q, v = random_states(robot, n=1)[0]
    cm0 = robot.cartesian_model(q, v)
    v_null = v - cm0.J_bar @ (cm0.J @ v)
    assert np.linalg.norm(cm0.J @ v_null) < 1e-10
    cm = robot.cartesian_model(q, v_null)
    assert np.linalg.norm(cm.C_x @ cm.xdot - cm.c_x) > 1e-3


def test_inertia_is_symmetric_positive_definite(robots):
    """M_x = (J M⁻¹ Jᵀ)⁻¹ is symmetric positive definite; for square J it is J⁻ᵀ M J⁻¹."""
    for key in ALL:
        robot = robots[key]
        for q, v in random_states(robot, n=3):
            cm = robot.cartesian_model(q, v)
            np.testing.assert_array_equal(cm.M_x, cm.M_x.T)
            assert np.linalg.eigvalsh(cm.M_x)[0] > 0
            expected = np.linalg.inv(cm.J @ np.linalg.solve(cm.M, cm.J.T))
            np.testing.assert_allclose(cm.M_x, expected, rtol=1e-8, atol=1e-10)
            np.testing.assert_allclose(cm.g_x, cm.J_bar.T @ cm.g, rtol=0, atol=1e-12)
            if robot.task.dim == robot.nv:
                Jinv = np.linalg.inv(cm.J)
                np.testing.assert_allclose(cm.M_x, Jinv.T @ cm.M @ Jinv, rtol=1e-8, atol=1e-9)


def test_result_is_frozen_dataclass(robots):
    """The Cartesian model is a frozen dataclass with x, ẋ, J, J̇, M_x, C_x, g_x, M, C, g."""
    robot = robots[("two_link", ("x", "y"))]
    cm = robot.cartesian_model(np.array([0.3, 1.0]), np.array([0.1, -0.2]))
    assert isinstance(cm, rtdic.CartesianModel)
    assert dataclasses.is_dataclass(cm)
    names = {f.name for f in dataclasses.fields(cm)}
    assert {"x", "xdot", "J", "Jdot", "M_x", "C_x", "g_x", "M", "C", "g"} <= names
    with pytest.raises(dataclasses.FrozenInstanceError):
        cm.M_x = np.eye(2)  # type: ignore[misc]


def test_stretched_arm_is_singular(robots):
    """At q2 = 0 (arm stretched) cartesian_model raises SingularityError."""
    robot = robots[("two_link", ("x", "y"))]
    msg = r"^task Jacobian is singular: cond\(J M\^-1 J\^T\) = \S+ exceeds 1e\+08; "
    with pytest.raises(rtdic.SingularityError, match=msg) as info:
        robot.cartesian_model(np.array([0.3, 0.0]), np.zeros(2))
    assert info.value.condition > info.value.limit == 1e8


@pytest.mark.parametrize(
    ("q", "v", "message"),
    [
        (np.zeros(3), np.zeros(2), "q must have shape (2,), got (3,)"),
        (np.array([0.1, 1.0]), np.zeros(3), "v must have shape (2,), got (3,)"),
    ],
)
def test_wrong_state_length_through_robot(robots, q, v, message):
    """Robot.cartesian_model raises DimensionError with expected and actual shapes."""
    robot = robots[("two_link", ("x", "y"))]
    with pytest.raises(rtdic.DimensionError, match=f"^{re.escape(message)}$"):
        robot.cartesian_model(q, v)


@pytest.mark.parametrize(
    ("q", "v", "message"),
    [
        (np.zeros(3), np.zeros(2), "q must have shape (2,), got (3,)"),
        (np.array([0.1, 1.0]), np.zeros(1), "v must have shape (2,), got (1,)"),
    ],
)
def test_wrong_state_length_through_function(robots, q, v, message):
    """The module-level cartesian_model raises DimensionError for a wrong-length q or v."""
    robot = robots[("two_link", ("x", "y"))]
    with pytest.raises(rtdic.DimensionError, match=f"^{re.escape(message)}$"):
        rtdic.cartesian_model(robot, q, v)


def test_wrong_state_length_through_kinematics(robots):
    """Robot.kinematics raises DimensionError for a wrong-length q."""
    robot = robots[("two_link", ("x", "y"))]
    with pytest.raises(rtdic.DimensionError, match=re.escape("q must have shape (2,), got (3,)")):
        robot.kinematics(np.zeros(3), np.zeros(2))


def test_no_pseudo_inverse_in_code():
    """The Cartesian model uses no pseudo-inverse (no `pinv` name in the module's code)."""
    tree = ast.parse(inspect.getsource(rtdic.model.cartesian))
    used = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    used |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
    assert not any("pinv" in name for name in used)
    assert "lstsq" not in used


def test_no_pinv_in_source_text():
    """The literal source of rtdic.model.cartesian does not contain the string 'pinv'."""
    assert "pinv" not in inspect.getsource(rtdic.model.cartesian)


# ----------------------------------------------------------- compiled kernel against NumPy
FIELDS = ("x", "xdot", "J", "Jdot", "M_x", "C_x", "g_x", "c_x", "J_bar", "M", "C", "g")


@pytest.mark.parametrize("key", ALL, ids=FD_IDS)
def test_compiled_model_equals_the_python_backend(robots, key):
    """The compiled and the python backend (one source) agree to 1e-12 (1e-15·cond beyond).

    Both run ``law.cartesian.cartesian_terms``; NumPy's and numba's LAPACK calls may round
    differently, so they agree to ~1e-16·cond.
    """
    robot = robots[key]
    for q, v in random_states(robot, n=12, seed=3):
        ref = rtdic.cartesian_model(robot, q, v, backend="python")
        fast = rtdic.cartesian_model(robot, q, v, backend="compiled")
        tol = max(1e-12, 1e-15 * ref.condition)
        for name in FIELDS:
            expected = getattr(ref, name)
            scale = max(1.0, float(np.abs(expected).max()))
            np.testing.assert_allclose(getattr(fast, name), expected, rtol=0.0,
                                       atol=tol * scale, err_msg=name)
        assert fast.condition == pytest.approx(ref.condition, rel=tol)
        assert fast.placement.isApprox(ref.placement, 1e-15)


def test_compiled_model_rejects_nan_state(robots):
    """A NaN joint velocity raises the reference's error, not a silent NaN model."""
    robot = robots[("two_link", ("x", "y"))]
    with pytest.raises(rtdic.RtdicError, match="^v contains NaN or infinite values"):
        rtdic.cartesian_model(robot, np.array([0.3, 1.2]), np.array([np.nan, 0.0]))
