"""The fused closed loop (rtdic.sim.fused): the per-sample loop's results, many samples per call."""

import numpy as np
import pytest
import yaml

from rtdic.controllers import ModelBasedImpedanceController, TdeImpedanceController
from rtdic.experiments.experiment import load_experiment
from rtdic.sim.loop import simulate
from tests.helpers import CONFIGS

FUSED = "fused chunks (rtdic.sim.fused.tde_chunk)"
FUSED_MB = "fused chunks (rtdic.sim.fused.model_based_chunk)"
PER_SAMPLE = "per sample (controller.step)"


def _both(exp, name, duration):
    """The run of controller ``name`` fused and per sample."""
    ctrl = exp.controllers[name]
    args = (exp.plant, ctrl, exp.trajectory, exp.impedance, duration, exp.q0, exp.v0)
    return simulate(*args, fuse=True), simulate(*args, fuse=False)


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.fixture(scope="module")
def tuned():
    """The tuned two-link contact study (implicit STA, auto gains)."""
    return load_experiment(CONFIGS / "paper_contact_tuned.yaml")


@pytest.fixture(scope="module")
def panda():
    """The Panda wall study (pose task, null-space term, URDF joint damping)."""
    return load_experiment(CONFIGS / "panda_wall.yaml")


@pytest.mark.parametrize("name", ["proposed", "tdic"])
def test_fused_loop_equals_the_per_sample_loop_two_link(tuned, name):
    """Two-link, 2 s: every logged field agrees to 1e-12 of its scale (only J's twin differs)."""
    fused, per = _both(tuned, name, 2.0)
    assert (fused.info["loop"], per.info["loop"]) == (FUSED, PER_SAMPLE)
    assert set(fused.arrays) == set(per.arrays)
    for key in fused.arrays:
        assert fused.arrays[key].shape == per.arrays[key].shape
        assert _rel(fused.arrays[key], per.arrays[key]) < 1e-12, key


@pytest.mark.parametrize("name", ["proposed", "tdic", "tdic-no-nullspace"])
def test_fused_loop_equals_the_per_sample_loop_panda(panda, name):
    """Panda, 1 s, with and without the null-space term: q, τ, η, drift agree to 1e-11."""
    fused, per = _both(panda, name, 1.0)
    assert fused.info["loop"] == FUSED
    for key in ("q", "v", "tau", "eta", "s", "F_e", "nullspace_drift"):
        assert _rel(fused.arrays[key], per.arrays[key]) < 1e-11, key


def test_controller_state_after_a_fused_run_is_the_per_sample_state(tuned):
    """After a fused run the controller continues on the grid, in the same state."""
    ctrl = tuned.controllers["tdic"]
    args = (tuned.plant, ctrl, tuned.trajectory, tuned.impedance, 0.3, tuned.q0, tuned.v0)
    log = simulate(*args, fuse=True)
    state_fused = ctrl.law_buffers().W.copy()
    k = len(log.arrays["t"]) - 1
    ref = tuned.trajectory.sample((k + 1) * ctrl.period)
    q, v = log.arrays["q"][-1], log.arrays["v"][-1]
    tau_fused = ctrl.step((k + 1) * ctrl.period, q, v, np.zeros(2), ref)
    simulate(*args, fuse=False)
    assert np.allclose(ctrl.law_buffers().W, state_fused, rtol=1e-12, atol=1e-12)
    tau_per = ctrl.step((k + 1) * ctrl.period, q, v, np.zeros(2), ref)
    assert np.allclose(tau_fused, tau_per, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("override", "reason"), [
    ("plant.max_torque=0.5", "torque is NaN or exceeds the limit"),
    ("plant.max_velocity=0.05", "joint speed exceeds the limit"),
])
def test_fused_loop_stops_where_and_why_the_per_sample_loop_does(override, reason):
    """A torque or speed limit stops both loops at the same sample, with the same message."""
    exp = load_experiment(CONFIGS / "paper_contact_tuned.yaml", [override])
    fused, per = _both(exp, "tdic", 1.0)
    assert fused.diverged and per.diverged
    assert fused.reason == per.reason and reason in fused.reason
    assert len(fused.arrays["t"]) == len(per.arrays["t"])
    assert _rel(fused.arrays["q"], per.arrays["q"]) < 1e-12


def test_only_rtdic_compiled_controllers_are_fused(tuned):
    """Python-backend and subclassed controllers keep the per-sample loop."""
    class Custom(TdeImpedanceController):
        def _compute(self, *args):  # noqa: ANN001, ANN202 - a user's own law
            return super()._compute(*args)

    base = tuned.controllers["tdic"]
    custom = Custom(base.robot, base.impedance, base.sampling, base.m_bar, base.gains, None,
                    name="custom")
    slow = TdeImpedanceController(base.robot, base.impedance, base.sampling, base.m_bar,
                                  base.gains, None, name="slow", backend="python")
    slow_mb = ModelBasedImpedanceController(base.robot, base.impedance, base.sampling,
                                            name="slow-impedance", backend="python")
    for ctrl in (custom, slow, slow_mb):
        assert ctrl.fused_law() is None, ctrl.name  # the public question the loop asks
        log = simulate(tuned.plant, ctrl, tuned.trajectory, tuned.impedance, 0.05, tuned.q0,
                       tuned.v0)
        assert log.info["loop"] == PER_SAMPLE, ctrl.name
    assert base.fused_law() == "tde"
    assert tuned.controllers["impedance"].fused_law() == "model_based"


@pytest.mark.parametrize(("config", "duration", "tol"), [
    ("paper_contact_tuned.yaml", 2.0, 1e-12), ("panda_wall.yaml", 1.0, 1e-10)])
def test_model_based_fused_equals_per_sample(config, duration, tol):
    """The model-based law fused (the chain's M⁻¹, C q̇ + g, J̇ q̇) equals the per-sample loop.

    Every logged field, relative to its scale (Pinocchio's and the chain's model terms differ
    by round-off: the Panda's payload-blind law drifts to 5e-12 over 1 s).
    """
    exp = load_experiment(CONFIGS / config)
    fused, per = _both(exp, "impedance", duration)
    assert (fused.info["loop"], per.info["loop"]) == (FUSED_MB, PER_SAMPLE)
    for key in fused.arrays:
        assert _rel(fused.arrays[key], per.arrays[key]) < tol, key


def test_model_based_fused_stops_at_the_singularity_as_per_sample():
    """A condition limit the path crosses: both loops stop at the same sample, same reason."""
    exp = load_experiment(CONFIGS / "paper_contact.yaml",
                          ["trajectory.amplitude=[-0.65, -0.65]", "robot.cond_limit=10"])
    fused, per = _both(exp, "impedance", 2.0)
    assert fused.diverged and per.diverged and fused.reason == per.reason
    assert "singular" in fused.reason
    assert len(fused.arrays["t"]) == len(per.arrays["t"])


@pytest.mark.parametrize("task", ["pose", "position"])
def test_fused_loops_equal_the_per_sample_loop_bravo(tmp_path, task):
    """Bravo 7 (continuous joints, nq = 9 ≠ nv = 6): every law fused equals it per sample.

    The chain's kinematics, model terms and (position task, redundant) ``q_n ⊖ q`` against
    Pinocchio's in the per-sample law: every logged field to 1e-11 of its scale (at least 1:
    the model-based law's ``η`` is round-off, 1e-14) over 1 s.
    """
    from tests.sim.test_backends import bravo_config

    path = tmp_path / "bravo.yaml"
    path.write_text(yaml.safe_dump(bravo_config(task)))
    exp = load_experiment(path)
    assert exp.plant.backend.used == "compiled" and exp.robot.nq == 9
    assert exp.robot.is_redundant == (task == "position")
    for name, loop in (("proposed", FUSED), ("tdic", FUSED), ("impedance", FUSED_MB)):
        fused, per = _both(exp, name, 1.0)
        assert (fused.info["loop"], per.info["loop"]) == (loop, PER_SAMPLE)
        assert set(fused.arrays) == set(per.arrays)
        for key in fused.arrays:
            a, b = fused.arrays[key], per.arrays[key]
            assert np.max(np.abs(a - b)) < 1e-11 * max(1.0, np.max(np.abs(b))), (name, key)
