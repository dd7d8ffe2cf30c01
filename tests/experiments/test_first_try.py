"""The first try on arms the project never shipped: minimal configs written as a user would.

Issue 24's two cases, from configs with no ``nullspace`` block and every gain computed:

* the LeRobot SO-101 (5 arm joints) on a ``position`` task: the task leaves two joints' motion
  free (the wrist roll turns the tool about its own point); ``nullspace: auto`` (the default)
  damps it, where the old fixed gains (10 N·m/rad, 2 N·m·s/rad on a 4e-5 kg·m² wrist) diverged
  at 5 ms for all three controllers;
* the Reach Bravo 7 given by URDF path on a ``pose`` task (continuous joints);

and the UR5 (position task) and the Panda (pose task) without a ``nullspace`` block. Each run:
``rtdic check`` exits 0 and prints the resolved null-space gains; ``rtdic run`` finishes with no
controller diverging, presses the wall with the force the target impedance predicts and prints
it, labelled. ``nullspace: false`` on the SO-101 is warned about before the run, naming the
free joints.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from example_robot_data.robots_loader import getModelPath

from rtdic.cli import main
from rtdic.controllers import NullSpaceGains
from rtdic.experiments.experiment import load_experiment

_BRAVO = "bravo7_description/urdf/bravo7_no_ee.urdf"
BRAVO = Path(getModelPath(_BRAVO)) / _BRAVO

CONTROLLERS = """\
controllers:
  - {name: proposed, type: rtdic, m_bar: auto, sta: {discretization: implicit, gains: auto}}
  - {name: tdic, type: tdic, m_bar: auto}
  - {name: impedance, type: impedance}
"""

WALL = """\
trajectory:
  relative: true
  offset: [0.0, 0.0, -0.005]     # 5 mm below the tool point
  amplitude: [0.02, 0.02, 0.0]
  omega: [1.0, 1.0, 0.0]
  phase: [0.0, -1.5707963267948966, 0.0]
environment:
  type: plane_wall
  normal: [0.0, 0.0, 1.0]
  stiffness: 2000.0
  location: {type: constant, value: [0.0, 0.0, -0.002], relative: true}
"""

#: name -> (robot block, initial block, impedance block)
ARMS = {
    "so101": ("robot: {example: so101, task: position}\n", "initial: {q: auto}\n",
              "impedance: {M_m: [0.5, 0.5, 0.5], bandwidth_hz: 2.0}\n"),
    "bravo7_urdf": (f"robot: {{urdf: {BRAVO}, ee_frame: end_effector_ball, task: pose}}\n",
                    "initial: {q: [0.0, 2.3, 1.06, 0.0, 1.57, 0.0]}\n",
                    "impedance: {M_m: [1, 1, 1, 0.1, 0.1, 0.1], bandwidth_hz: 2.0}\n"),
    "ur5": ("robot: {example: ur5, task: position}\n", "initial: {q: auto}\n",
            "impedance: {M_m: [2, 2, 2], bandwidth_hz: 2.0}\n"),
    "panda": ("robot: {example: panda, task: pose}\n", "initial: {q: auto}\n",
              "impedance: {M_m: [2, 2, 2, 0.2, 0.2, 0.2], bandwidth_hz: 2.0}\n"),
}
DURATION_S = 1.5


def _config(tmp_path: Path, arm: str, extra: str = "") -> Path:
    robot, initial, impedance = ARMS[arm]
    text = (f"name: {arm}-first-try\nduration: {DURATION_S}\n" + robot + initial + WALL
            + impedance + CONTROLLERS + extra)
    path = tmp_path / f"{arm}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("arm", list(ARMS))
def test_minimal_config_runs_on_the_first_try(arm, tmp_path, capsys):
    """Check passes and prints the gains; no controller diverges; the force is the predicted one."""
    path = _config(tmp_path, arm)
    assert "nullspace" not in path.read_text()
    assert main(["check", str(path)]) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    exp = load_experiment(path)
    redundant = exp.robot.is_redundant
    assert ("null space (auto: f = 3 Hz" in out) == redundant, out
    assert ("null space: none (the task uses every joint)" in out) == (not redundant)
    assert "WARNING" not in out
    assert "q0 = [" in out and "rad | m" in out
    run = tmp_path / "run"
    assert main(["run", str(path), "--out", str(run), "--no-plots", "--quiet"]) == 0, \
        capsys.readouterr().err
    out = capsys.readouterr().out
    summary = yaml.safe_load((run / "summary.json").read_text())
    for name, c in summary["controllers"].items():
        assert not c["diverged"], (name, c["reason"])
        predicted, measured = c["mean_F_e_predicted"][2], c["mean_F_e"][2]
        assert predicted > 0.1 and measured == pytest.approx(predicted, rel=0.02), name
        assert f"the target impedance predicts {'['}" in out
    assert out.count("mean contact force F_e") == 3
    assert out.count("s simulated in") == 3 and "wall time" in out
    if redundant:
        drift = [c["max_nullspace_drift"] for c in summary["controllers"].values()]
        # bounded: the SO-101's wrist roll swings ~0.36 rad with the 2 cm circle (the task's
        # own motion through the inertia's coupling; 11x stiffer posture gains give 0.34 rad)
        assert max(drift) < 0.5, drift


def test_auto_gains_scale_with_each_joint(tmp_path):
    """``nullspace: auto`` is the rule of :meth:`NullSpaceGains.auto` at ``initial.q``."""
    exp = load_experiment(_config(tmp_path, "so101"))
    ns = exp.controllers["proposed"].nullspace
    assert ns is not None and ns.source.startswith("auto")
    ref = NullSpaceGains.auto(exp.robot, exp.q0, 0.001)
    np.testing.assert_array_equal(ns.stiffness, ref.stiffness)
    np.testing.assert_array_equal(ns.damping, ref.damping)
    wrist = exp.robot.joint_names.index("wrist_roll")
    # the wrist's inertia is ~100x the shoulder's smaller: so are its gains (not 10 and 2)
    assert ns.stiffness[wrist] < 0.05 and ns.damping[wrist] < 0.005
    m_ii = np.diag(exp.robot.cartesian_model(exp.q0, np.zeros(exp.robot.nv)).M)
    np.testing.assert_allclose(ns.damping, 2.0 * np.sqrt(ns.stiffness * m_ii), rtol=1e-12)
    info = exp.controller_info["proposed"]["nullspace"]
    assert info["stiffness"] == ns.stiffness.tolist() and info["posture"] == "initial"


def test_nullspace_false_is_warned_before_the_run(tmp_path, capsys):
    """Turning the term off on a redundant task warns, naming the joints nothing controls."""
    text = _config(tmp_path, "so101").read_text().replace(
        "type: rtdic, m_bar", "type: rtdic, nullspace: false, m_bar")
    path = tmp_path / "off.yaml"
    path.write_text(text, encoding="utf-8")
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert out.count("WARNING nothing controls joint motion") == 1
    line = next(ln for ln in out.splitlines() if "WARNING" in ln)
    assert "wrist_roll (100% free)" in line
    assert "null space: off" in out
    exp = load_experiment(path)
    assert exp.controllers["proposed"].nullspace.is_off
    assert exp.resolved["controllers"][0]["nullspace"] is False


def test_given_gains_are_kept(tmp_path):
    """A config that gives both gains gets exactly them (the shipped Panda configs' case)."""
    text = _config(tmp_path, "panda").read_text().replace(
        "type: impedance}", "type: impedance, nullspace: {stiffness: 20, damping: [6.5, 11, 9, 9,"
        " 2, 2, 0.7]}}")
    path = tmp_path / "given.yaml"
    path.write_text(text, encoding="utf-8")
    ns = load_experiment(path).controllers["impedance"].nullspace
    np.testing.assert_array_equal(ns.stiffness, np.full(7, 20.0))
    np.testing.assert_array_equal(ns.damping, [6.5, 11, 9, 9, 2, 2, 0.7])
    assert ns.source == "given"


def test_a_path_the_tde_cannot_follow_is_explained(tmp_path, capsys):
    """The Bravo from its stretched-out neutral posture: check says where and why.

    (The message used to send the user to ``rtdic check``, which failed the same way.)
    """
    text = _config(tmp_path, "bravo7_urdf").read_text()
    for old, new in (("initial: {q: [0.0, 2.3, 1.06, 0.0, 1.57, 0.0]}", "initial: {q: auto}"),
                     (f"duration: {DURATION_S}", "duration: 3.0"),
                     ("[0.02, 0.02, 0.0]", "[0.03, 0.03, 0.0]")):
        text = text.replace(old, new)
    path = tmp_path / "auto.yaml"
    path.write_text(text, encoding="utf-8")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "controllers[proposed].sta.gains: auto: the TDE does not converge along the path: " \
           "max rho = " in err
    assert "first at t = " in err and "condition number" in err and "give initial.q" in err
