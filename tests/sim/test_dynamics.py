"""Tests of rtdic.sim.dynamics: the chain ABA and frame kinematics against Pinocchio, the plant.

The chain functions are plain Python in the numba subset; here they run uncompiled on a
handful of states (the compiled loop runs their compiled twins, compared in the closed loop
below and in ``test_backends.py``). Continuous joints (``q = (cos θ, sin θ)``) are chain joints;
a spherical one is not, and its robot runs on Pinocchio in the python loop.
"""

import re

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.controllers import Controller, TargetImpedance
from rtdic.errors import BackendError, ParameterError, RtdicError
from rtdic.sim.chain import CIRCLE, PLAIN
from rtdic.sim.dynamics import (
    ChainHandle,
    ChainModel,
    chain_forward_dynamics,
    chain_frame_acceleration,
    chain_frame_jacobian,
    chain_kinematics,
    pack_chain,
    spatial_inertia,
)
from rtdic.sim.environment import Disturbance, NoContact, PlaneWall, SpringWall
from rtdic.sim.loop import simulate
from rtdic.sim.plant import OWN_INTEGRATORS, PYTHON_LOOP_COST, Plant, PlantSettings
from rtdic.sim.trajectory import Constant, Cosine, TaskTrajectory
from tests.helpers import TWO_LINK_URDF

PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
TWO_LINK_Q0 = np.array([0.6, 1.9])
#: The Bravo 7 study's posture (angles; the continuous joints' (cos, sin) from pin.integrate).
BRAVO_ANGLES = np.array([0.0, 2.3, 1.06, 0.0, 1.57, 0.0])
CHAIN_ONLY = (
    "ball: joint 'j2' is a JointModelSpherical (nq = 4, nv = 3), not modelled by the compiled "
    "chain (it models revolute (RX/RY/RZ, RevoluteUnaligned), continuous (RUBX/RUBY/RUBZ, "
    "RevoluteUnboundedUnaligned) and prismatic (PX/PY/PZ, PrismaticUnaligned) joints)"
)


@pytest.fixture(scope="module")
def bravo_robot():
    """The Reach Bravo 7: six joints, four of them continuous (nq = 9, nv = 6)."""
    return rtdic.Robot.from_example("bravo7_no_ee", task="pose")


@pytest.fixture(scope="module")
def robots(two_link_robot, ur5_robot, panda_robot, bravo_robot, continuous_robot):
    return {"two_link": two_link_robot, "ur5": ur5_robot, "panda": panda_robot,
            "bravo": bravo_robot, "two_link_continuous": continuous_robot}


def _configuration(robot, angles):
    """``q`` from one angle (or position) per DOF: ``pin.integrate`` from neutral."""
    return _configuration_of(robot.model, angles)


def _configuration_of(model, angles):
    return pin.integrate(model, pin.neutral(model), np.asarray(angles, float))


def _unaligned_continuous(axis):
    """A continuous joint about ``axis`` (RevoluteUnboundedUnaligned, from a URDF)."""
    a = " ".join(f"{x:.17g}" for x in np.asarray(axis) / np.linalg.norm(axis))
    inertial = ('<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
                'iyz="0"/></inertial>')
    xml = (f'<robot name="u"><link name="a"/><link name="b">{inertial}</link><joint name="j" '
           f'type="continuous"><parent link="a"/><child link="b"/><axis xyz="{a}"/></joint>'
           '</robot>')
    return pin.buildModelFromXML(xml).joints[1]


def _tree_robot(rng, continuous=False):
    """A branched tree of unaligned, aligned and prismatic joints with armature.

    ``continuous``: joints 1, 3 and 5 continuous (unaligned, RUBY, RUBX) instead of revolute.
    """
    model = pin.Model()
    model.gravity.linear = np.array([0.3, -2.0, -9.81])
    a = rng.normal(size=3)
    kinds = [
        _unaligned_continuous(a) if continuous
        else pin.JointModelRevoluteUnaligned(*a / np.linalg.norm(a)),
        pin.JointModelPrismaticUnaligned(*(b := rng.normal(size=3)) / np.linalg.norm(b)),
        pin.JointModelRUBY() if continuous else pin.JointModelRY(), pin.JointModelPZ(),
        pin.JointModelRUBX() if continuous else pin.JointModelRX(),
    ]
    parents = [0, 1, 1, 3, 4]  # joint 2 is a side branch; the end effector hangs on joint 5
    for k, (joint, parent) in enumerate(zip(kinds, parents, strict=True)):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.3)
        jid = model.addJoint(parent, joint, placement, f"j{k + 1}")
        a = rng.normal(size=(3, 3))
        inertia = pin.Inertia(rng.uniform(0.5, 2.0), rng.normal(size=3) * 0.2, a @ a.T + np.eye(3))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
    tip = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3) * 0.2)
    model.addFrame(pin.Frame("ee", 5, 0, tip, pin.FrameType.OP_FRAME))
    model.armature = rng.uniform(0.0, 0.2, size=model.nv)
    return rtdic.Robot(model, "ee", "position", name="tree")


def _ball_robot():
    """A base yaw joint, a spherical shoulder and an elbow: a joint the chain does not model."""
    model = pin.Model()
    parent = 0
    for k, joint in enumerate((pin.JointModelRZ(), pin.JointModelSpherical(), pin.JointModelRY())):
        parent = model.addJoint(parent, joint, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])),
                                f"j{k + 1}")
        model.appendBodyToJoint(parent, pin.Inertia(1.0, np.array([0.1, 0.0, 0.15]),
                                                    np.eye(3) * 0.01), pin.SE3.Identity())
    model.addFrame(pin.Frame("ee", parent, 0, pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.0])),
                             pin.FrameType.OP_FRAME))
    return rtdic.Robot(model, "ee", "position", name="ball",
                       q_neutral=_configuration_of(model, [0.2, 0.3, 0.5, -0.4, 1.2]))


def _engine(robot):
    """The chain engine of ``robot`` on freshly packed buffers (uncompiled)."""
    chain = ChainModel.from_robot(robot)
    frame = robot.model.frames[robot.frame_id]
    return ChainHandle(*pack_chain(chain, np.asarray(frame.placement.rotation)))


def _check_chain(robot, rng, n_states=20):
    """ABA with an EE wrench, frame placement, velocity, acceleration, Jacobian vs Pinocchio."""
    model, data, fid = robot.model, robot.model.createData(), robot.frame_id
    eng = _engine(robot)
    p, R, vel, acc = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(6)
    qdd, J6 = np.zeros(model.nv), np.zeros((6, model.nv))
    for _ in range(n_states):
        q = _configuration(robot, rng.uniform(-2 * np.pi, 2 * np.pi, model.nv))
        v, tau = rng.normal(size=model.nv) * 2.0, rng.normal(size=model.nv) * 5.0
        wrench = rng.normal(size=6) * 10.0
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        placement = data.oMf[fid]
        expected = pin.aba(model, data, q, v, tau + J.T @ wrench)
        pin.forwardKinematics(model, data, q, v, expected)
        expected_acc = pin.getFrameClassicalAcceleration(model, data, fid,
                                                         pin.LOCAL_WORLD_ALIGNED).vector
        chain_kinematics(eng, q, v, p, R, vel)
        chain_forward_dynamics(eng, tau, wrench, qdd)
        chain_frame_acceleration(eng, qdd, acc)
        chain_frame_jacobian(eng, J6)
        scale = max(1.0, np.abs(expected).max())
        np.testing.assert_allclose(qdd, expected, rtol=0.0, atol=1e-10 * scale)
        np.testing.assert_allclose(p, placement.translation, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(R, placement.rotation, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(vel, J @ v, rtol=0.0, atol=1e-12 * max(1.0, np.abs(J @ v).max()))
        scale = max(1.0, np.abs(expected_acc).max())
        np.testing.assert_allclose(acc, expected_acc, rtol=0.0, atol=1e-10 * scale)
        np.testing.assert_allclose(J6, J, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda", "bravo", "two_link_continuous"])
def test_chain_aba_and_frame_kinematics_match_pinocchio(robots, name):
    """Chain ABA equals pin.aba(τ + Jᵀ w); frame pose, velocity, acceleration and J match.

    Also with continuous joints (the Bravo: four of six), at angles beyond ±π.
    """
    _check_chain(robots[name], np.random.default_rng(7))


@pytest.mark.parametrize("continuous", [False, True], ids=["revolute", "continuous"])
def test_chain_matches_pinocchio_on_branched_tree_with_armature(continuous):
    """Unaligned, prismatic (and continuous) joints, a side branch and armature match Pinocchio."""
    rng = np.random.default_rng(11)
    robot = _tree_robot(rng, continuous)
    assert robot.nq == robot.nv + (3 if continuous else 0)
    _check_chain(robot, rng)
    eng = _engine(robot)  # the side branch (joint j2, velocity index 1) does not move the EE
    q, J6 = _configuration(robot, rng.normal(size=robot.nv) * 3), np.zeros((6, robot.nv))
    chain_kinematics(eng, q, np.zeros(robot.nv), np.zeros(3), np.zeros((3, 3)), np.zeros(6))
    chain_frame_jacobian(eng, J6)
    np.testing.assert_array_equal(J6[:, 1], 0.0)
    assert np.all(np.abs(J6[:, [0, 2, 3, 4]]).max(axis=0) > 1e-3)


def test_spatial_inertia_equals_pinocchio(robots):
    """The inertia built from mass, lever and rotational inertia is Inertia.matrix()."""
    model = robots["panda"].model
    chain = ChainModel.from_robot(robots["panda"])
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        expected = inertia.matrix()
        np.testing.assert_allclose(chain.inertia[i], expected, rtol=0.0, atol=1e-14)
        built = spatial_inertia(inertia.mass, np.asarray(inertia.lever),
                                np.asarray(inertia.inertia))
        np.testing.assert_allclose(built, expected, rtol=0.0, atol=1e-14)


# ------------------------------------------------- the closed loop on both plant engines
class _JointPd(Controller):
    """Gravity compensation plus a joint PD towards ``q_ref`` (a plant-test controller)."""

    type_name = "joint_pd"

    def __init__(self, robot, period, q_ref, kp=20.0, kd=2.0):
        super().__init__(robot, period)
        self.q_ref, self.kp, self.kd = np.array(q_ref, float), kp, kd
        self._data = robot.model.createData()

    @property
    def signals(self):
        """No internal signals (the loop then logs ∫η dt as ``s``)."""
        return {}

    def _compute(self, q, v, f_e, x, xdot, xddot, R_d, tau):
        """``τ = g(q) + K_p (q_ref ⊖ q) − K_d q̇`` (the base class checks the inputs)."""
        model = self.robot.model
        g = pin.computeGeneralizedGravity(model, self._data, q)
        tau[:] = g + self.kp * pin.difference(model, q, self.q_ref) - self.kd * v
        return 0


def _environment(kind, p0):
    if kind == "none":
        return NoContact(p0.size)
    if kind.startswith("spring"):
        # penetrated at t = 0 on x (wall fills x > x_e), free on y half the time
        loc = Cosine.create(p0 + [-0.004, 0.002], [0.006, 0.006], [9.0, 13.0], 2)
        damping = np.zeros(0) if kind == "spring_unilateral" else np.array([4.0, 6.0])
        return SpringWall(np.array([800.0, 500.0]), loc, damping=damping,
                          unilateral=kind != "spring_bilateral", direction=np.array([1.0, -1.0]))
    normal = np.array([0.3, -0.2, 1.0])
    loc = Cosine.create(p0 + 0.003 * normal, 0.01, [4.0, 5.0, 7.0], 3)
    return PlaneWall(normal, loc, stiffness=3000.0, damping=15.0)


def _hold(robot, q0, q_ref, env, backend, integrator="rk4", intervals=100, inertial=False):
    """``intervals`` control intervals of 10 plant steps of a joint PD on ``backend``.

    ``inertial``: gains ``K_p = 400 M_ii``, ``K_d = 20 M_ii`` at ``q0`` (a wrist of 1e-4 kg·m²
    would make the default gains unstable at this period).
    """
    settings = PlantSettings(integrator=integrator, backend=backend)
    dist = Disturbance("sine", robot.task.dim, amplitude=0.8, omega=3.0, phase=0.2)
    plant = Plant(robot, settings, env, dist)
    T = 10 * settings.dt
    start = robot.placement(q0)
    trajectory = TaskTrajectory(
        robot.task, Constant(start.translation[list(robot.task.axes)].copy()),
        start.rotation if robot.task.orientation else None,
    )
    impedance = TargetImpedance.create(1.0, 20.0, 100.0, robot.task.dim)
    m_ii = np.diag(pin.crba(robot.model, robot.model.createData(), q0))
    ctrl = _JointPd(robot, T, q_ref, *((400.0 * m_ii, 20.0 * m_ii) if inertial else ()))
    log = simulate(plant, ctrl, trajectory, impedance, intervals * T, q0, np.zeros(robot.nv))
    assert not log.diverged, log.reason
    assert len(log.arrays["t"]) == intervals + 1
    return plant, log


CASES = [
    ("two_link", "none"), ("two_link", "spring_unilateral"), ("two_link", "spring_damped"),
    ("two_link", "spring_bilateral"), ("panda", "none"), ("panda", "plane"), ("bravo", "plane"),
]


@pytest.mark.parametrize("integrator", OWN_INTEGRATORS)
@pytest.mark.parametrize(("name", "env_kind"), CASES)
def test_compiled_plant_matches_pinocchio_plant(robots, name, env_kind, integrator):
    """100 intervals of 10 steps give the same (q, v, ẍ, F_e) on the chain ABA and Pinocchio."""
    robot = robots[name]
    q0 = PANDA_Q0 if name == "panda" else TWO_LINK_Q0
    if name == "bravo":
        q0 = _configuration(robot, BRAVO_ANGLES)
    p0 = robot.placement(q0).translation[list(robot.task.axes)].copy()
    env = _environment(env_kind, p0)
    runs = {b: _hold(robot, q0, q0, env, b, integrator, inertial=name == "bravo")
            for b in ("compiled", "python")}
    assert [runs[b][0].backend.used for b in runs] == ["compiled", "python"]
    (_, a), (_, b) = runs["compiled"], runs["python"]
    a, b = a.arrays, b.arrays
    if env_kind != "none":
        assert np.any(b["F_e"][0] != 0.0)  # in contact from the first sample
    assert np.abs(b["v"]).max() > 0.01  # the arm did move
    np.testing.assert_allclose(a["q"], b["q"], rtol=0.0, atol=1e-9)
    npos = robot.task.n_position  # (orientation rows: log3 may switch branch at θ = π)
    a, b = {**a, "x": a["x"][:, :npos]}, {**b, "x": b["x"][:, :npos]}
    for key in ("v", "xddot", "F_e", "x"):
        scale = max(1.0, np.abs(b[key]).max())
        np.testing.assert_allclose(a[key], b[key], rtol=0.0, atol=1e-9 * scale, err_msg=key)


# ------------------------------------------------------------------------------------ fallback
@pytest.fixture(scope="module")
def continuous_robot(tmp_path_factory):
    """The two-link arm with joint 2 continuous (nq = 3, nv = 2)."""
    xml = TWO_LINK_URDF.read_text().replace(
        '<joint name="joint2" type="revolute">', '<joint name="joint2" type="continuous">'
    )
    path = tmp_path_factory.mktemp("continuous") / "two_link_continuous.urdf"
    path.write_text(xml)
    return rtdic.Robot.from_urdf(path, "tip", ["x", "y"], gravity=[0, -9.8, 0])


def test_unknown_plant_backend_is_refused():
    """A backend name other than auto, compiled or python is a ParameterError."""
    message = "plant: unknown backend 'gpu'; use one of ('auto', 'compiled', 'python')"
    with pytest.raises(ParameterError, match=f"^{re.escape(message)}$"):
        PlantSettings(backend="gpu")


@pytest.fixture(scope="module")
def ball_robot():
    return _ball_robot()


def test_spherical_joint_is_not_a_chain(ball_robot):
    """A spherical joint (nq = 4, nv = 3) is refused by the chain model with the joint named."""
    with pytest.raises(RtdicError, match=f"^{re.escape(CHAIN_ONLY)}$"):
        ChainModel.from_robot(ball_robot)


def test_spherical_joint_refuses_the_compiled_plant(ball_robot):
    """backend="compiled" raises BackendError with the reason."""
    settings = PlantSettings(backend="compiled")
    message = f"plant: the compiled backend cannot run this: {CHAIN_ONLY}"
    with pytest.raises(BackendError, match=f"^{re.escape(message)}$"):
        Plant(ball_robot, settings, NoContact(3), Disturbance("none", 3))


def test_spherical_joint_auto_plant_runs_the_python_loop_and_says_what_it_costs(ball_robot):
    """The "auto" plant falls back to Pinocchio: the reason names the joint and the cost.

    The loop runs (its null-space drift ``q ⊖ q0`` is NaN: the configuration layout does not
    model a spherical joint's quaternion).
    """
    plant = Plant(ball_robot, PlantSettings(), NoContact(3), Disturbance("none", 3))
    assert (plant.backend.requested, plant.backend.used) == ("auto", "python")
    assert plant.backend.reason == f"python loop (~20x slower): {CHAIN_ONLY}"
    assert plant.backend.reason.startswith(PYTHON_LOOP_COST) and plant.chain is None
    q0 = ball_robot.q_neutral.copy()
    _, log = _hold(ball_robot, q0, q0, NoContact(3), "auto", intervals=20)
    assert np.isnan(log.arrays["nullspace_drift"]).all()
    np.testing.assert_allclose(np.linalg.norm(log.arrays["q"][:, 1:5], axis=1), 1.0, atol=1e-12)


def test_continuous_joint_is_a_chain_joint(continuous_robot):
    """A continuous joint (nq = 2, nv = 1) is a chain joint: its (cos, sin) pair in the layout."""
    assert (continuous_robot.nq, continuous_robot.nv) == (3, 2)
    chain = ChainModel.from_robot(continuous_robot)
    np.testing.assert_array_equal(chain.dofs, [[PLAIN, CIRCLE], [0, 1]])
    plant = Plant(continuous_robot, PlantSettings(backend="compiled"), NoContact(2),
                  Disturbance("none", 2))
    assert plant.backend.used == "compiled" and plant.chain is not None


@pytest.mark.parametrize("backend", ["compiled", "python"])
def test_continuous_joint_moves_as_the_revolute_arm(continuous_robot, backend):
    """The two-link arm with joint 2 as (cos, sin), on either plant, moves as the revolute arm."""
    revolute = rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "y"], gravity=[0, -9.8, 0])
    p0 = revolute.placement(TWO_LINK_Q0).translation[:2].copy()
    env = _environment("spring_damped", p0)
    as_continuous = np.array([0.6, np.cos(1.9), np.sin(1.9)])
    q_ref = np.array([0.5, 2.0])
    _, log_r = _hold(revolute, TWO_LINK_Q0, q_ref, env, "compiled")
    plant_c, log_c = _hold(continuous_robot, as_continuous, [0.5, np.cos(2.0), np.sin(2.0)],
                           env, backend)
    assert plant_c.backend.used == backend and log_c.arrays["q"].shape == (101, 3)
    a, b = log_r.arrays, log_c.arrays
    assert np.abs(a["v"]).max() > 0.01 and np.any(a["F_e"] != 0.0)
    angle = np.arctan2(b["q"][:, 2], b["q"][:, 1])
    np.testing.assert_allclose(np.c_[b["q"][:, 0], angle], a["q"], rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(b["q"][:, 1:], axis=1), 1.0, rtol=0.0, atol=1e-12)
    for key in ("v", "tau", "x", "xddot", "F_e"):
        scale = max(1.0, np.abs(a[key]).max())
        np.testing.assert_allclose(b[key], a[key], rtol=0.0, atol=1e-9 * scale, err_msg=key)
