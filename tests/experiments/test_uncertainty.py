"""The uncertainty section: declared distributions, reproducible draws, Wilson intervals."""

import numpy as np
import pytest

from rtdic.errors import ConfigError
from rtdic.experiments.experiment import load_experiment
from rtdic.experiments.studies.montecarlo import wilson_interval
from tests.helpers import CONFIGS

ROBUST = CONFIGS / "paper_contact_robustness.yaml"


@pytest.fixture(scope="module")
def robust():
    """The shipped robustness study (tuned contact study plus an uncertainty section)."""
    return load_experiment(ROBUST)


def test_a_run_ignores_the_uncertainty_and_says_so(robust):
    """A single run keeps the nominal plant and notes that the uncertainty is not drawn."""
    assert robust.plant.settings.seed == 0 and robust.resolved["plant"]["mass_scale"] == 1.0
    assert any("not drawn by a single run" in n for n in robust.notes)


def test_draws_are_reproducible_per_index_and_seed(robust):
    """Sample i of seed S is the same whenever drawn; other indices and seeds differ."""
    u = robust.uncertainty
    a, b = u.draw(robust, 5, 11), u.draw(robust, 5, 11)
    assert a == b
    assert a.values != u.draw(robust, 6, 11).values != u.draw(robust, 5, 12).values


def test_draws_respect_bounds_and_whole_periods(robust):
    """Uniform and truncated-normal draws stay in their bounds; delays are 1-3 periods."""
    u = robust.uncertainty
    draws = [u.draw(robust, i, 3) for i in range(200)]
    mass = [d.values["mass_scale"] for d in draws]
    xyz = np.array([d.values["payload_xyz"] for d in draws])
    assert 0.7 <= min(mass) and max(mass) <= 1.3
    assert np.all(np.abs(xyz) <= 0.05) and xyz.shape == (200, 3)
    assert {d.values["delay_periods"] for d in draws} == {1, 2, 3}
    d = draws[0]
    k = d.values["delay_periods"]
    assert f"controllers.proposed.delay={0.001 * k}" in d.overrides
    assert len(d.q0_offset) == 2


def test_a_drawn_sample_loads_with_its_values(robust):
    """The overrides of a sample realise its draws in the plant (mass scale, seed, wall)."""
    s = robust.uncertainty.draw(robust, 0, 1)
    exp = load_experiment(ROBUST, s.overrides)
    assert exp.resolved["plant"]["mass_scale"] == s.values["mass_scale"]
    assert exp.plant.settings.seed == s.values["plant_seed"]
    k = np.asarray(exp.resolved["environment"]["stiffness"])
    assert np.allclose(k, 50 * s.values["wall_stiffness_scale"], rtol=1e-15)


@pytest.mark.parametrize(("text", "message"), [
    ("{mass_scale: {low: 0.9}}", "uncertainty.mass_scale.high: is required"),
    ("{mass_scale: {dist: normal, std: 0.1}}", "uncertainty.mass_scale.mean: is required"),
    ("{mass_scale: {low: 1.2, high: 0.8}}", "must be <= high"),
    ("{payload_xyz: {low: [0, 0], high: 1}}", "must have 3 entries"),
    ("{mass_scale: {dist: gauss, mean: 1, std: 0.1}}", "'gauss' is not one of uniform, normal"),
    ("{mass_scal: {low: 1, high: 2}}", "did you mean 'mass_scale'"),
])
def test_bad_distributions_name_the_key(text, message):
    """A wrong distribution is a ConfigError at load time naming its key."""
    with pytest.raises(ConfigError, match=message.replace("[", r"\[")):
        load_experiment(ROBUST, [f"uncertainty={text}"])


def test_wilson_interval_matches_the_closed_form():
    """Wilson's interval: 0/20 gives [0, 0.161], 5/20 gives [0.112, 0.469] (z = 1.96)."""
    assert wilson_interval(0, 20) == pytest.approx((0.0, 0.16113), abs=1e-4)
    assert wilson_interval(5, 20) == pytest.approx((0.11186, 0.46870), abs=1e-4)


@pytest.mark.parametrize("n", [1, 3, 12, 20, 37, 1000])
def test_wilson_interval_contains_the_rate_at_the_extremes(n):
    """No failure, or all: the interval still holds the observed rate (rounding included)."""
    for failures in (0, n):
        low, high = wilson_interval(failures, n)
        assert 0.0 <= low <= failures / n <= high <= 1.0
