"""A wrist force-torque sensor in a scene (issue 23): the tool's weight, compensation, contact."""

import functools

import mujoco
import numpy as np
import pytest

from rtdic.experiments import load_experiment
from rtdic.sim import mujoco_kernels
from tests.helpers import CONFIGS

FAR = ("environment.bodies=[{name: table, shape: box, size: [0.3, 0.3, 0.02], "
       "position: [0.0, 0.0, -0.5]}]")  # the table far below: the tool in free space


def _wrist(extra=(), sensor="{type: wrist}"):
    """The Panda table study's python MuJoCo engine with a wrist sensor, and q0."""
    exp = load_experiment(CONFIGS / "panda_table.yaml", [
        "plant.backend=python", f"environment.sensor={sensor}", *extra])
    return exp.plant.engine, exp.q0


def _at_rest(eng, q):
    """Kinematics and dynamics at ``(q, 0)`` under MuJoCo's own bias torque: ``q̈ = 0``."""
    p, R, vel, qdd = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(7)
    eng.kinematics(q, np.zeros(7), p, R, vel)
    eng.forward_dynamics(eng.data.qfrc_bias.copy(), np.zeros(6), qdd)
    assert np.abs(qdd).max() < 1e-9
    return p


def _tool_below(eng):
    """Mass [kg] and centre of mass (sensor frame) of everything below the sensor."""
    d, b, ss = eng.data, eng.body, eng.sensor_site
    Rs = d.site_xmat[ss].reshape(3, 3)
    return float(eng.model.body_subtreemass[b]), Rs.T @ (d.subtree_com[b] - d.site_xpos[ss])


def test_wrist_reads_the_tool_weight_at_rest_and_compensates_it_to_zero():
    """Free space, at rest: the reading is the weight below the sensor; compensated, zero.

    MuJoCo's own force and torque sensors at the same site read the opposite (the parent's
    force on the tool); the compensated reading is zero to 1e-9 N.
    """
    eng, q0 = _wrist([FAR])
    assert eng.sensor_frame == "panda_hand"
    p = _at_rest(eng, q0)
    c, w = np.zeros(6), np.zeros(6)
    eng.contact_wrench(c)
    eng.measured_wrench(c, w)
    mass, com = _tool_below(eng)
    d, ss = eng.data, eng.sensor_site
    Rs, ps = d.site_xmat[ss].reshape(3, 3), d.site_xpos[ss]
    weight = mass * eng.model.opt.gravity
    assert np.allclose(w[:3], weight, atol=1e-9)
    assert np.allclose(w[3:], np.cross(ps + Rs @ com - p, weight), atol=1e-9)
    mujoco.mj_forward(eng.model, d)  # MuJoCo's force and torque sensors at the same site
    f_mj, t_mj = Rs @ d.sensordata[:3], Rs @ d.sensordata[3:6]
    assert np.allclose(w[:3], -f_mj, atol=1e-9)
    assert np.allclose(w[3:], -(t_mj + np.cross(ps - p, f_mj)), atol=1e-9)
    sensor = (f"{{type: wrist, compensation: true, tool_mass: {float(mass)!r}, "
              f"tool_com: [{float(com[0])!r}, {float(com[1])!r}, {float(com[2])!r}]}}")
    eng, q0 = _wrist([FAR], sensor)
    _at_rest(eng, q0)
    eng.contact_wrench(c)
    eng.measured_wrench(c, w)
    assert np.abs(w).max() <= 1e-9


def test_compiled_wrist_reading_is_the_twin_of_the_python_one():
    """``mujoco_kernels.mujoco_measured_wrench`` equals ``MujocoEngine.measured_wrench`` (1e-12)."""
    ref, q0 = _wrist(sensor="{type: wrist, compensation: true, tool_mass: 1.5, "
                            "tool_com: [0, 0, 0.06]}")
    twin, _ = _wrist(sensor="{type: wrist, compensation: true, tool_mass: 1.5, "
                            "tool_com: [0, 0, 0.06]}")
    h = mujoco_kernels.open_mujoco(*twin.compiled_engine())
    rng = np.random.default_rng(4)
    pressing = 0
    for _ in range(10):
        q, v = q0 + rng.normal(scale=0.05, size=7), rng.normal(scale=0.3, size=7)
        tau = rng.normal(size=7) * 5 - 20 * np.eye(7)[1]
        out = []
        for kin, fd, cw, mw in ((ref.kinematics, ref.forward_dynamics, ref.contact_wrench,
                                 ref.measured_wrench),
                                tuple(functools.partial(f, h) for f in (
                                    mujoco_kernels.mujoco_kinematics,
                                    mujoco_kernels.mujoco_forward_dynamics,
                                    mujoco_kernels.mujoco_contact_wrench,
                                    mujoco_kernels.mujoco_measured_wrench))):
            p, R, vel, qdd, w = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(7), np.zeros(6)
            kin(q, v, p, R, vel)
            fd(tau, np.zeros(6), qdd)
            c = np.zeros(6)
            cw(c)
            mw(c, w)
            out.append(w)
        pressing += bool(ref.data.ncon)
        assert np.linalg.norm(out[1] - out[0]) <= 1e-12 * max(1.0, np.linalg.norm(out[0]))
    assert pressing >= 3


def test_compensated_wrist_reads_the_contact_wrench_in_steady_contact():
    """Steady contact: the compensated reading is the contact wrench, the raw one adds the weight.

    The frictionless table, TDIC, t ≥ 2 s: to 1 % of the normal force (the rest is the tool's
    inertia).
    """
    mass, com = _tool_below_of_the_study()
    sensor = (f"{{type: wrist, compensation: true, tool_mass: {float(mass)!r}, "
              f"tool_com: [{float(com[0])!r}, {float(com[1])!r}, {float(com[2])!r}]}}")
    logs = {}
    for key, s in (("compensated", sensor), ("raw", "{type: wrist}"), ("contact", "{}")):
        exp = load_experiment(CONFIGS / "panda_table.yaml", [
            "environment.friction=0", "duration=2.5", "metrics.steady_from=1.0",
            f"environment.sensor={s}"])
        logs[key] = exp.run(["tdic"]).logs["tdic"].arrays
    a = logs["compensated"]
    w = a["t"] >= 2.0
    F_n = a["F_e"][w, 2]
    assert np.abs(a["F_e_measured"][w, :3] - a["F_e"][w, :3]).max() <= 0.01 * F_n.min()
    raw = logs["raw"]
    assert np.allclose(raw["F_e_measured"][w, 2] - raw["F_e"][w, 2], -mass * 9.81, rtol=0.01)
    assert np.allclose(logs["contact"]["F_e_measured"], logs["contact"]["F_e"])  # the default


@functools.cache
def _tool_below_of_the_study():
    eng, q0 = _wrist([FAR])
    _at_rest(eng, q0)
    return _tool_below(eng)


def test_sensor_frame_must_be_a_link_fixed_to_the_tool():
    """A sensor frame that is not a link, or is above the last joint, is a clear error."""
    from rtdic.errors import ConfigError, RtdicError

    with pytest.raises((ConfigError, RtdicError), match="is not a link"):
        _wrist(sensor="{type: wrist, frame: nowhere}")
    with pytest.raises((ConfigError, RtdicError), match="must be fixed to the end-effector"):
        _wrist(sensor="{type: wrist, frame: panda_link3}")


def test_compensated_wrist_equals_the_contact_wrench_at_rest_on_the_table():
    """Static contact (the reference held still, frictionless): equal to 1e-6 N and N·m.

    The arm settles on the table; at t ≥ 2.9 s the tool's inertia is gone from the reading
    (measured: 1.4e-9 N), and the compensated wrist reading is the contact wrench.
    """
    mass, com = _tool_below_of_the_study()
    sensor = (f"{{type: wrist, compensation: true, tool_mass: {float(mass)!r}, "
              f"tool_com: [{float(com[0])!r}, {float(com[1])!r}, {float(com[2])!r}]}}")
    exp = load_experiment(CONFIGS / "panda_table.yaml", [
        "environment.friction=0", "duration=3.0", "metrics.steady_from=1.0",
        "trajectory.amplitude=[0, 0, 0]", f"environment.sensor={sensor}"])
    a = exp.run(["tdic"]).logs["tdic"].arrays
    w = a["t"] >= 2.9
    assert a["F_e"][w, 2].min() > 10.0
    assert np.abs(a["F_e_measured"][w] - a["F_e"][w]).max() <= 1e-6
