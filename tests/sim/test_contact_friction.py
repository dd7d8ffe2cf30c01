"""Friction on a scene (issue 23): MuJoCo's cone lifts a sliding body, Coulomb's law does not.

The point mass of ``robots/cartesian3`` (2 kg on three prismatic joints, no rotation, no arm
coupling) on a table top, with and without a controller.
"""

import math

import mujoco
import numpy as np
import pytest

from rtdic.experiments import load_experiment
from tests.helpers import CONFIGS

MU, G = 0.5, 9.81
BIG_TABLE = "environment.bodies=[{name: table, shape: box, size: [2.0, 2.0, 0.02], " \
            "position: [0.0, 0.0, -0.03]}]"


def _engine(model):
    """The point mass's python MuJoCo engine on a 4 × 4 m table, q0, body mass, the scene."""
    exp = load_experiment(CONFIGS / "point_mass_table.yaml", [
        "plant.backend=python", f"environment.friction_model={model}", BIG_TABLE])
    eng = exp.plant.engine
    return eng, exp.q0, float(eng.model.body_mass[eng.body]), exp.plant.environment


def _settled(eng, q0):
    """The point mass resting on the table under gravity (MuJoCo's own stepping)."""
    d = mujoco.MjData(eng.model)
    d.qpos[:] = q0
    mujoco.mj_step(eng.model, d, nstep=1000)
    return d.qpos.copy()


def test_mujoco_cone_lifts_a_sliding_body():
    """The cause of the chatter: MuJoCo's friction cone raises the normal force when sliding.

    At the resting penetration, a tangential speed above ``μ g · timeconst / 2`` (0.049 m/s for
    solref 0.02) makes MuJoCo's contact solution push harder than gravity (the projection onto
    the cone raises ``F_n`` with the friction it cannot supply): the body accelerates away from
    the surface. Below it, ``F_n = m g``.
    """
    eng, q0, m, _ = _engine("mujoco")
    q = _settled(eng, q0)
    model, d = eng.model, mujoco.MjData(eng.model)
    rows = {}
    for v in (0.01, 0.04, 0.1, 0.5):
        d.qpos[:], d.qvel[:] = q, [v, 0.0, 0.0]
        mujoco.mj_forward(model, d)
        mujoco.mj_rnePostConstraint(model, d)
        rows[v] = (d.cfrc_ext[eng.body, 5], d.qacc[2])
    for v in (0.01, 0.04):
        assert rows[v][0] == pytest.approx(m * G, rel=1e-6) and abs(rows[v][1]) < 1e-6
    assert rows[0.1][0] > 1.15 * m * G and rows[0.1][1] > 1.0
    assert rows[0.5][0] > 2.5 * m * G and rows[0.5][1] > 10.0


@pytest.mark.parametrize("push", [5.0, 15.0])
def test_coulomb_law_pushing_a_body_along_the_table(push):
    """The analytic case: stick (creep) below ``μ F_n``, slide at ``F_t = μ F_n`` above it.

    Open loop, on rtdic's Coulomb model: the tangential push ``F`` on a body resting under
    gravity. ``F < μ m g``: it creeps at ``v_s atanh(F / μ m g)`` (the law's regularisation);
    ``F > μ m g``: it slides with ``F_t = μ F_n tanh(v / v_s)``, ``ẍ = (F − F_t) / m_x``, and
    the normal force stays ``m g`` (no lift, always in contact).
    """
    eng, q0, m, scene = _engine("coulomb")
    q, v = _settled(eng, q0), np.zeros(3)
    vs = scene.friction_velocity
    mx = float(m + 2 * 0.001)  # the two carriages move with x
    p, R, vel, qdd, w = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(3), np.zeros(6)
    tau = np.array([push, 0.0, 0.0])
    rows = []
    for _ in range(1200):  # 0.6 s
        eng.kinematics(q, v, p, R, vel)
        eng.forward_dynamics(tau, np.zeros(6), qdd)
        eng.contact_wrench(w)
        rows.append((w[2], -w[0], v[0], qdd[0]))
        eng.advance(q, v)
    rows = np.array(rows)[200:]
    F_n, F_t, vx, ax = rows.T
    assert F_n.min() > 0.0  # always in contact
    assert np.abs(F_n - m * G).max() <= 1e-6 * m * G
    assert np.allclose(F_t[1:], MU * F_n[:-1] * np.tanh(vx[1:] / vs), rtol=1e-3, atol=1e-9)
    if push < MU * m * G:
        assert vx[-1] == pytest.approx(vs * math.atanh(push / (MU * m * G)), rel=0.02)
    else:
        assert vx[-1] > 50 * vs
        assert ax[-1] == pytest.approx((push - MU * m * G) / mx, rel=1e-3)


@pytest.mark.parametrize("config", ["point_mass_table.yaml", "panda_table.yaml"])
def test_table_contact_with_friction_holds(config):
    """μ = 0.5 on the Coulomb model: in contact ≥ 99 % after the first contact, F_n within 10 %.

    The impedance's prediction is the frictionless run's normal force (MuJoCo's soft contact
    in series with ``K_m``); MuJoCo's own cone (``friction_model: mujoco``) loses contact in
    more than 5 % of the samples of the same runs.
    """
    names = ["proposed", "tdic"]
    short = ["duration=2.5", "metrics.steady_from=1.0"]
    runs = {key: load_experiment(CONFIGS / config, [*short, *extra]).run(names).logs
            for key, extra in (("coulomb", []), ("frictionless", ["environment.friction=0"]),
                               ("mujoco", ["environment.friction_model=mujoco"]))}
    for name in names:
        prediction = runs["frictionless"][name].arrays["F_e"][-1, 2]
        for key in ("coulomb", "mujoco"):
            log = runs[key][name].arrays
            F_n, t = log["F_e"][:, 2], log["t"]
            first = int(np.argmax(F_n > 0.0))
            in_contact = np.mean(F_n[first:] > 0.0)
            steady = F_n[t >= 1.0]
            if key == "coulomb":
                assert in_contact >= 0.99, (name, in_contact)
                assert np.abs(steady - prediction).max() <= 0.10 * prediction, name
                F_t = np.linalg.norm(log["F_e"][t >= 1.0, :2], axis=1)
                assert np.median(F_t / steady) > 0.95 * MU  # sliding: the friction is μ F_n
            else:
                assert in_contact < 0.95, (name, in_contact)


def test_scene_ideal_response_is_the_impedance_under_the_measured_force():
    """On the table (μ = 0), ``x_ideal``: the target impedance driven by the measured force.

    The hand-computed equilibrium ``e_z = −F_n / K_m`` (eq. 8 at rest) to 1e-6 m; the TDE law
    follows the ideal to 20 µm, the payload-blind model-based law is centimetres off it.
    """
    exp = load_experiment(CONFIGS / "panda_table.yaml", [
        "environment.friction=0", "duration=2.5", "metrics.steady_from=1.5"])
    logs = exp.run(["tdic", "impedance"]).logs
    K_m = float(exp.impedance.K_m[2])
    dev = {}
    for name, log in logs.items():
        a = log.arrays
        assert a["e_ideal"][-1, 2] == pytest.approx(-a["F_e"][-1, 2] / K_m, abs=1e-6)
        assert np.allclose(a["x_ideal"], a["x_d"] - a["e_ideal"], atol=1e-12)
        w = a["t"] >= 1.5
        dev[name] = np.sqrt(np.mean((a["e"][w, :3] - a["e_ideal"][w, :3]) ** 2, axis=0))
    assert dev["tdic"].max() < 2e-5 and dev["impedance"][2] > 5e-3
