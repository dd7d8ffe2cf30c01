"""Tests of rtdic.model.robot: loading, the two-link model against its closed form, input errors."""

import re

import numpy as np
import pytest

import rtdic
from tests.helpers import TWO_LINK_URDF

M1, M2, L1, L2, G = 0.8, 0.7, 0.6, 0.5, 9.8


@pytest.fixture(scope="module")
def two_link():
    return rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "y"], gravity=[0, -G, 0])


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(20240501)
    q = rng.uniform(-np.pi, np.pi, size=(50, 2))
    v = rng.uniform(-3.0, 3.0, size=(50, 2))
    # q2 = 0 (stretched arm) is singular for the Cartesian model: keep away from it.
    q[:, 1] = np.where(np.abs(np.sin(q[:, 1])) < 0.05, q[:, 1] + 0.3, q[:, 1])
    return list(zip(q, v, strict=True))


def closed_form_M(q):
    c2 = np.cos(q[1])
    m11 = (M1 + M2) * L1**2 + M2 * L2**2 + 2 * M2 * L1 * L2 * c2
    m12 = M2 * L2**2 + M2 * L1 * L2 * c2
    return np.array([[m11, m12], [m12, M2 * L2**2]])


def closed_form_g(q):
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(M1 + M2) * G * L1 * c1 + M2 * G * L2 * c12, M2 * G * L2 * c12])


def closed_form_coriolis(q, v):
    h = M2 * L1 * L2 * np.sin(q[1])
    return np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])


def test_two_link_loads_with_expected_sizes(two_link):
    """The bundled two-link arm has two joints, the tip frame and an x-y task."""
    assert (two_link.nq, two_link.nv) == (2, 2)
    assert two_link.ee_frame == "tip"
    assert two_link.task.names == ("x", "y")
    assert not two_link.is_redundant
    np.testing.assert_array_equal(two_link.model.gravity.linear, [0.0, -G, 0.0])


def test_two_link_mass_matrix_closed_form(two_link, states):
    """M(q) equals eq. 52 (point masses at the link ends) at 50 random states."""
    for q, v in states:
        cm = two_link.cartesian_model(q, v)
        np.testing.assert_allclose(cm.M, closed_form_M(q), rtol=0, atol=1e-10)


def test_two_link_gravity_closed_form(two_link, states):
    """g(q) equals eq. 54 with g = 9.8 m/s² along −y at 50 random states."""
    for q, v in states:
        cm = two_link.cartesian_model(q, v)
        np.testing.assert_allclose(cm.g, closed_form_g(q), rtol=0, atol=1e-10)


def test_two_link_coriolis_vector_textbook(two_link, states):
    """C(q, q̇) q̇ equals the textbook two-link Coriolis vector at 50 random states."""
    for q, v in states:
        cm = two_link.cartesian_model(q, v)
        np.testing.assert_allclose(cm.C @ v, closed_form_coriolis(q, v), rtol=0, atol=1e-10)


def test_two_link_joint_matrices_are_skew_consistent(two_link, states):
    """Pinocchio's C satisfies Ṁ = C + Cᵀ, with Ṁ from the closed-form M along q + v t."""
    eps = 1e-6
    for q, v in states[:10]:
        cm = two_link.cartesian_model(q, v)
        m_dot = (closed_form_M(q + eps * v) - closed_form_M(q - eps * v)) / (2 * eps)
        np.testing.assert_allclose(m_dot, cm.C + cm.C.T, rtol=0, atol=1e-8)


def test_two_link_tip_position_closed_form(two_link, states):
    """Task coordinates equal eq. 52: x = l1 cos q1 + l2 cos(q1+q2), y likewise with sin."""
    for q, v in states:
        kin = two_link.kinematics(q, v)
        expected = [
            L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]),
            L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1]),
        ]
        np.testing.assert_allclose(kin.x, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(kin.xdot, kin.J @ v, rtol=0, atol=1e-12)


def test_q_neutral_is_read_only(two_link):
    """The held reference posture cannot be modified in place by a caller."""
    with pytest.raises(ValueError, match="read-only"):
        two_link.q_neutral[0] = 1.0


def test_unknown_frame_lists_frames(two_link):
    """An unknown end-effector frame raises FrameError naming it and every frame of the model."""
    frames = ", ".join(two_link.frame_names)
    msg = f"unknown end-effector frame 'hand'; the model has: {frames}"
    with pytest.raises(rtdic.FrameError, match=f"^{re.escape(msg)}$") as info:
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "hand", ["x", "y"], gravity=[0, -G, 0])
    assert info.value.frame == "hand"
    assert info.value.available == two_link.frame_names


def test_unknown_task_axis():
    """A task axis other than x, y, z raises TaskSpaceError listing the valid axes."""
    msg = "unknown task axis 'w': valid axes are ['x', 'y', 'z'] (or use task 'position' / 'pose')"
    with pytest.raises(rtdic.TaskSpaceError, match=f"^{re.escape(msg)}$"):
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "w"], gravity=[0, -G, 0])


def test_unknown_task_name():
    """A task string other than 'position' or 'pose' raises TaskSpaceError."""
    with pytest.raises(rtdic.TaskSpaceError, match=re.escape("unknown task 'orientation'")):
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", "orientation")


@pytest.mark.parametrize(
    ("q", "v", "name", "expected", "actual"),
    [
        (np.zeros(3), np.zeros(2), "q", (2,), (3,)),
        (np.zeros(2), np.zeros(1), "v", (2,), (1,)),
        (np.zeros((2, 1)), np.zeros(2), "q", (2,), (2, 1)),
    ],
)
def test_wrong_state_length(two_link, q, v, name, expected, actual):
    """A wrong-length q or v raises DimensionError with the expected and actual shapes."""
    msg = f"{name} must have shape {expected}, got {actual}"
    with pytest.raises(rtdic.DimensionError, match=f"^{re.escape(msg)}$") as info:
        two_link.cartesian_model(q, v)
    assert (info.value.expected, info.value.actual) == (expected, actual)


def test_nan_state_rejected(two_link):
    """A state with NaN raises RtdicError instead of propagating NaN torques."""
    with pytest.raises(rtdic.RtdicError, match="q contains NaN or infinite values"):
        two_link.cartesian_model(np.array([0.1, np.nan]), np.zeros(2))


def test_repeated_task_axis():
    """A task that names an axis twice raises TaskSpaceError."""
    with pytest.raises(rtdic.TaskSpaceError, match=re.escape("task axes repeat: ['x', 'x']")):
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "x"])


def test_empty_frame_name(two_link):
    """An empty end-effector frame name raises FrameError (not Pinocchio's first frame)."""
    with pytest.raises(rtdic.FrameError, match=r"^unknown end-effector frame ''; the model has: "):
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "", ["x", "y"])


def test_gravity_wrong_shape():
    """A gravity vector that is not 3-D raises DimensionError with both shapes."""
    msg = "gravity must have shape (3,), got (2,)"
    with pytest.raises(rtdic.DimensionError, match=f"^{re.escape(msg)}$"):
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "y"], gravity=[0, -G])


def test_missing_file(tmp_path):
    """A URDF path that does not exist raises UrdfError 'file not found' naming the path."""
    path = tmp_path / "nope.urdf"
    with pytest.raises(rtdic.UrdfError, match=f"^{re.escape(str(path))}: file not found$"):
        rtdic.Robot.from_urdf(path, "tip", ["x", "y"])


def test_task_larger_than_robot():
    """A pose task (6 coordinates) on the 2-joint arm raises RtdicError."""
    msg = (
        "two_link: task ['x', 'y', 'z', 'rx', 'ry', 'rz'] has 6 coordinates but the robot has "
        "only 2 joints; choose fewer task axes"
    )
    with pytest.raises(rtdic.RtdicError, match=f"^{re.escape(msg)}$"):
        rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", "pose", gravity=[0, -G, 0])


def test_unknown_example_robot_lists_robots():
    """Robot.from_example with an unknown name raises RtdicError listing the available robots."""
    msg = r"^unknown example robot 'nonexistent'; available: \["
    with pytest.raises(rtdic.RtdicError, match=msg) as info:
        rtdic.Robot.from_example("nonexistent")
    assert "'ur5'" in str(info.value) and "'panda'" in str(info.value)


def test_example_defaults():
    """UR5 uses tool0 with 6 joints; Panda uses its TCP with the fingers locked (7 joints)."""
    ur5 = rtdic.Robot.from_example("ur5", task="pose")
    assert (ur5.ee_frame, ur5.nv, ur5.task.dim) == ("tool0", 6, 6)
    assert not ur5.is_redundant
    panda = rtdic.Robot.from_example("panda", task="pose")
    assert (panda.ee_frame, panda.nv, panda.task.dim) == ("panda_hand_tcp", 7, 6)
    assert panda.is_redundant
    assert "panda_finger_joint1" not in list(panda.model.names)


@pytest.mark.parametrize("v", [None, "0", object(), np.array(["a", "b"])], ids=repr)
def test_cartesian_model_refuses_a_velocity_that_is_not_an_array(two_link, v):
    """Issue 20 traceback 2: cartesian_model(q, None) is a ParameterError naming v."""
    with pytest.raises(rtdic.ParameterError, match="^v must"):
        two_link.cartesian_model(np.array([0.3, 1.2]), v)
    with pytest.raises(rtdic.ParameterError, match="^v must"):
        two_link.check_state(np.array([0.3, 1.2]), v)
