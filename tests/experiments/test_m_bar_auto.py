"""``m_bar: auto`` and ``m_bar: {fraction: F}``: F·M_x(q0) of the nominal model, resolved."""

from __future__ import annotations

import numpy as np
import pytest

import rtdic
from tests.helpers import CONFIGS, PAPER_TUNED

STA = "controllers.proposed.sta={gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}"


@pytest.mark.parametrize(("spec", "fraction"), [("auto", 0.5), ("{fraction: 0.25}", 0.25)])
def test_m_bar_is_a_fraction_of_the_nominal_inertia_at_q0(spec, fraction):
    """The full matrix F·M_x(q0), in the controller, its info and the resolved config."""
    exp = rtdic.load_experiment(PAPER_TUNED, [f"controllers.proposed.m_bar={spec}", STA])
    M = exp.robot.cartesian_model(exp.q0, np.zeros(exp.robot.nv), backend="python").M_x
    expected = fraction * 0.5 * (M + M.T)
    ctrl = exp.controllers["proposed"]
    np.testing.assert_allclose(ctrl.m_bar, expected, rtol=1e-12)
    assert abs(ctrl.m_bar[0, 1]) > 0  # the full matrix, not its diagonal
    np.testing.assert_allclose(exp.resolved["controllers"][0]["m_bar"], expected, rtol=1e-12)
    assert exp.controller_info["proposed"]["m_bar_source"].startswith(f"{fraction:g} M_x(q0)")


def test_shipped_panda_config_uses_auto_and_reproduces_the_pasted_matrix():
    """panda_wall.yaml says m_bar: auto; it equals the 0.5 M_x(q0) once pasted, to 1e-4."""
    exp = rtdic.load_experiment(CONFIGS / "panda_wall.yaml")
    assert exp.controllers["proposed"].m_bar[0, 0] == pytest.approx(5.5022, abs=1e-4)
    assert exp.controllers["proposed"].m_bar[1, 3] == pytest.approx(-0.3673, abs=1e-4)


@pytest.mark.parametrize(("spec", "message"), [
    ("{fraction: 2.5}", r"m_bar\.fraction: must be < 2"),
    ("{fraction: -1}", r"m_bar\.fraction: must be > 0"),
    ("{fration: 0.5}", r"m_bar\.fration: unknown key"),
    ("automatic", r"m_bar: must be a number or a list"),
])
def test_bad_m_bar_specs_are_config_errors(spec, message):
    """A fraction out of (0, 2), a misspelt key or word: ConfigErrors naming m_bar."""
    with pytest.raises(rtdic.ConfigError, match=message):
        rtdic.load_experiment(PAPER_TUNED, [f"controllers.proposed.m_bar={spec}"])


def test_auto_gains_refuse_a_tde_that_does_not_converge():
    """0.5 M_x(q0) exceeds 2 M_x elsewhere on the two-link path: sta.gains: auto says why."""
    with pytest.raises(rtdic.ConfigError, match=r"sta\.gains: auto: the TDE does not converge"):
        rtdic.load_experiment(PAPER_TUNED, ["controllers.proposed.m_bar=auto"])
