"""The MuJoCo plant engine against rtdic's Pinocchio plant (issue 15)."""

import functools
import sys

import numpy as np
import pytest

from rtdic.errors import BackendError, ParameterError
from rtdic.experiments import load_experiment
from rtdic.sim import NoContact, Plant, PlantSettings, mujoco_kernels
from rtdic.sim.environment import Disturbance
from rtdic.sim.loop import advance
from rtdic.sim.mujoco_engine import MujocoEngine, load_mujoco, mujoco_urdf
from rtdic.sim.mujoco_kernels import engine_floats
from tests.helpers import CONFIGS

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


def test_engine_is_recorded_and_runs_compiled(two_link_robot):
    """Engine mujoco resolves backend auto to compiled (MuJoCo's C functions), python on request."""
    env, dist = NoContact(2), Disturbance("none", 2)
    plant = Plant(two_link_robot, PlantSettings(engine="mujoco"), env, dist)
    assert plant.backend.used == "compiled" and plant.engine_info["used"] == "mujoco"
    engine, EW, EI = plant.engine_buffers()
    assert isinstance(engine, tuple) and EW.shape == (engine_floats(two_link_robot.nv),)
    plant = Plant(two_link_robot, PlantSettings(engine="mujoco", backend="python"), env, dist)
    assert plant.engine_buffers()[0] is plant.engine
    with pytest.raises(ParameterError, match="unknown plant.engine"):
        PlantSettings(engine="bullet")
    with pytest.raises(ParameterError, match="needs plant.engine: mujoco"):
        PlantSettings(integrator="mujoco_implicitfast")


def _table_engines():
    """Two MuJoCo engines of the Panda table study (one per implementation), and q0."""
    exp = load_experiment(CONFIGS / "panda_table.yaml", ["plant.backend=python"])
    plant = exp.plant
    twin = MujocoEngine(plant.robot, plant.environment)
    return plant.engine, twin, exp.q0


def test_compiled_engine_is_the_twin_of_the_python_engine():
    """rtdic.sim.mujoco_kernels (plain Python, MuJoCo by address) equals MujocoEngine.

    Kinematics, Jacobian, q̈ under a wrench (the contact solver included), frame acceleration,
    the contact wrench and integration, on random states about the table study's q0, some
    pressing into the table (≤ 1e-12 relative).
    """
    ref, impl, q0 = _table_engines()
    engine, EW, EI = impl.compiled_engine()
    h = mujoco_kernels.open_mujoco(engine, EW, EI)
    rng = np.random.default_rng(3)
    pressing = 0
    for _ in range(20):
        q, v = q0 + rng.normal(scale=0.05, size=7), rng.normal(scale=0.3, size=7)
        tau, w = rng.normal(size=7) * 5 - 20 * np.eye(7)[1], rng.normal(size=6)
        out = []
        for kin, jac, fd, acc, cw, integ in (
            (ref.kinematics, ref.frame_jacobian, ref.forward_dynamics, ref.frame_acceleration,
             ref.contact_wrench, ref.integrate),
            *[tuple(functools.partial(f, h) for f in (
                mujoco_kernels.mujoco_kinematics, mujoco_kernels.mujoco_frame_jacobian,
                mujoco_kernels.mujoco_forward_dynamics, mujoco_kernels.mujoco_frame_acceleration,
                mujoco_kernels.mujoco_contact_wrench, mujoco_kernels.mujoco_integrate))],
        ):
            p, R, vel, qdd, a6, J, f6, qi = (np.zeros(3), np.zeros((3, 3)), np.zeros(6),
                                             np.zeros(7), np.zeros(6), np.zeros((6, 7)),
                                             np.zeros(6), np.zeros(7))
            kin(q, v, p, R, vel)
            jac(J)
            fd(tau, w, qdd)
            acc(qdd, a6)
            cw(f6)
            integ(q, 0.01 * v, qi)
            out.append((p, R, vel, J, qdd, a6, f6, qi))
        pressing += bool(np.linalg.norm(out[0][6]) > 1.0)
        for x, y in zip(*out, strict=True):
            assert np.linalg.norm(y - x) <= 1e-12 * max(1.0, np.linalg.norm(x)), (x, y)
    assert pressing >= 3, "too few random states touch the table to test the contact wrench"


@pytest.mark.parametrize("integrator", ["mujoco_rk4", "mujoco_implicitfast", "mujoco_euler"])
@pytest.mark.parametrize("backend", ["python", "compiled"])
def test_native_integrators_step_as_mj_step(integrator, backend):
    """plant.integrator mujoco_*: the plant's steps are MuJoCo's mj_step with τ held (bitwise).

    On the table (contact with friction), 40 plant steps of ``rtdic.sim.loop.advance`` from
    q0 pressing down, against ``mj_step`` on a fresh MjData of the same model (rtdic's joint
    friction off and MuJoCo's own friction cone, which mj_step knows; the solver's warm start
    reset in both).
    """
    exp = load_experiment(CONFIGS / "panda_table.yaml", [
        f"plant.backend={backend}", f"plant.integrator={integrator}", "plant.joint_friction=none",
        "environment.friction_model=mujoco"])
    plant = exp.plant
    mujoco.mj_resetData(plant.engine.model, plant.engine.data)
    tau = -20.0 * np.eye(7)[1] + 2.0 * np.eye(7)[3]
    q, v = advance(plant, exp.q0, np.zeros(7), tau, 40)
    m = plant.engine.model
    d = mujoco.MjData(m)
    d.qpos[:], d.qvel[:], d.qfrc_applied[:] = exp.q0, 0.0, tau
    mujoco.mj_step(m, d, nstep=40)
    assert d.ncon > 0  # the tool presses on the table
    assert np.array_equal(q, d.qpos) and np.array_equal(v, d.qvel), (q - d.qpos, v - d.qvel)


def test_native_integrators_loop_agrees_on_both_backends():
    """The table study on MuJoCo's implicitfast: python and compiled loops agree to 1e-9."""
    logs = {}
    for backend in ("python", "compiled"):
        exp = load_experiment(CONFIGS / "panda_table.yaml", [
            f"plant.backend={backend}", "plant.integrator=mujoco_implicitfast", "duration=0.3",
            "metrics.steady_from=0.1"])
        logs[backend] = exp.run(["tdic", "impedance"]).logs
    for name in ("tdic", "impedance"):
        a, b = logs["python"][name].arrays, logs["compiled"][name].arrays
        assert np.abs(a["q"] - b["q"]).max() <= 1e-9
        assert np.abs(a["F_e"] - b["F_e"]).max() <= 1e-9 * np.abs(a["F_e"]).max()
    assert logs["compiled"]["tdic"].info["loop"].startswith("fused")


def test_missing_mujoco_names_the_extra(monkeypatch):
    """Without the mujoco package the error names the rtdic[mujoco] extra."""
    monkeypatch.setitem(sys.modules, "mujoco", None)
    with pytest.raises(BackendError, match=r'pip install "rtdic\[mujoco\]"'):
        load_mujoco()
