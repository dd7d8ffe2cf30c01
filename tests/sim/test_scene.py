"""Geometric contact on the MuJoCo engine: environment type scene (issue 15)."""

import numpy as np
import pinocchio as pin
import pytest

from rtdic.errors import ConfigError
from rtdic.experiments import load_experiment
from rtdic.sim.mujoco_engine import MujocoEngine
from rtdic.sim.scene import Scene, SceneBody, Tool
from tests.helpers import CONFIGS

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def table_runs():
    """The panda_table study's model-based controller for 0.4 s, with μ = 0.5 and μ = 0."""
    out = {}
    for mu in (0.5, 0.0):
        exp = load_experiment(CONFIGS / "panda_table.yaml", [
            "duration=0.4", "metrics.steady_from=0.2", f"environment.friction={mu}",
            "plant.force_noise_std=0.5", "plant.seed=3"])
        out[mu] = exp.run(["impedance"]).logs["impedance"]
    return out


def _table_engine(panda_robot, q0, depth, mu=0.5, model="coulomb"):
    """The Panda's engine with a table whose top is ``depth`` [m] into the tool at ``q0``."""
    p0 = panda_robot.placement(q0).translation
    table = SceneBody("table", "box", np.array([0.3, 0.3, 0.02]),
                      p0 + np.array([0.0, 0.0, -0.01 - 0.02 + depth]), np.eye(3))
    return MujocoEngine(panda_robot, Scene(3, (table,), Tool("sphere", 0.01), mu,
                                           friction_model=model))


@pytest.mark.parametrize("model", ["mujoco", "coulomb"])
def test_contact_wrench_is_the_contact_force_on_the_joints(panda_robot, model):
    """``Jᵀ`` of the reported tool wrench is the contact's joint-space force.

    MuJoCo's friction cone: its constraint force; rtdic's Coulomb law: the (frictionless)
    constraint force plus the friction applied to the tool's body (``xfrc_applied``).
    """
    q0, rng = panda_robot.q_neutral, np.random.default_rng(2)
    eng = _table_engine(panda_robot, q0, depth=0.002, model=model)
    p, R, vel, qdd = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(7)
    w, J = np.zeros(6), np.zeros((6, 7))
    applied = []
    for _ in range(5):
        v = rng.normal(scale=0.05, size=7)
        eng.kinematics(q0, v, p, R, vel)
        tau = pin.computeGeneralizedGravity(panda_robot.model, panda_robot.data, q0)
        tau = tau + rng.normal(size=7)
        eng.forward_dynamics(tau, np.zeros(6), qdd)
        eng.contact_wrench(w)
        eng.frame_jacobian(J)
        assert w[2] > 0.0  # the table pushes the tool up
        d, b = eng.data, eng.body
        friction = np.zeros(7)
        mujoco.mj_applyFT(eng.model, d, d.xfrc_applied[b, :3].copy(),
                          d.xfrc_applied[b, 3:].copy(), d.xipos[b].copy(), b, friction)
        applied.append(np.abs(friction).max())
        assert np.allclose(J.T @ w, eng.data.qfrc_constraint + friction, rtol=1e-9, atol=1e-9)
    # the Coulomb law acts from the second pass on (the first has no contact state yet)
    assert (max(applied) > 1e-3) == (model == "coulomb") and applied[0] == 0.0


def test_no_contact_off_the_table(panda_robot):
    """A tool 1 cm above the table top feels no force."""
    eng = _table_engine(panda_robot, panda_robot.q_neutral, depth=-0.01)
    p, R, vel, qdd, w = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(7), np.ones(6)
    eng.kinematics(panda_robot.q_neutral, np.zeros(7), p, R, vel)
    eng.forward_dynamics(np.zeros(7), np.zeros(6), qdd)
    eng.contact_wrench(w)
    assert not w.any()


def test_friction_force_stays_in_the_cone(table_runs):
    """With μ = 0.5 the tangential force stays at μ F_n while sliding; the table only pushes.

    rtdic's Coulomb law uses the normal force of the previous forward pass: within the impact
    (t < 0.05 s) ``|F_t|`` may exceed ``μ F_n`` by 1.4 %, after it stays below.
    """
    log = table_runs[0.5].arrays
    F, t = log["F_e"], log["t"]
    assert F[:, 2].min() >= 0.0 and F[:, 2].max() > 5.0
    ratio = np.linalg.norm(F[:, :2], axis=1) / (0.5 * np.maximum(F[:, 2], 1e-300))
    touching = F[:, 2] > 0.0
    assert ratio[touching].max() <= 1.02 and ratio[touching & (t >= 0.05)].max() <= 1.0
    assert np.median(ratio[touching & (t >= 0.2)]) > 0.95  # sliding: F_t = μ F_n tanh(v/v_s)


def test_frictionless_table_pushes_along_its_normal(table_runs):
    """With μ = 0 the contact force is normal: no tangential force, no moment about the TCP."""
    F = table_runs[0.0].arrays["F_e"]
    assert F[:, 2].max() > 5.0
    assert np.abs(F[:, [0, 1, 3, 4, 5]]).max() <= 1e-9 * F[:, 2].max()


def test_measured_force_is_the_engine_force_plus_the_noise(table_runs):
    """F_e_measured = F_e + noise of plant.force_noise_std on the force rows, none on moments."""
    log = table_runs[0.5].arrays
    noise = log["F_e_measured"] - log["F_e"]
    assert 0.4 < noise[:, :3].std() < 0.6
    assert not noise[:, 3:].any()


def test_scene_is_recorded_as_run_on_mujoco(table_runs):
    """The run log says the MuJoCo engine ran, in the compiled loop (MuJoCo by address)."""
    info = table_runs[0.0].info["backend"]
    assert info["engine"]["used"] == "mujoco" and info["plant"]["used"] == "compiled"


def test_scene_needs_the_mujoco_engine():
    """Environment type scene on the pinocchio engine is a clear configuration error."""
    with pytest.raises(ConfigError, match="needs plant.engine: mujoco"):
        load_experiment(CONFIGS / "panda_table.yaml", ["plant.engine=pinocchio",
                                                         "plant.integrator=rk4"])
    with pytest.raises(ConfigError, match="^plant: plant.integrator mujoco_implicitfast is "
                                          "MuJoCo's own: it needs plant.engine: mujoco"):
        load_experiment(CONFIGS / "panda_table.yaml", ["plant.engine=pinocchio"])
