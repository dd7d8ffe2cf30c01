"""The MuJoCo plant engine against rtdic's Pinocchio plant (issue 15)."""

import sys

import numpy as np
import pytest

from rtdic.errors import BackendError, ParameterError
from rtdic.experiments import load_experiment
from rtdic.sim import NoContact, Plant, PlantSettings
from rtdic.sim.environment import Disturbance
from rtdic.sim.mujoco_engine import MujocoEngine, load_mujoco, mujoco_urdf
from tests.conftest import CONFIGS

mujoco = pytest.importorskip("mujoco")


def _runs(config, duration, names, engine):
    """One run per controller of ``names`` on ``engine`` (the plant's python backend)."""
    exp = load_experiment(CONFIGS / config, [
        f"duration={duration}", f"metrics.steady_from={duration / 2}", "plant.backend=python",
        f"plant.engine={engine}"])
    return exp.run(names).logs


def _max_q_difference(config, duration, names):
    """Largest joint difference [rad] between the two engines, per controller."""
    a, b = (_runs(config, duration, names, e) for e in ("pinocchio", "mujoco"))
    return {n: float(np.abs(a[n].arrays["q"] - b[n].arrays["q"]).max()) for n in names}


def test_two_link_contact_study_agrees_on_both_engines():
    """paper_contact: TDIC and model-based agree to 1e-9 rad over 2 s, the proposed law 0.5 s."""
    assert max(_max_q_difference("paper_contact.yaml", 2.0, ["tdic", "impedance"]).values()) \
        <= 1e-9
    assert _max_q_difference("paper_contact.yaml", 0.5, ["proposed"])["proposed"] <= 1e-9


def test_panda_wall_study_agrees_on_both_engines():
    """panda_wall: TDIC and model-based agree to 1e-9 rad over 2 s, the proposed law 0.5 s."""
    assert max(_max_q_difference("panda_wall.yaml", 2.0, ["tdic", "impedance"]).values()) \
        <= 1e-9
    assert _max_q_difference("panda_wall.yaml", 0.5, ["proposed"])["proposed"] <= 1e-9


def test_engine_matches_pinocchio_on_random_states(panda_robot):
    """Frame kinematics, Jacobian, q̈ under a wrench and frame acceleration equal Pinocchio's."""
    plant = Plant(panda_robot, PlantSettings(backend="python"), NoContact(3),
                  Disturbance("none", 6))
    pe, me = plant.engine, MujocoEngine(panda_robot)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q, v = rng.uniform(-2, 2, 7), rng.normal(size=7)
        tau, w = rng.normal(size=7) * 5, rng.normal(size=6)
        out = []
        for eng in (pe, me):
            p, R, vel, qdd, acc, J = (np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(7),
                                      np.zeros(6), np.zeros((6, 7)))
            eng.kinematics(q, v, p, R, vel)
            eng.frame_jacobian(J)
            eng.forward_dynamics(tau, w, qdd)
            eng.frame_acceleration(qdd, acc)
            out.append((p, R, vel, J, qdd, acc))
        for x, y in zip(*out, strict=True):
            assert np.allclose(x, y, rtol=1e-9, atol=1e-9)


def test_locked_joints_are_welded_at_their_value(panda_robot):
    """The Panda's locked fingers are fixed joints in MuJoCo's URDF, the arm's 7 joints remain."""
    xml, notes = mujoco_urdf(panda_robot)
    assert 'name="panda_finger_joint1" type="fixed"' in xml and "<mesh" not in xml
    assert MujocoEngine(panda_robot).model.nv == 7
    assert any("locked joints" in n for n in notes)


def test_urdf_friction_counted_once(two_link_robot):
    """MuJoCo's own joint damping and friction loss are zero: rtdic applies the URDF's."""
    eng = MujocoEngine(two_link_robot)
    assert not eng.model.dof_damping.any() and not eng.model.dof_frictionloss.any()


def test_engine_is_recorded_and_forces_the_python_loop(two_link_robot):
    """Engine mujoco resolves backend auto to python (with the reason), compiled is an error."""
    env, dist = NoContact(2), Disturbance("none", 2)
    plant = Plant(two_link_robot, PlantSettings(engine="mujoco"), env, dist)
    assert plant.backend.used == "python" and "mujoco" in plant.backend.reason
    assert plant.engine_info["used"] == "mujoco"
    with pytest.raises(BackendError, match="mujoco runs in the python loop"):
        Plant(two_link_robot, PlantSettings(engine="mujoco", backend="compiled"), env, dist)
    with pytest.raises(ParameterError, match="unknown plant.engine"):
        PlantSettings(engine="bullet")


def test_missing_mujoco_names_the_extra(monkeypatch):
    """Without the mujoco package the error names the rtdic[mujoco] extra."""
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(BackendError, match=r'pip install "rtdic\[mujoco\]"'):
        load_mujoco()
