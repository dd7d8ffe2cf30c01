"""Tests of rtdic.fastplant: compiled ABA, contact and integrators against the Python plant."""

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.sim.environment import Disturbance, NoContact, PlaneWall, SpringWall
from rtdic.errors import RtdicError
from rtdic.fastplant import FastPlantModel, aba_ext, environment_params
from rtdic.sim.loop import INTEGRATORS, Plant, PlantSettings
from rtdic.sim.trajectory import Cosine

ROOT = Path(__file__).parents[2]
TWO_LINK = ROOT / "robots" / "two_link" / "two_link.urdf"
PANDA_Q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.fixture(scope="module")
def robots():
    return {
        "two_link": rtdic.Robot.from_urdf(TWO_LINK, "tip", ["x", "y"], gravity=[0, -9.8, 0]),
        "ur5": rtdic.Robot.from_example("ur5", task="pose"),
        "panda": rtdic.Robot.from_example("panda", task="pose"),
    }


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


def _check_aba(robot, rng, n_states=20):
    model, data, fid = robot.model, robot.data, robot.frame_id
    fast = FastPlantModel.from_robot(robot)
    for _ in range(n_states):
        q = rng.uniform(-np.pi, np.pi, model.nq)
        v, tau = rng.normal(size=model.nv) * 2.0, rng.normal(size=model.nv) * 5.0
        wrench = rng.normal(size=6) * 10.0
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        expected = pin.aba(model, data, q, v, tau + J.T @ wrench)
        qdd, p_ee, v_ee = aba_ext(fast, q, v, tau, wrench)
        scale = max(1.0, np.abs(expected).max())
        np.testing.assert_allclose(qdd, expected, rtol=0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(p_ee, data.oMf[fid].translation, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(v_ee, J[:3] @ v, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_aba_matches_pinocchio_with_ee_wrench(robots, name):
    """aba_ext equals pin.aba(τ + Jᵀ w) and the EE position/velocity at random states."""
    _check_aba(robots[name], np.random.default_rng(7))


def test_aba_matches_pinocchio_on_branched_tree_with_armature():
    """Unaligned, prismatic joints, a side branch and armature also match pin.aba."""
    rng = np.random.default_rng(11)
    _check_aba(_tree_robot(rng), rng)


def test_spatial_inertia_equals_pinocchio(robots):
    """The inertia built from mass, lever and rotational inertia is Inertia.matrix()."""
    robot = robots["panda"]
    fast = FastPlantModel.from_robot(robot)
    for i in range(1, robot.model.njoints):
        np.testing.assert_allclose(fast.inertia[i], robot.model.inertias[i].matrix(), atol=1e-14)


# ---------------------------------------------------------------- Plant.advance, fast vs Python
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


CASES = [
    ("two_link", "none"), ("two_link", "spring_unilateral"), ("two_link", "spring_damped"),
    ("two_link", "spring_bilateral"), ("panda", "none"), ("panda", "plane"),
]


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize(("name", "env_kind"), CASES)
def test_fast_advance_matches_python_plant(robots, name, env_kind, integrator):
    """100 intervals of 10 steps give the same (q, v) with fast=True and fast=False."""
    robot = robots[name]
    model, data = robot.model, robot.data
    q0 = PANDA_Q0 if name == "panda" else np.array([0.6, 1.9])
    pin.framesForwardKinematics(model, data, q0)
    p0 = data.oMf[robot.frame_id].translation[list(robot.task.axes)].copy()
    env = _environment(env_kind, p0)
    dist = Disturbance("sine", robot.task.dim, amplitude=0.8, omega=3.0, phase=0.2)
    plants = [
        Plant(robot, PlantSettings(integrator=integrator, fast=fast), env, dist)
        for fast in (True, False)
    ]
    assert [p.fast for p in plants] == [True, False]
    if env_kind != "none":
        assert np.any(plants[1].contact(0.0, q0, np.zeros(model.nv))[0] != 0.0)
    n, T = 10, 10 * plants[0].settings.dt
    finals = []
    for plant in plants:
        q, v = q0.copy(), np.zeros(model.nv)
        for k in range(100):
            tau = pin.computeGeneralizedGravity(model, data, q) + 20.0 * (q0 - q) - 2.0 * v
            q, v = plant.advance(q, v, tau, n, plant.exogenous(k * T, n))
        finals.append((q, v))
    (q_fast, v_fast), (q_py, v_py) = finals
    assert np.abs(v_py).max() > 0.01  # the arm did move
    np.testing.assert_allclose(q_fast, q_py, rtol=0.0, atol=1e-9)
    np.testing.assert_allclose(v_fast, v_py, rtol=0.0, atol=1e-9 * max(1.0, np.abs(v_py).max()))


# ------------------------------------------------------------------------------------ fallback
def test_continuous_joint_falls_back_to_python(robots, tmp_path):
    """A continuous joint (nq = 2, nv = 1) is rejected and the plant uses the Python path."""
    xml = TWO_LINK.read_text().replace(
        '<joint name="joint2" type="revolute">', '<joint name="joint2" type="continuous">'
    )
    path = tmp_path / "two_link_continuous.urdf"
    path.write_text(xml)
    robot = rtdic.Robot.from_urdf(path, "tip", ["x", "y"], gravity=[0, -9.8, 0])
    message = (
        "two_link: joint 'joint2' is a JointModelRUBZ (nq = 2, nv = 1); the fast plant handles "
        "only 1-DoF revolute or prismatic joints (RX/RY/RZ, RevoluteUnaligned, PX/PY/PZ, "
        "PrismaticUnaligned)"
    )
    with pytest.raises(RtdicError, match=f"^{re.escape(message)}$"):
        FastPlantModel.from_robot(robot)
    plant = Plant(robot, PlantSettings(), NoContact(2), Disturbance("none", 2))
    assert not plant.fast
    assert (robot.nq, robot.nv) == (3, 2)
    q, v = pin.neutral(robot.model), np.zeros(robot.nv)
    q1, v1 = plant.advance(q, v, np.zeros(robot.nv), 2, plant.exogenous(0.0, 2))
    assert np.all(np.isfinite(q1)) and q1.shape == (3,) and v1.shape == (2,)


def test_unknown_environment_falls_back_to_python(robots):
    """A subclass of a built-in environment is not compiled (it may override force_from)."""

    class Sticky(NoContact):
        pass

    robot = robots["two_link"]
    with pytest.raises(RtdicError, match="^the fast plant has no model of environment Sticky$"):
        environment_params(Sticky(2), robot.task)
    plant = Plant(robot, PlantSettings(), Sticky(2), Disturbance("none", 2))
    assert not plant.fast
