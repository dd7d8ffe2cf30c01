"""Tests of the two backends of the closed loop: compiled and plain Python give the same run.

The *python* path is the one source of :mod:`rtdic.sim.interval` run uncompiled on the
Pinocchio engine (``plant.backend="python"``) with the laws run uncompiled
(``controllers.*.backend="python"``); the *compiled* path is every default (compiled loop, chain
ABA and controller kernels). Signals agree to 1e-9 relative to their largest magnitude over
durations where the comparison means something: the proposed law's discrete super-twisting term
amplifies round-off (the Table I run is chaotic after ~3 s; the tuned run's chattering bursts
near 3 s, 6.5 s and 9.5 s grow a 1e-15 perturbation of ``q0`` to 1e-3 rad by 10 s, see README
"Speed"), so the proposed law is compared before its first burst and the smooth controllers
over the full runs.
"""


import numpy as np
import pinocchio as pin
import pytest
import yaml

from rtdic.experiments.experiment import load_experiment
from rtdic.sim.loop import simulate
from tests.helpers import PAPER_CONTACT, PAPER_TUNED

PYTHON = ("plant.backend=python", "controllers.*.backend=python")
COMPARED = ("q", "v", "tau", "x", "e", "eta", "s", "x_ideal", "F_e", "F_e_measured", "x_e",
            "d_x", "nullspace_drift")
PANDA_MBAR = [
    [5.5022, -0.0992, 0.5622, 0.0224, 1.1203, 0.0016],
    [-0.0992, 2.1513, -0.0188, -0.3673, -0.0226, 0.0002],
    [0.5622, -0.0188, 2.5381, 0.0338, 0.2255, 0.0],
    [0.0224, -0.3673, 0.0338, 0.081, 0.0073, -0.0001],
    [1.1203, -0.0226, 0.2255, 0.0073, 0.2542, -0.0004],
    [0.0016, 0.0002, 0.0, -0.0001, -0.0004, 0.0033],
]
COMPILED = {"requested": "auto", "used": "compiled", "reason": "auto: the compiled kernels apply"}
REQUESTED_PYTHON = {"requested": "python", "used": "python", "reason": "requested"}


def _pair(path, overrides=()):
    """The experiment twice: compiled (defaults) and python (plant and controllers)."""
    compiled = load_experiment(path, list(overrides))
    python = load_experiment(path, [*overrides, *PYTHON])
    assert compiled.plant.backend.used == "compiled" and python.plant.backend.used == "python"
    assert compiled.plant.chain is not None and python.plant.chain is None
    for exp, used in ((compiled, "compiled"), (python, "python")):
        assert {c.backend.used for c in exp.controllers.values()} == {used}
    return compiled, python


def _run(exp, name, duration, progress=None):
    return simulate(exp.plant, exp.controllers[name], exp.trajectory, exp.impedance, duration,
                    exp.q0, exp.v0, progress=progress)


def _orientation_as_rotation(x, task):
    """Orientation rows as rotation matrices (``log3`` may switch branch at θ = π)."""
    if not task.orientation:
        return x
    p = task.n_position
    rot = np.array([pin.exp3(row[p:]) for row in x]).reshape(len(x), 9)
    return np.hstack([x[:, :p], rot])


def _assert_same(compiled, python, name, duration, rtol=1e-9):
    a, b = _run(compiled, name, duration), _run(python, name, duration)
    engine_a, engine_b = a.info["backend"].pop("engine"), b.info["backend"].pop("engine")
    assert engine_a["used"] == engine_b["used"] == "pinocchio"
    assert a.info["backend"] == {"controller": COMPILED, "plant": COMPILED}
    assert b.info["backend"] == {"controller": REQUESTED_PYTHON, "plant": REQUESTED_PYTHON}
    assert (a.diverged, a.reason) == (b.diverged, b.reason)
    assert set(a.arrays) == set(b.arrays)
    task = compiled.robot.task
    for key in COMPARED:
        if key not in b.arrays:
            continue
        x, y = a.arrays[key], b.arrays[key]
        if key == "x":
            x, y = _orientation_as_rotation(x, task), _orientation_as_rotation(y, task)
        assert x.shape == y.shape, key
        scale = max(1.0, float(np.abs(y).max()))
        np.testing.assert_allclose(x, y, rtol=0.0, atol=rtol * scale, err_msg=f"{name}: {key}")
    np.testing.assert_array_equal(a.arrays["t"], b.arrays["t"])
    return a, b


@pytest.fixture(scope="module")
def table1():
    return _pair(PAPER_CONTACT)


@pytest.fixture(scope="module")
def tuned():
    return _pair(PAPER_TUNED)


@pytest.mark.parametrize("name", ["proposed", "tdic", "impedance"])
def test_paper_study_backends_agree_for_its_first_2s(table1, name):
    """Table I (5 ms): q, v, τ, x, η, s, x_ideal agree to 1e-9 over 0–2 s (before the chaos)."""
    _assert_same(*table1, name, 2.0)


@pytest.mark.parametrize(("name", "duration"),
                         [("tdic", 10.0), ("impedance", 10.0), ("proposed", 2.5)])
def test_tuned_study_backends_agree(tuned, name, duration):
    """Tuned study (1 ms): TDIC and model-based over all 10 s, the proposed law until 2.5 s."""
    _assert_same(*tuned, name, duration)


@pytest.mark.slow
def test_tuned_proposed_differs_only_as_much_as_rounding_does(tuned):
    """Over 10 s, compiled vs python differ no more than python vs itself with q0(1+1e-15)."""
    compiled, python = tuned
    a, b = _run(compiled, "proposed", 10.0), _run(python, "proposed", 10.0)
    c = simulate(python.plant, python.controllers["proposed"], python.trajectory,
                 python.impedance, 10.0, python.q0 * (1 + 1e-15), python.v0)
    gap = np.abs(a.arrays["q"] - b.arrays["q"]).max()
    sensitivity = np.abs(c.arrays["q"] - b.arrays["q"]).max()
    assert sensitivity > 1e-6  # the run is this sensitive to a 1e-15 perturbation
    assert gap < 10 * sensitivity


@pytest.fixture(scope="module")
def panda(tmp_path_factory):
    """Panda pose task pressing a flat wall (no wall damping: a continuous contact force)."""
    doc = {
        "name": "panda-plane",
        "duration": 1.0,
        "robot": {"example": "panda", "task": "pose"},
        "initial": {"q": [0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398], "v": "auto"},
        "plant": {"dt": 0.0005, "mass_scale": 1.1},
        "trajectory": {"type": "constant", "value": [0, 0, 0], "relative": True},
        "environment": {"type": "plane_wall", "normal": [0, 0, 1], "stiffness": 5000,
                        "location": {"type": "constant", "value": [0, 0, 0.003],
                                     "relative": True}},
        "disturbance": {"type": "sine", "amplitude": [1, 1, 1, 0.1, 0.1, 0.1], "omega": 3.0},
        "impedance": {"M_m": [4, 4, 4, 0.03, 0.03, 0.03], "D_m": [150, 150, 150, 1.5, 1.5, 1.5],
                      "K_m": [900, 900, 900, 12, 12, 12]},
        "metrics": {"steady_from": 0.5},
        "controllers": [
            {"name": "proposed", "type": "rtdic", "period": 0.001, "delay": 0.001,
             "m_bar": PANDA_MBAR,
             "sta": {"gamma01": 15, "gamma02": 0.1, "gamma11": 0.03, "gamma12": 0.03},
             "nullspace": {"stiffness": 20, "damping": [6.5, 11, 9, 9, 2, 2, 0.7]}},
            {"name": "tdic", "type": "tdic", "period": 0.001, "delay": 0.001,
             "m_bar": PANDA_MBAR, "nullspace": {"stiffness": 20, "damping": 5}},
            {"name": "impedance", "type": "impedance", "period": 0.001,
             "nullspace": {"stiffness": 20, "damping": 5}},
        ],
    }
    path = tmp_path_factory.mktemp("panda") / "panda.yaml"
    path.write_text(yaml.safe_dump(doc))
    return _pair(path)


@pytest.mark.parametrize(("name", "duration"),
                         [("tdic", 1.0), ("impedance", 1.0), ("proposed", 0.06)])
def test_panda_pose_on_a_plane_wall_backends_agree(panda, name, duration):
    """Panda (7 joints, pose, null space, plane wall, disturbance) agrees to 1e-9 as well."""
    compiled, _ = panda
    assert compiled.robot.is_redundant
    a, _ = _assert_same(*panda, name, duration)
    assert np.any(a.arrays["F_e"][:, 2] > 0.0)  # the wall was pressed


def bravo_config(task):
    """The Reach Bravo 7 wall study (four continuous joints: nq = 9, nv = 6), 1 s.

    ``task``: ``pose`` or ``position`` (redundant: the null-space term on ``q_n ⊖ q``, and the
    drift ``q ⊖ q0``, of continuous joints).
    """
    return {
        "name": "bravo-wall",
        "duration": 1.0,
        "robot": {"example": "bravo7_no_ee", "ee_frame": "end_effector_ball", "task": task},
        "initial": {"q": [0.0, 2.3, 1.06, 0.0, 1.57, 0.0]},
        "trajectory": {"relative": True, "offset": [0.0, 0.0, -0.005],
                       "amplitude": [0.03, 0.03, 0.0], "omega": [1.0, 1.0, 0.0],
                       "phase": [0.0, -np.pi / 2, 0.0]},
        "environment": {"type": "plane_wall", "normal": [0.0, 0.0, 1.0], "stiffness": 3000.0,
                        "location": {"type": "constant", "value": [0.0, 0.0, -0.002],
                                     "relative": True}},
        "impedance": {"M_m": [1, 1, 1, 0.1, 0.1, 0.1][: 6 if task == "pose" else 3],
                      "bandwidth_hz": 2.0, "damping_ratio": 1.0},
        "controllers": [
            {"name": "proposed", "type": "rtdic", "m_bar": "auto",
             "sta": {"discretization": "implicit", "gains": "auto"}},
            {"name": "tdic", "type": "tdic", "m_bar": "auto"},
            {"name": "impedance", "type": "impedance"},
        ],
    }


@pytest.fixture(scope="module", params=["pose", "position"])
def bravo(request, tmp_path_factory):
    """The Bravo study (:func:`bravo_config`) on both backends."""
    path = tmp_path_factory.mktemp("bravo") / "bravo.yaml"
    path.write_text(yaml.safe_dump(bravo_config(request.param)))
    return _pair(path)


@pytest.mark.parametrize("name", ["proposed", "tdic", "impedance"])
def test_bravo_continuous_joints_backends_agree(bravo, name):
    """The Bravo's continuous joints on the compiled chain: the python loop's run to 1e-9.

    Pose task, and the redundant position task (posture term and null-space drift).
    """
    compiled, _ = bravo
    assert compiled.robot.nq == 9 and compiled.robot.nv == 6
    a, _ = _assert_same(*bravo, name, 1.0)
    assert np.any(a.arrays["F_e"][:, 2] > 0.0)  # the wall was pressed
    for k in (0, 4, 7):  # the continuous joints' (cos, sin) stay on the unit circle
        np.testing.assert_allclose(np.linalg.norm(a.arrays["q"][:, k:k + 2], axis=1), 1.0,
                                   rtol=0.0, atol=1e-12)
    if compiled.robot.is_redundant:
        assert 0.0 < np.max(a.arrays["nullspace_drift"]) < 1.0


def test_force_noise_is_the_same_sequence_on_both_backends():
    """With force noise the measured force (and so the run) is the same draws on both paths."""
    compiled, python = _pair(PAPER_TUNED, ["plant.force_noise_std=0.2", "plant.seed=3"])
    a, _ = _assert_same(compiled, python, "tdic", 1.3)  # 1.3 s: noise is drawn in chunks of 1024
    noise = a.arrays["F_e_measured"] - a.arrays["F_e"]
    assert 0.15 < noise.std() < 0.25


@pytest.mark.parametrize("override", ["plant.max_velocity=2.0", "plant.max_torque=1.0"])
def test_divergence_stops_at_the_same_sample_with_the_same_reason(override):
    """A speed or torque limit stops both paths at the same sample with the same message."""
    compiled, python = _pair(PAPER_CONTACT, [override])
    a = _run(compiled, "proposed", 2.0)
    b = _run(python, "proposed", 2.0)
    assert a.diverged and b.diverged
    assert a.reason == b.reason
    assert len(a.arrays["t"]) == len(b.arrays["t"])


def test_progress_is_reported_alike_on_both_backends():
    """The progress callback sees the same fractions on both paths."""
    compiled, python = _pair(PAPER_TUNED)
    seen = {"compiled": [], "python": []}
    for key, exp in (("compiled", compiled), ("python", python)):
        _run(exp, "tdic", 0.5, progress=seen[key].append)
    assert seen["compiled"] == seen["python"] and len(seen["compiled"]) >= 99
