"""UR5 and Panda in contact: settled errors, normal force, null-space drift.

``configs/ur5_wall.yaml`` and ``configs/panda_wall.yaml``: the tracking errors after the contact
transient, the normal force against the impedance model's prediction, and the Panda's
null-space drift.

Fast tests run each config for 3 s with the metrics window ``t ≥ 1.5 s`` (the slowest time
constant of the target impedance is 1/Γ2 = 0.13 s). Bounds, with the values measured on the
full 5-s runs (README, "Other arms: UR5 and Panda in contact"):

* TDE controllers (proposed, TDIC): tangential position error ``‖e_xy‖ < 0.1 mm`` (measured
  ≤ 8.5 µm), orientation error ``‖e_rot‖ < 2 mrad`` (≤ 0.33 mrad), normal force within 1 % of
  ``F = K_m K_e/(K_m + K_e) p = 11.44 N`` (measured to 4 digits), normal displacement within 1 %
  of ``K_e/(K_m + K_e) p = 12.71 mm``.
* model-based impedance (nominal model, blind to the payload): the payload's weight shows up in
  the force, ``F_n − F > 0.5 m_p g`` (measured +12.0 N with m_p g = 9.8 N on the UR5, +9.7 N with
  7.4 N on the Panda), and the tangential error exceeds 1 mm (4.9 mm, 5.7 mm).
* Panda null space: with the posture term the drift stays below 0.1 rad over the run (measured
  0.041 rad); without it (``tdic-no-nullspace``) it exceeds 1 rad (20.5 rad at 5 s with the
  URDF's joint damping, 22 rad without) and the orientation error exceeds 5 mrad (26 mrad on
  the 5-s run).
* ``rtdic check``: the spectral radius ρ of ``I − M_x⁻¹M̄_x`` on the true plant along the path
  stays below 0.8 (0.66 UR5, 0.74 Panda).

The slow tests run the configs as shipped (5 s, window ``t ≥ 2 s``) with tighter bounds:
``‖e_xy‖ < 10 µm``, ``‖e_rot‖ < 0.5 mrad``, force within 0.1 %, drift < 0.05 rad.
"""

from __future__ import annotations

import numpy as np
import pytest

import rtdic
from tests.helpers import CONFIGS

ARM_CONFIGS = {"ur5": CONFIGS / "ur5_wall.yaml", "panda": CONFIGS / "panda_wall.yaml"}
FAST = ["duration=3.0", "metrics.steady_from=1.5"]
TDE = ("proposed", "tdic")
G = 9.81


def _run(name: str, overrides: list[str]):
    exp = rtdic.load_experiment(ARM_CONFIGS[name], overrides)
    return exp, exp.run()


@pytest.fixture(scope="module")
def ur5():
    """The UR5 study, 3 s, every controller."""
    return _run("ur5", FAST)


@pytest.fixture(scope="module")
def panda():
    """The Panda study, 3 s, every controller."""
    return _run("panda", FAST)


def _window(exp, log) -> dict[str, np.ndarray]:
    a = log.arrays
    w = a["t"] >= exp.steady_from
    return {k: v[w] for k, v in a.items()}


def _prediction(exp, w) -> tuple[float, float, float]:
    """Penetration ``p`` of the reference, and the steady normal force and displacement.

    At rest along the normal (ẋ_n = ẍ_n = 0) η = 0 reads ``K_m (x_d − x)_n = −F_n``; with the
    wall ``F_n = K_e (x_e − x)_n`` this gives ``x − x_d = K_e/(K_m + K_e) p`` and
    ``F_n = K_m K_e/(K_m + K_e) p``, ``p = (x_e − x_d)_n``.
    """
    wall = exp.plant.environment
    n = wall.normal
    p = float(np.mean((w["x_e"] - w["x_d"][:, :3]) @ n))
    k_m, k_e = float(n @ exp.impedance.K_m[:3]), float(wall.stiffness)
    return p, k_m * k_e / (k_m + k_e) * p, k_e / (k_m + k_e) * p


def _errors(w) -> tuple[float, float]:
    return (float(np.max(np.linalg.norm(w["e"][:, :2], axis=1))),
            float(np.max(np.linalg.norm(w["e"][:, 3:], axis=1))))


def _payload_weight(exp) -> float:
    return float(exp.resolved["plant"]["payload"]["mass"]) * G


@pytest.mark.parametrize("study", ["ur5", "panda"])
def test_configs_are_consistent_and_satisfy_the_tde_condition(study, request):
    """Gains are factored (no mismatch) and ρ(I − M_x⁻¹M̄_x) < 0.8 on the plant along the path."""
    exp, _ = request.getfixturevalue(study)
    assert exp.notes == []
    for name in TDE:
        info = exp.controller_info[name]
        assert info["gains_source"] == "factored from impedance"
        np.testing.assert_allclose(info["implied_K_m"], exp.impedance.K_m, rtol=1e-9)
    for rep in exp.tde_check(n_samples=12).values():
        assert rep["max_rho"] < 0.8


@pytest.mark.parametrize("study", ["ur5", "panda"])
@pytest.mark.parametrize("name", TDE)
def test_tde_controllers_settle_on_the_path_and_hold_the_orientation(study, name, request):
    """Proposed and TDIC: ‖e_xy‖ < 0.1 mm and ‖e_rot‖ < 2 mrad after the contact transient."""
    exp, results = request.getfixturevalue(study)
    log = results.logs[name]
    assert not log.diverged, log.reason
    e_xy, e_rot = _errors(_window(exp, log))
    assert e_xy < 1e-4
    assert e_rot < 2e-3


@pytest.mark.parametrize("study", ["ur5", "panda"])
@pytest.mark.parametrize("name", TDE)
def test_normal_force_settles_at_the_impedance_prediction(study, name, request):
    """F_n and the normal displacement match K_m K_e/(K_m+K_e)·p and K_e/(K_m+K_e)·p to 1 %."""
    exp, results = request.getfixturevalue(study)
    w = _window(exp, results.logs[name])
    p, force, shift = _prediction(exp, w)
    assert p == pytest.approx(0.015, rel=1e-9)
    f_n = w["F_e"][:, :3] @ exp.plant.environment.normal
    assert np.all(np.abs(f_n - force) < 0.01 * force)
    x_minus_xd = -w["e"][:, :3] @ exp.plant.environment.normal
    assert np.all(np.abs(x_minus_xd - shift) < 0.01 * shift)


@pytest.mark.parametrize("study", ["ur5", "panda"])
def test_model_based_impedance_feels_the_unknown_payload(study, request):
    """The nominal-model controller presses harder by > half the payload's weight and drifts."""
    exp, results = request.getfixturevalue(study)
    w = _window(exp, results.logs["impedance"])
    _, force, _ = _prediction(exp, w)
    f_n = float(np.mean(w["F_e"][:, :3] @ exp.plant.environment.normal))
    assert f_n - force > 0.5 * _payload_weight(exp)
    assert _errors(w)[0] > 1e-3


def test_panda_nullspace_term_keeps_the_elbow_from_drifting(panda):
    """With the posture term the drift stays < 0.1 rad; without it, > 1 rad and worse tracking."""
    exp, results = panda
    for name in ("proposed", "tdic", "impedance"):
        assert np.max(results.logs[name].arrays["nullspace_drift"]) < 0.1
    free = results.logs["tdic-no-nullspace"]
    assert np.max(free.arrays["nullspace_drift"]) > 1.0
    assert _errors(_window(exp, free))[1] > 5e-3


def test_ur5_logs_no_nullspace_drift(ur5):
    """A square pose task has no null space: the drift array is not logged."""
    _, results = ur5
    assert all("nullspace_drift" not in log.arrays for log in results.logs.values())


@pytest.mark.slow
@pytest.mark.parametrize("study", ["ur5", "panda"])
def test_full_studies_as_shipped(study):
    """The 5-s configs: TDE errors < 10 µm / 0.5 mrad, force to 0.1 %, drift < 0.05 rad."""
    exp, results = _run(study, [])
    for name in TDE:
        w = _window(exp, results.logs[name])
        e_xy, e_rot = _errors(w)
        assert e_xy < 1e-5 and e_rot < 5e-4
        _, force, _ = _prediction(exp, w)
        f_n = w["F_e"][:, :3] @ exp.plant.environment.normal
        assert np.all(np.abs(f_n - force) < 1e-3 * force)
        if study == "panda":
            assert np.max(results.logs[name].arrays["nullspace_drift"]) < 0.05


def test_spectral_radius_is_the_generalized_eigenvalue_bound():
    """ρ = max|1 − μ|, μ from M̄ v = μ M_x v, is ≤ Ω; for M̄ = c M_x it is exactly |1 − c|."""
    exp = rtdic.load_experiment(ARM_CONFIGS["ur5"], FAST)
    robot, q0 = exp.robot, exp.q0
    m_x = robot.cartesian_model(q0, np.zeros(robot.nv)).M_x
    m_bar = exp.controllers["tdic"].m_bar
    rep = rtdic.controllers.tde_condition(robot, m_bar, [q0])
    mu = np.linalg.eigvals(np.linalg.solve(m_x, m_bar)).real
    assert rep.max_rho == pytest.approx(np.max(np.abs(1.0 - mu)), rel=1e-9)
    assert rep.max_rho <= rep.max_omega + 1e-12
    exact = rtdic.controllers.tde_condition(robot, 0.3 * m_x, [q0])
    assert exact.max_rho == pytest.approx(0.7, rel=1e-9)
