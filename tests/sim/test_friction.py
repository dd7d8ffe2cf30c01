"""Joint friction of the plant (rtdic.sim.friction): analytic decays, engines, config, reports."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import rtdic
from rtdic.errors import ConfigError, ParameterError
from rtdic.experiments.experiment import load_experiment
from rtdic.sim.environment import Disturbance, NoContact
from rtdic.sim.loop import advance, simulate
from rtdic.sim.plant import Plant, PlantSettings
from tests.helpers import CONFIGS, PAPER_FREE, WELDED_ROOT_URDF

INERTIA_Z = 0.1  # [kg m²] of the 1-DoF wheel about its axis
BACKENDS = ("compiled", "python")


def wheel(tmp_path: Path, damping: float = 0.0, friction: float = 0.0) -> rtdic.Robot:
    """A disc on one revolute joint about z, no gravity: ``I q̈ = τ + τ_f``."""
    dynamics = f'<dynamics damping="{damping}" friction="{friction}"/>'
    text = f"""<robot name="wheel">
  <link name="base"/>
  <link name="disc"><inertial><mass value="1"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="{INERTIA_Z}"/></inertial></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="disc"/>
    <axis xyz="0 0 1"/><limit effort="10" velocity="100"/>{dynamics}</joint>
  <joint name="rim" type="fixed"><parent link="disc"/><child link="tip"/>
    <origin xyz="0.1 0 0"/></joint>
  <link name="tip"/>
</robot>"""
    path = tmp_path / f"wheel_{damping}_{friction}.urdf"
    path.write_text(text)
    return rtdic.Robot.from_urdf(path, "tip", ["x"], gravity=[0.0, 0.0, 0.0])


def plant_of(robot: rtdic.Robot, **settings) -> Plant:
    m = robot.task.dim
    return Plant(robot, PlantSettings(**settings), NoContact(robot.task.n_position),
                 Disturbance("none", m))


def spin_down(robot: rtdic.Robot, backend: str, w0: float, steps: int, dt: float = 5e-4,
              **settings):
    """``(t, q̇(t))`` of the free wheel from ``q̇ = w0``, one plant step at a time."""
    plant = plant_of(robot, dt=dt, backend=backend, **settings)
    q, v = robot.q_neutral.copy(), np.array([w0])
    speeds = [w0]
    for _ in range(steps):
        q, v = advance(plant, q, v, np.zeros(1), 1)
        speeds.append(float(v[0]))
    return dt * np.arange(steps + 1), np.array(speeds), plant


@pytest.mark.parametrize("backend", BACKENDS)
def test_viscous_damping_gives_the_exact_exponential_decay(tmp_path, backend):
    """Damping d alone: q̇(t) = q̇0 exp(−d t / I) to RK4 accuracy (≤ 1e-12 relative over 1 s)."""
    d = 0.5
    robot = wheel(tmp_path, damping=d)
    t, w, plant = spin_down(robot, backend, 2.0, 2000)
    assert plant.backend.used == backend and plant.friction.modelled
    exact = 2.0 * np.exp(-d * t / INERTIA_Z)
    assert np.max(np.abs(w - exact)) / 2.0 < 1e-12


@pytest.mark.parametrize("backend", BACKENDS)
def test_coulomb_friction_decelerates_at_f_over_i_until_near_rest(tmp_path, backend):
    """Coulomb F: q̇ falls at F/I while q̇ ≫ v_s, then stays within a few v_s of rest."""
    f = 0.5
    robot = wheel(tmp_path, friction=f)
    t, w, plant = spin_down(robot, backend, 2.0, 1000)
    vs = plant.friction.velocity_scale
    assert vs == 0.01 and plant.friction.velocity_source == "auto"
    fast = w > 20 * vs
    np.testing.assert_allclose(w[fast], 2.0 - f / INERTIA_Z * t[fast], rtol=0, atol=1e-9)
    stop = 2.0 / (f / INERTIA_Z)  # 0.4 s
    assert np.all(np.abs(w[t > stop + 0.05]) < 3 * vs) and np.all(w > -1e-12)


def test_both_engines_agree_on_a_friction_run(tmp_path):
    """Closed loop on the 3-DoF iiwa with damping and Coulomb friction: engines agree ≤ 1e-10."""
    text = WELDED_ROOT_URDF.read_text().replace('damping="0.5"', 'damping="0.5" friction="0.8"')
    urdf = tmp_path / "iiwa.urdf"
    urdf.write_text(text)
    doc = _iiwa_doc(urdf)
    runs = []
    for backend in BACKENDS:
        doc["plant"]["backend"] = backend
        for c in doc["controllers"]:
            c["backend"] = backend
        exp = _load(tmp_path, doc)
        assert exp.plant.backend.used == backend and exp.plant.friction.modelled
        log = simulate(exp.plant, exp.controllers["tdic"], exp.trajectory, exp.impedance,
                       0.5, exp.q0, exp.v0)
        assert not log.diverged, log.reason
        runs.append(log.arrays)
    for key in ("q", "v", "tau", "x", "eta"):
        scale = max(1.0, float(np.abs(runs[1][key]).max()))
        assert np.max(np.abs(runs[0][key] - runs[1][key])) <= 1e-10 * scale, key


@pytest.mark.parametrize("config", ["paper_contact.yaml", "panda_wall.yaml"])
def test_joint_friction_none_reproduces_the_frictionless_plant_bit_for_bit(config):
    """``joint_friction: none`` runs exactly the loop without a friction term (zeros skipped)."""
    base = ["duration=0.05", "metrics.steady_from=0.01"]
    frictionless = load_experiment(CONFIGS / config, base)
    ignored = load_experiment(CONFIGS / config, [*base, "plant.joint_friction=none"])
    name = next(iter(frictionless.controllers))
    a, b = (simulate(e.plant, e.controllers[name], e.trajectory, e.impedance, e.duration, e.q0,
                     e.v0) for e in (frictionless, ignored))
    assert not ignored.plant.friction.modelled
    assert frictionless.plant.friction.modelled == (config == "panda_wall.yaml")
    for key in b.arrays:
        if config == "paper_contact.yaml":  # no friction in the URDF: the same loop
            np.testing.assert_array_equal(a.arrays[key], b.arrays[key], err_msg=key)
    if config == "panda_wall.yaml":  # d = 0.003 N m s/rad per joint: a small change
        dv = np.max(np.abs(a.arrays["v"] - b.arrays["v"]))
        assert 0 < dv < 1e-3


def test_locked_joints_keep_the_damping_of_the_joints_that_remain():
    """Panda with fingers locked: seven arm joints, each with the URDF's d = 0.003, F = 0."""
    robot = rtdic.Robot.from_example("panda", task="pose")
    fr = plant_of(robot).friction
    assert fr.joints == tuple(f"panda_joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(fr.urdf_damping, np.full(7, 0.003))
    np.testing.assert_array_equal(fr.urdf_coulomb, np.zeros(7))


def test_locking_a_joint_removes_its_friction(tmp_path):
    """Locking the iiwa's joint 2 leaves joints 1 and 3 with their own d and F."""
    text = WELDED_ROOT_URDF.read_text()
    text = text.replace('<dynamics damping="0.5"/>\n  </joint>\n  <link name="lbr_iiwa_link_2">',
                        '<dynamics damping="0.7" friction="0.2"/>\n  </joint>\n'
                        '  <link name="lbr_iiwa_link_2">')
    text = text.replace('<dynamics damping="0.5"/>\n  </joint>\n  <link name="lbr_iiwa_link_3">',
                        '<dynamics damping="0.9" friction="0.3"/>\n  </joint>\n'
                        '  <link name="lbr_iiwa_link_3">')
    path = tmp_path / "iiwa.urdf"
    path.write_text(text)
    full = rtdic.Robot.from_urdf(path, "lbr_iiwa_tip", "position")
    np.testing.assert_array_equal(full.model.damping, [0.5, 0.7, 0.9])
    locked = rtdic.Robot.from_urdf(path, "lbr_iiwa_tip", ["x", "y"],
                                   lock_joints=["lbr_iiwa_joint_2"])
    fr = plant_of(locked).friction
    assert fr.joints == ("lbr_iiwa_joint_1", "lbr_iiwa_joint_3")
    np.testing.assert_array_equal(fr.urdf_damping, [0.5, 0.9])
    np.testing.assert_array_equal(fr.urdf_coulomb, [0.0, 0.3])


def test_mass_scale_and_payload_keep_the_joint_dynamics(tmp_path):
    """The perturbed plant URDF (mass_scale, payload) keeps every ``<dynamics>`` element."""
    doc = _iiwa_doc(WELDED_ROOT_URDF)
    doc["plant"].update({"mass_scale": 1.2, "payload": {"mass": 0.5}})
    exp = _load(tmp_path, doc)
    np.testing.assert_array_equal(exp.plant.friction.urdf_damping, [0.5, 0.5, 0.5])
    assert exp.plant.robot.model.inertias[3].mass == pytest.approx(3 * 1.2 + 0.5)


def test_too_stiff_friction_is_refused_with_the_remedies(tmp_path):
    """Damping whose dt·λ exceeds the safe bound is a ConfigError naming dt and the switch."""
    robot = wheel(tmp_path, damping=2000.0)
    with pytest.raises(ParameterError, match=r"too stiff for plant\.dt = 0\.0005 s with rk4: "
                       r"dt\*lambda_max\(M\^-1 diag\(d \+ F/v_s\)\) = 10 .* Use plant\.dt <= "
                       r"7e-05 s, or plant\.joint_friction: none"):
        plant_of(robot)
    plant_of(robot, joint_friction="none")  # ignored: accepted
    with pytest.raises(ParameterError, match="unknown plant.joint_friction 'off'"):
        PlantSettings(joint_friction="off")
    with pytest.raises(ParameterError, match="friction_velocity must be a number > 0"):
        PlantSettings(friction_velocity=0.0)


def test_auto_friction_velocity_keeps_the_stiffness_within_half_the_limit(tmp_path):
    """Where v_s = 0.01 is too stiff, auto picks the v_s that puts κ at half RK4's limit."""
    robot = wheel(tmp_path, friction=50.0)
    fr = plant_of(robot).friction
    assert fr.velocity_source == "auto" and fr.velocity_scale > 0.01
    assert fr.stiffness == pytest.approx(0.5 * 2.785, rel=1e-9)
    given = plant_of(robot, friction_velocity=1.0).friction
    assert given.velocity_source == "given" and given.velocity_scale == 1.0


def _iiwa_doc(urdf: Path) -> dict:
    """The 3-DoF iiwa holding its x–y position under TDIC (gravity on)."""
    return {
        "name": "iiwa", "duration": 0.5,
        "robot": {"urdf": str(urdf), "ee_frame": "lbr_iiwa_tip", "task": ["x", "y"]},
        "initial": {"q": [0.3, 0.6, 0.2], "v": "zero"},
        "plant": {"dt": 0.0005},
        "trajectory": {"type": "cosine", "offset": [0.0, 0.0], "amplitude": [0.02, 0.02],
                       "omega": 3.0, "relative": True},
        "impedance": {"M_m": 1, "D_m": 30, "K_m": 200},
        "controllers": [{"name": "tdic", "type": "tdic", "period": 0.001, "m_bar": 0.5}],
    }


def _load(tmp_path: Path, doc: dict):
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_experiment(path)


def test_check_header_and_summary_report_the_friction_and_the_welded_root(tmp_path, capsys):
    """``rtdic check`` prints per-joint d and F and the root-link note; summary.json has both."""
    from rtdic.cli import main

    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(_iiwa_doc(WELDED_ROOT_URDF) | {"duration": 0.02}))
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert ("plant joint friction modelled by the plant (tau_f = -d qdot - F tanh(qdot/v_s), "
            "d [N m s/rad], F [N m]): lbr_iiwa_joint_1 d=0.5 F=0, lbr_iiwa_joint_2 d=0.5 F=0, "
            "lbr_iiwa_joint_3 d=0.5 F=0; stiffness dt*lambda = ") in out
    assert "model-based controller's nominal model leaves it out" in out
    assert (f"NOTE {WELDED_ROOT_URDF}: link 'lbr_iiwa_link_0' is welded to the world"
            in out)
    assert main(["check", str(path), "--set", "plant.joint_friction=none"]) == 0
    assert ("plant joint friction: IGNORED (plant.joint_friction: none); the URDF gives "
            "lbr_iiwa_joint_1 d=0.5 F=0") in capsys.readouterr().out
    assert main(["run", str(path), "--out", str(tmp_path / "run"), "--no-plots", "--quiet"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    jf = summary["plant"]["joint_friction"]
    assert (jf["mode"], jf["modelled"], jf["nominal_model_includes_friction"]) == (
        "urdf", True, False)
    assert jf["joints"]["lbr_iiwa_joint_2"] == {"damping": 0.5, "coulomb": 0.0}
    assert any("lbr_iiwa_link_0" in n for n in summary["notes"])
    assert summary["config"]["plant"]["joint_friction"] == "urdf"


def test_a_urdf_without_dynamics_says_none_in_the_urdf(capsys):
    """The paper's two-link arm has no ``<dynamics>``: check says so."""
    from rtdic.cli import main

    assert main(["check", str(PAPER_FREE)]) == 0
    assert "  plant joint friction: none in the URDF\n" in capsys.readouterr().out


def test_bad_joint_friction_key_is_a_config_error(tmp_path):
    """An unknown ``plant.joint_friction`` names the key and the choices."""
    doc = _iiwa_doc(WELDED_ROOT_URDF)
    doc["plant"]["joint_friction"] = "pinocchio"
    with pytest.raises(ConfigError, match="plant.joint_friction"):
        _load(tmp_path, doc)
