"""Tests of rtdic.sim.loop: closed-loop runs against closed-form impedance predictions.

Steady contact: a constant reference ``x_d`` and a constant spring wall ``x_e`` (the wall fills
``x > x_e``, ``F_e = K_e(x_e − x)``). The target impedance (eq. 10) at rest gives
``K_m(x − x_d) = F_e``, so every axis in contact settles at
``x* = (K_m x_d + K_e x_e)/(K_m + K_e)``.
With ``M_m = 1, D_m = 20, K_m = 60`` and ``K_e = 50`` the error obeys
``ë + 20 ė + 110 e = −50 (x_e − x_d)``, whose slow rate (10 s⁻¹) settles well within 1.5 s. A
sign error on ``F_e`` or a factor 2 on ``K_e`` or ``K_m`` would move ``x*`` by more than 8 mm;
the bounds below are 1e-4 m and less.
"""

import json

import numpy as np
import pytest
import yaml

from rtdic.cli import main
from rtdic.controllers import Sampling, TdeImpedanceController
from rtdic.errors import ParameterError
from rtdic.experiments.experiment import load_experiment
from rtdic.sim.loop import LOG_FIELDS, simulate
from tests.helpers import PAPER_CONTACT, STA, two_link_experiment

K_M, D_M, K_E = 60.0, 20.0, 50.0
X_D = np.array([0.3, 0.4])
#: x: the reference is 5 cm inside the wall; y: 5 cm outside it (no contact when unilateral).
X_E = np.array([0.25, 0.45])
STEADY_FROM = 1.5


def experiment(tmp_path, **sections):
    """A 2 s two-link experiment (plant dt = period = 1 ms); ``sections`` replace keys.

    The shared two-link document with this module's numbers: reference ``X_D``, a unilateral
    wall ``K_E`` at ``X_E``, damping ``D_M``, metrics from ``STEADY_FROM``, tdic delayed 1 ms
    (one period) like proposed.
    """
    doc = two_link_experiment(
        name="sim",
        duration=2.0,
        trajectory={"type": "constant", "value": X_D.tolist()},
        environment={"type": "spring_wall", "stiffness": K_E, "unilateral": True,
                     "location": {"type": "constant", "value": X_E.tolist()}},
        impedance={"M_m": 1, "D_m": D_M, "K_m": K_M},
        metrics={"steady_from": STEADY_FROM},
    )
    doc["controllers"][1]["delay"] = 0.001
    doc.update(sections)
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump(doc))
    return load_experiment(path)


def equilibrium(x_d, x_e):
    """``x* = (K_m x_d + K_e x_e)/(K_m + K_e)`` (η = 0 at rest against the wall)."""
    return (K_M * x_d + K_E * x_e) / (K_M + K_E)


def ideal_step_response(t, x_d, x_e):
    """Closed-form solution of eq. 10 with the bilateral wall from rest at ``x_d``."""
    e_star = -K_E * (x_e - x_d) / (K_M + K_E)
    r = np.roots([1.0, D_M, K_M + K_E]).astype(complex)
    c = np.linalg.solve(np.array([[1.0, 1.0], r]), np.array([-e_star, 0.0], complex))
    e = e_star + (c[0] * np.exp(r[0] * t) + c[1] * np.exp(r[1] * t)).real
    return x_d - e


@pytest.fixture(scope="module")
def unilateral(tmp_path_factory):
    exp = experiment(tmp_path_factory.mktemp("unilateral"))
    return exp, exp.run()


@pytest.fixture(scope="module")
def bilateral(tmp_path_factory):
    env = {"type": "spring_wall", "stiffness": K_E, "unilateral": False,
           "location": {"type": "constant", "value": X_E.tolist()}}
    exp = experiment(tmp_path_factory.mktemp("bilateral"), environment=env,
                     controllers=[{"name": "tdic", "type": "tdic", "period": 0.001,
                                   "m_bar": 0.5}])
    return exp, exp.run()


@pytest.fixture(scope="module")
def moving_contact(tmp_path_factory):
    """Section V's moving wall and reference, no disturbance, model-based control."""
    exp = experiment(
        tmp_path_factory.mktemp("moving"),
        trajectory={"type": "cosine", "offset": [0.1, 0.35], "amplitude": [-0.1, -0.1],
                    "omega": 2.0},
        environment={"type": "spring_wall", "stiffness": K_E,
                     "location": {"type": "cosine", "offset": [0.05, 0.3],
                                  "amplitude": [-0.1, -0.1], "omega": 2.0}},
        impedance={"M_m": 1, "D_m": 35, "K_m": 60},
        controllers=[{"name": "impedance", "type": "impedance", "period": 0.001}],
    )
    return exp, exp.run()["impedance"]


@pytest.fixture(scope="module")
def free_motion(tmp_path_factory):
    """Free motion with the paper's reference and disturbance, starting 0.28 m off it."""
    exp = experiment(
        tmp_path_factory.mktemp("free"),
        initial={"q": [0.05, 2.3], "v": "zero"},
        trajectory={"type": "cosine", "offset": [0.1, 0.35], "amplitude": [-0.1, -0.1],
                    "omega": 2.0},
        environment={"type": "none"},
        disturbance={"type": "sine", "amplitude": 0.5, "omega": 1.0},
        controllers=[
            {"name": "proposed", "type": "rtdic", "period": 0.001, "m_bar": 0.5, "sta": STA},
            {"name": "tdic", "type": "tdic", "period": 0.001, "m_bar": 0.5},
        ],
    )
    return exp, exp.run()


def window(log, key):
    """``log.arrays[key]`` over ``t >= STEADY_FROM``."""
    a = log.arrays
    return a[key][a["t"] >= STEADY_FROM]


# ----------------------------------------------------------------------------- steady contact
@pytest.mark.parametrize("name", ["proposed", "tdic", "impedance"])
def test_steady_contact_settles_at_the_impedance_equilibrium(unilateral, name):
    """Against a unilateral wall x → x* on the contact axis and x → x_d on the free one."""
    _, results = unilateral
    expected = np.array([equilibrium(X_D[0], X_E[0]), X_D[1]])
    err = np.abs(window(results[name], "x") - expected).max(axis=0)
    # measured: ≤ 2.1e-8 m on x for all three, y ≤ 1.6e-7 (proposed, impedance), 9.3e-6 (tdic)
    assert err[0] < 1e-6, err
    assert err[1] < 1e-4, err


@pytest.mark.parametrize("name", ["proposed", "tdic", "impedance"])
def test_steady_contact_force_balances_the_target_stiffness(unilateral, name):
    """At rest F_e = K_e(x_e − x) = K_m(x − x_d) on the contact axis; F_e ≡ 0 off the wall."""
    _, results = unilateral
    a = results[name].arrays
    f = window(results[name], "F_e")[-1]
    x = window(results[name], "x")[-1]
    assert f[0] == pytest.approx(K_E * (X_E[0] - x[0]), rel=1e-9)
    assert f[0] == pytest.approx(K_M * (x[0] - X_D[0]), rel=1e-4)
    assert f[0] == pytest.approx(-K_E * K_M * (X_D[0] - X_E[0]) / (K_M + K_E), rel=1e-4)
    np.testing.assert_array_equal(a["F_e"][:, 1], 0.0)


def test_bilateral_wall_pulls_to_the_equilibrium_on_both_axes(bilateral):
    """The bare spring law acts outside the wall too: y settles above x_d at y*."""
    _, results = bilateral
    expected = equilibrium(X_D, X_E)
    assert expected[1] > X_D[1]
    err = np.abs(window(results["tdic"], "x") - expected).max(axis=0)
    assert np.all(err < 1e-6), err  # measured ≤ 1.0e-8 m


def test_ideal_response_equals_the_closed_form(unilateral, bilateral):
    """x_ideal is the closed-form solution of eq. 10 with the wall, at every sample."""
    for (_, results), name, axes in ((unilateral, "tdic", [0]), (bilateral, "tdic", [0, 1])):
        a = results[name].arrays
        for i in axes:
            exact = ideal_step_response(a["t"], X_D[i], X_E[i])
            # measured: 2.7e-11 m (RK4 on the plant's grid)
            np.testing.assert_allclose(a["x_ideal"][:, i], exact, rtol=0, atol=1e-9)
        np.testing.assert_allclose(a["x_ideal"][-1, 0], equilibrium(X_D[0], X_E[0]), atol=1e-9)
    a = unilateral[1]["tdic"].arrays
    np.testing.assert_allclose(a["x_ideal"][:, 1], X_D[1], rtol=0, atol=1e-9)


def test_model_based_eta_is_zero_at_rest(unilateral):
    """With the exact model the logged η (true acceleration) vanishes; TDIC's settles near 0."""
    _, results = unilateral
    assert np.abs(results["impedance"].arrays["eta"]).max() < 1e-9  # measured 8e-15
    assert np.abs(window(results["tdic"], "eta")).max() < 1e-5  # measured 2.1e-7


# ----------------------------------------------------------------------------- moving contact
def test_model_based_controller_with_exact_model_tracks_the_ideal_response(moving_contact):
    """Exact model, no disturbance: x follows x_ideal within 0.1 mm while 2 cm off x_d."""
    _, log = moving_contact
    a = log.arrays
    assert np.all(a["F_e"] < 0)  # in contact throughout
    offset = np.abs(a["x_ideal"] - a["x_d"])[a["t"] >= 0.5]
    assert offset.min() > 0.015  # the impedance offset the bound is compared with
    dev = np.abs(a["x"] - a["x_ideal"]).max()
    assert dev < 1e-4, dev  # measured 3.1e-5 m (torque held over the 1 ms period)


def test_model_based_eta_is_zero_in_moving_contact(moving_contact):
    """η computed from the plant's true acceleration is ~0 at every sample for the exact model."""
    _, log = moving_contact
    assert np.abs(log.arrays["eta"]).max() < 1e-9  # measured 8e-15


# ----------------------------------------------------------------------------- free motion
@pytest.mark.parametrize("name", ["proposed", "tdic"])
def test_free_motion_converges_to_small_error(free_motion, name):
    """From 0.28 m off the reference, ‖e‖ falls below 3 mm within 1.5 s despite d_x."""
    _, results = free_motion
    a = results[name].arrays
    assert np.linalg.norm(a["e"][0]) > 0.25
    late = np.linalg.norm(window(results[name], "e"), axis=1).max()
    assert late < 3e-3, late  # measured 1.5e-3 (proposed), 1.3e-3 (tdic)
    assert np.all(a["F_e"] == 0.0)


def test_free_motion_robust_term_removes_the_tde_error(free_motion):
    """Under d_x the proposed law follows x_ideal far closer than TDIC does (Δa compensates σ)."""
    _, results = free_motion
    dev = {n: np.abs(window(results[n], "x") - window(results[n], "x_ideal")).max()
           for n in ("proposed", "tdic")}
    assert dev["proposed"] < 1e-5  # measured 2.9e-7
    assert dev["proposed"] < 0.1 * dev["tdic"], dev  # measured tdic 1.2e-4


# ----------------------------------------------------------------------------- logs
def test_log_has_every_field_with_consistent_shapes(unilateral):
    """Every LOG_FIELDS array has one row per sample t_k = k T, and e = x_d − x."""
    exp, results = unilateral
    a = results["tdic"].arrays
    assert set(a) >= set(LOG_FIELDS)
    n = int(round(exp.duration / 0.001)) + 1
    np.testing.assert_allclose(a["t"], 0.001 * np.arange(n), rtol=0, atol=1e-12)
    for key in ("q", "v", "tau", "x", "x_d", "e", "e_dot", "eta", "F_e", "s", "x_ideal", "x_e"):
        assert a[key].shape == (n, 2), key
    np.testing.assert_allclose(a["e"], a["x_d"] - a["x"], atol=1e-12)
    np.testing.assert_allclose(a["x_ideal"], a["x_d"] - a["e_ideal"], atol=1e-12)
    np.testing.assert_array_equal(a["x_e"], np.tile(X_E, (n, 1)))
    assert not results["tdic"].diverged and results["tdic"].reason == ""
    backend = results["tdic"].info["backend"]  # the defaults: compiled plant and controller
    assert backend["plant"]["used"] == backend["controller"]["used"] == "compiled"


def test_logged_disturbance_is_the_configured_one(free_motion):
    """The d_x column equals 0.5 sin t at each sample."""
    _, results = free_motion
    a = results["tdic"].arrays
    np.testing.assert_allclose(a["d_x"], 0.5 * np.sin(a["t"])[:, None] * [1, 1], atol=1e-15)


def test_period_not_a_multiple_of_the_plant_step_is_refused(unilateral):
    """simulate() refuses a controller whose period is not a whole number of plant steps."""
    exp, _ = unilateral
    ctrl = TdeImpedanceController(exp.robot, exp.impedance, Sampling.create(0.0015), 0.5)
    with pytest.raises(
        ParameterError,
        match=r"^control period 0\.0015 s must be a whole multiple of the plant step 0\.001 s$",
    ):
        simulate(exp.plant, ctrl, exp.trajectory, exp.impedance, 0.01, exp.q0, exp.v0)


# ----------------------------------------------------------------------------- divergence
def run_cli(out, *sets, strict=False, allow=False):
    """``rtdic run paper_contact.yaml`` for 0.5 s, tdic only, with extra ``--set`` items."""
    argv = ["run", str(PAPER_CONTACT), "--out", str(out), "--no-plots", "--quiet",
            "--controller", "tdic", "--set", "duration=0.5", "--set", "metrics.steady_from=0.25"]
    for s in sets:
        argv += ["--set", s]
    return main(argv + (["--strict"] if strict else []) + (["--allow-divergence"] if allow else []))


def test_diverging_run_stops_and_still_writes_truncated_logs(tmp_path, capsys):
    """TDIC with M̄ = 5 (Ω ≫ 1) stops early: diverged in summary.json, shorter finite logs."""
    out = tmp_path / "run"
    assert run_cli(out, "controllers.tdic.m_bar=5", strict=True) == 1
    summary = json.loads((out / "summary.json").read_text())
    entry = summary["controllers"]["tdic"]
    assert entry["diverged"] is True
    assert "joint speed exceeds the limit" in entry["reason"]
    with np.load(out / "tdic" / "log.npz") as data:
        arrays = {k: data[k] for k in data.files}
    n = arrays["t"].shape[0]
    assert 0 < n < 101 and entry["samples"] == n
    assert all(a.shape[0] == n for a in arrays.values())
    assert all(np.all(np.isfinite(a)) for a in arrays.values())
    assert "DIVERGED" in capsys.readouterr().out


def test_diverged_run_exits_one_unless_allowed(tmp_path):
    """A diverged run exits 1 by default, 0 with --allow-divergence."""
    assert run_cli(tmp_path / "run", "controllers.tdic.m_bar=5") == 1
    assert run_cli(tmp_path / "run2", "controllers.tdic.m_bar=5", allow=True) == 0


def test_torque_limit_at_the_first_sample_writes_empty_logs(tmp_path):
    """A tiny max_torque stops at t = 0: diverged, and log.npz holds zero-row arrays."""
    out = tmp_path / "run"
    assert run_cli(out, "plant.max_torque=1.0e-6", allow=True) == 0
    entry = json.loads((out / "summary.json").read_text())["controllers"]["tdic"]
    assert entry["diverged"] is True
    assert entry["reason"].startswith("t = 0.0000 s: torque is NaN or exceeds the limit (joint ")
    assert entry["reason"].endswith("limit 1e-06 N·m)")
    with np.load(out / "tdic" / "log.npz") as data:
        assert data["t"].shape == (0,) and data["q"].shape == (0, 2)


def test_advance_is_the_loops_plant_on_both_backends(two_link_robot):
    """``advance`` (the plant alone) agrees between backends and with a closed-loop interval."""
    from rtdic.sim import Disturbance, SpringWall, advance
    from rtdic.sim.plant import Plant, PlantSettings
    from rtdic.sim.trajectory import Cosine

    wall = SpringWall(stiffness=np.array([50.0, 50.0]),
                      location=Cosine.create([0.05, 0.3], [-0.1, -0.1], 2.0, 2))
    dist = Disturbance("sine", 2, 0.5, 1.0)
    q, v, tau = np.array([0.6, 2.7]), np.array([0.1, -0.2]), np.array([0.3, -0.1])
    out = []
    for backend in ("compiled", "python"):
        plant = Plant(two_link_robot, PlantSettings(dt=5e-4, backend=backend), wall, dist)
        out.append(advance(plant, q, v, tau, 10, t=0.25))
    np.testing.assert_allclose(out[0][0], out[1][0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out[0][1], out[1][1], rtol=0, atol=1e-11)
    assert not np.allclose(out[0][0], q)  # it moved
