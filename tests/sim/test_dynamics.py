"""Tests of rtdic.sim.dynamics: the chain ABA and frame kinematics against Pinocchio, the plant.

The chain functions are plain Python in the numba subset; here they run uncompiled on a
handful of states (the compiled loop runs their compiled twins, compared in the closed loop
below and in ``test_backends.py``).
"""

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.controllers import Controller, TargetImpedance
from rtdic.errors import BackendError, ParameterError, RtdicError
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
from rtdic.sim.plant import OWN_INTEGRATORS, Plant, PlantSettings
from rtdic.sim.trajectory import Constant, Cosine, TaskTrajectory

ROOT = Path(__file__).parents[2]
TWO_LINK = ROOT / "robots" / "two_link" / "two_link.urdf"
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
TWO_LINK_Q0 = np.array([0.6, 1.9])
CHAIN_ONLY = (
    "two_link: joint 'joint2' is a JointModelRUBZ (nq = 2, nv = 1); the compiled plant models "
    "only 1-DoF revolute or prismatic joints (RX/RY/RZ, RevoluteUnaligned, PX/PY/PZ, "
    "PrismaticUnaligned)"
)


@pytest.fixture(scope="module")
def robots(two_link_robot, ur5_robot, panda_robot):
    return {"two_link": two_link_robot, "ur5": ur5_robot, "panda": panda_robot}


def _tree_robot(rng):
    """A branched tree of unaligned, aligned and prismatic joints with armature."""
    model = pin.Model()
    model.gravity.linear = np.array([0.3, -2.0, -9.81])
    kinds = [
        pin.JointModelRevoluteUnaligned(*(a := rng.normal(size=3)) / np.linalg.norm(a)),
        pin.JointModelPrismaticUnaligned(*(b := rng.normal(size=3)) / np.linalg.norm(b)),
        pin.JointModelRY(), pin.JointModelPZ(), pin.JointModelRX(),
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
        q = rng.uniform(-np.pi, np.pi, model.nq)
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


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_chain_aba_and_frame_kinematics_match_pinocchio(robots, name):
    """Chain ABA equals pin.aba(τ + Jᵀ w); frame pose, velocity, acceleration and J match."""
    _check_chain(robots[name], np.random.default_rng(7))


def test_chain_matches_pinocchio_on_branched_tree_with_armature():
    """Unaligned, prismatic joints, a side branch and armature also match Pinocchio."""
    rng = np.random.default_rng(11)
    robot = _tree_robot(rng)
    _check_chain(robot, rng)
    eng = _engine(robot)  # the side branch (joint j2, velocity index 1) does not move the EE
    q, J6 = rng.normal(size=robot.nq), np.zeros((6, robot.nv))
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


def _hold(robot, q0, q_ref, env, backend, integrator="rk4", intervals=100):
    """``intervals`` control intervals of 10 plant steps of a joint PD on ``backend``."""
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
    ctrl = _JointPd(robot, T, q_ref)
    log = simulate(plant, ctrl, trajectory, impedance, intervals * T, q0, np.zeros(robot.nv))
    assert not log.diverged, log.reason
    assert len(log.arrays["t"]) == intervals + 1
    return plant, log


CASES = [
    ("two_link", "none"), ("two_link", "spring_unilateral"), ("two_link", "spring_damped"),
    ("two_link", "spring_bilateral"), ("panda", "none"), ("panda", "plane"),
]


@pytest.mark.parametrize("integrator", OWN_INTEGRATORS)
@pytest.mark.parametrize(("name", "env_kind"), CASES)
def test_compiled_plant_matches_pinocchio_plant(robots, name, env_kind, integrator):
    """100 intervals of 10 steps give the same (q, v, ẍ, F_e) on the chain ABA and Pinocchio."""
    robot = robots[name]
    q0 = PANDA_Q0 if name == "panda" else TWO_LINK_Q0
    p0 = robot.placement(q0).translation[list(robot.task.axes)].copy()
    env = _environment(env_kind, p0)
    runs = {b: _hold(robot, q0, q0, env, b, integrator) for b in ("compiled", "python")}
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
    xml = TWO_LINK.read_text().replace(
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


def test_continuous_joint_is_not_a_chain(continuous_robot):
    """A continuous joint (nq = 2, nv = 1) is refused by the chain model with the joint named."""
    assert (continuous_robot.nq, continuous_robot.nv) == (3, 2)
    with pytest.raises(RtdicError, match=f"^{re.escape(CHAIN_ONLY)}$"):
        ChainModel.from_robot(continuous_robot)


def test_continuous_joint_refuses_the_compiled_plant(continuous_robot):
    """backend="compiled" raises BackendError with the reason."""
    settings = PlantSettings(backend="compiled")
    message = f"plant: the compiled backend cannot run this: {CHAIN_ONLY}"
    with pytest.raises(BackendError, match=f"^{re.escape(message)}$"):
        Plant(continuous_robot, settings, NoContact(2), Disturbance("none", 2))


def test_continuous_joint_auto_plant_uses_pinocchio_and_says_why(continuous_robot):
    """The "auto" plant falls back to Pinocchio, says why, and moves as the revolute arm."""
    plant = Plant(continuous_robot, PlantSettings(), NoContact(2), Disturbance("none", 2))
    assert (plant.backend.requested, plant.backend.used) == ("auto", "python")
    assert plant.backend.reason == f"compiled backend not applicable: {CHAIN_ONLY}"
    assert "joint 'joint2'" in plant.backend.reason and plant.chain is None
    # the same arm with joint 2 as (cos, sin): the same motion, run on the other engine
    revolute = rtdic.Robot.from_urdf(TWO_LINK, "tip", ["x", "y"], gravity=[0, -9.8, 0])
    p0 = revolute.placement(TWO_LINK_Q0).translation[:2].copy()
    env = _environment("spring_damped", p0)
    as_continuous = np.array([0.6, np.cos(1.9), np.sin(1.9)])
    q_ref = np.array([0.5, 2.0])
    _, log_r = _hold(revolute, TWO_LINK_Q0, q_ref, env, "compiled")
    plant_c, log_c = _hold(continuous_robot, as_continuous, [0.5, np.cos(2.0), np.sin(2.0)],
                           env, "auto")
    assert plant_c.backend.used == "python" and log_c.arrays["q"].shape == (101, 3)
    a, b = log_r.arrays, log_c.arrays
    assert np.abs(a["v"]).max() > 0.01 and np.any(a["F_e"] != 0.0)
    angle = np.arctan2(b["q"][:, 2], b["q"][:, 1])
    np.testing.assert_allclose(np.c_[b["q"][:, 0], angle], a["q"], rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(b["q"][:, 1:], axis=1), 1.0, rtol=0.0, atol=1e-12)
    for key in ("v", "tau", "x", "xddot", "F_e"):
        scale = max(1.0, np.abs(a[key]).max())
        np.testing.assert_allclose(b[key], a[key], rtol=0.0, atol=1e-9 * scale, err_msg=key)
