"""Tests of rtdic.experiments.experiment: a YAML file turned into a runnable experiment."""

import json

import numpy as np
import pinocchio as pin
import pytest
import yaml

from rtdic.controllers import ModelBasedImpedanceController, TdeImpedanceController
from rtdic.experiments.experiment import load_experiment
from rtdic.sim.environment import Disturbance, NoContact, SpringWall
from tests.helpers import PAPER_CONTACT, PAPER_FREE, two_link_experiment


def small_doc(**sections):
    """The two-link experiment with one TDIC controller, in free motion along a cosine.

    ``sections`` replace top-level keys.
    """
    return two_link_experiment(
        name="small",
        trajectory={"type": "cosine", "offset": [0.1, 0.35], "amplitude": [-0.1, -0.1],
                    "omega": 2.0, "phase": 0.5},
        environment={"type": "none"},
        controllers=[{"name": "tdic", "type": "tdic", "period": 0.001, "m_bar": 0.5}],
    ) | sections


def load_doc(tmp_path, doc):
    """Write ``doc`` into ``tmp_path`` and load it."""
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_experiment(path)


@pytest.fixture(scope="module")
def paper():
    return load_experiment(PAPER_CONTACT)


@pytest.fixture(scope="module")
def paper_tde(paper):
    return paper.tde_check()


# ----------------------------------------------------------------------------- paper config
def test_paper_config_builds_the_three_controllers(paper):
    """paper_contact.yaml gives rtdic (with STA), tdic (without) and the model-based baseline."""
    ctrls = paper.controllers
    assert list(ctrls) == ["proposed", "tdic", "impedance"]
    assert isinstance(ctrls["proposed"], TdeImpedanceController)
    assert ctrls["proposed"].sta is not None
    assert isinstance(ctrls["tdic"], TdeImpedanceController) and ctrls["tdic"].sta is None
    assert isinstance(ctrls["impedance"], ModelBasedImpedanceController)
    assert all(c.period == 0.005 for c in ctrls.values())
    assert paper.controller_info["proposed"]["delay_steps"] == 1


def test_paper_config_environment_and_disturbance(paper):
    """The wall is unilateral with K_e = 50 and located 5 cm below the reference (eq. 55)."""
    env, dist = paper.plant.environment, paper.plant.disturbance
    assert isinstance(env, SpringWall) and env.unilateral
    np.testing.assert_array_equal(env.stiffness, [50.0, 50.0])
    for t in (0.0, 0.7, 2.0):
        np.testing.assert_allclose(paper.trajectory.sample(t).x - env.location_at(t), 0.05)
    assert isinstance(dist, Disturbance) and dist.kind == "sine"
    np.testing.assert_allclose(dist(np.pi / 2), [0.5, 0.5])


def test_paper_gains_mismatch_is_reported(paper):
    """Table I's Γ1 = Γ2 = 10 imply K_m = 100, D_m = 20: a note says so for both TDE laws."""
    info = paper.controller_info["proposed"]
    assert info["gains_source"] == "explicit"
    assert info["implied_K_m"] == [100.0, 100.0] and info["implied_D_m"] == [20.0, 20.0]
    assert [n.split(":")[0] for n in paper.notes] == ["proposed", "tdic"]
    assert "K_m = [100.0, 100.0] (impedance says [60.0, 60.0])" in paper.notes[0]
    assert "D_m = [20.0, 20.0] (impedance says [35.0, 35.0])" in paper.notes[0]


def test_paper_tde_condition_equals_the_scalar_m_bar_formula(paper_tde):
    """With M̄ = 0.01 I below every eigenvalue of M_x, max Ω = 1 − 0.01 / λ_max(M_x) < 1."""
    rep = paper_tde["proposed"]
    lam_min, lam_max = rep["M_x_eigenvalue_range"]
    assert 0.01 < lam_min < lam_max
    assert rep["max_omega"] == pytest.approx(1.0 - 0.01 / lam_max, rel=1e-12)
    assert rep["satisfied"] and rep["max_omega"] < 1.0
    assert set(paper_tde) == {"proposed", "tdic"}


def test_paper_initial_state_is_on_the_reference(paper):
    """IK puts the tip on x_d(0) = (0, 0.25) m with zero task velocity."""
    kin = paper.robot.kinematics(paper.q0, paper.v0)
    np.testing.assert_allclose(kin.x, [0.0, 0.25], atol=1e-9)
    np.testing.assert_allclose(kin.xdot, [0.0, 0.0], atol=1e-12)


def test_paper_free_has_no_wall():
    """paper_free.yaml differs from the contact study by F_e = 0."""
    exp = load_experiment(PAPER_FREE)
    assert isinstance(exp.plant.environment, NoContact)
    assert exp.plant.environment.location_at(1.0) is None


# ----------------------------------------------------------------------------- small configs
def test_auto_initial_velocity_matches_the_reference_velocity(tmp_path):
    """``initial: auto`` gives x(q0) = x_d(0) and J(q0) v0 = ẋ_d(0) for a moving reference."""
    exp = load_doc(tmp_path, small_doc())
    ref = exp.trajectory.sample(0.0)
    assert np.linalg.norm(ref.xdot) > 0.1
    kin = exp.robot.kinematics(exp.q0, exp.v0)
    np.testing.assert_allclose(kin.x, ref.x, atol=1e-9)
    np.testing.assert_allclose(kin.xdot, ref.xdot, atol=1e-9)


def test_explicit_initial_state(tmp_path):
    """Explicit q and ``v: zero`` are used as given."""
    exp = load_doc(tmp_path, small_doc(initial={"q": [0.1, 2.0], "v": "zero"}))
    np.testing.assert_array_equal(exp.q0, [0.1, 2.0])
    np.testing.assert_array_equal(exp.v0, [0.0, 0.0])


def test_relative_reference_is_offset_from_the_initial_tip(tmp_path):
    """``relative: true`` adds the tip position at the explicit initial q to the path."""
    q = [0.2, 1.9]
    exp = load_doc(tmp_path, small_doc(
        initial={"q": q, "v": "zero"},
        trajectory={"type": "constant", "value": [0.01, -0.02], "relative": True},
    ))
    tip = exp.robot.kinematics(np.array(q), np.zeros(2)).x
    np.testing.assert_allclose(exp.trajectory.sample(0.3).x, tip + [0.01, -0.02], atol=1e-12)


def test_gammas_are_factored_from_the_impedance_when_omitted(tmp_path):
    """Omitted Γ1, Γ2 satisfy Γ1Γ2 = K_p = 60, Γ1+Γ2 = K_d = 35 (≈ 33.19, 1.81); no note."""
    exp = load_doc(tmp_path, small_doc())
    info = exp.controller_info["tdic"]
    g1, g2 = np.array(info["gamma1"]), np.array(info["gamma2"])
    np.testing.assert_allclose(g1 * g2, 60.0)
    np.testing.assert_allclose(g1 + g2, 35.0)
    np.testing.assert_allclose(g1, 33.1924, atol=1e-4)
    assert info["gains_source"] == "factored from impedance"
    assert info["gain_mismatch"] is None and exp.notes == []
    assert exp.resolved["controllers"][0]["gamma1"] == g1.tolist()


def test_resolved_config_reloads_to_the_same_experiment(tmp_path, paper):
    """The resolved document (every default explicit) is itself a valid, equivalent config."""
    doc = json.loads(json.dumps(paper.resolved))
    again = load_doc(tmp_path, doc)
    assert again.resolved == paper.resolved
    assert again.resolved["plant"]["integrator"] == "rk4"
    assert again.resolved["controllers"][0]["estimator"] == "velocity_difference"


def test_plant_mass_scale_changes_the_plant_not_the_model(tmp_path):
    """``plant.mass_scale`` scales the simulated robot's mass, not the controllers' model."""
    exp = load_doc(tmp_path, small_doc(plant={"dt": 0.001, "mass_scale": 1.2}))
    nominal = pin.computeTotalMass(exp.robot.model)
    np.testing.assert_allclose(pin.computeTotalMass(exp.plant.robot.model), 1.2 * nominal)
    np.testing.assert_allclose(nominal, 0.8 + 0.7, atol=1e-9)


def test_run_selects_controllers_by_name(tmp_path):
    """``run(names)`` simulates only the named controllers."""
    doc = small_doc(duration=0.02)
    doc["controllers"].append({"name": "mb", "type": "impedance", "period": 0.001})
    exp = load_doc(tmp_path, doc)
    results = exp.run(["mb"])
    assert list(results) == ["mb"]
    assert results["mb"].arrays["t"].shape == (21,)


def test_summary_is_typed_and_serialises_to_the_run_folder_document(tmp_path):
    """``Results.run_summary()`` is typed; its JSON is ``summary.json`` (contract keys first)."""
    from rtdic.experiments.output.summary import ControllerSummary, RunSummary

    exp = load_experiment(PAPER_CONTACT,
                          ["duration=0.2", "metrics.steady_from=0.1"])
    results = exp.run()
    typed = results.run_summary()
    assert isinstance(typed, RunSummary)
    assert all(isinstance(c, ControllerSummary) for c in typed.controllers.values())
    doc = typed.to_json()
    entry = doc["controllers"]["proposed"]
    assert list(entry)[:6] == ["rms_eta", "rms_e", "max_abs_e", "mean_F_e", "max_abs_tau",
                               "diverged"]
    assert entry["backend"]["controller"]["used"] == "compiled"
    assert entry["backend"]["plant"]["used"] == "compiled"
    results.save(tmp_path, figures=False)
    import json

    assert json.loads((tmp_path / "summary.json").read_text()) == doc
