"""The implicit robust term in the closed loop with the TDE: two-link contact study and Panda.

Against the explicit realisation and TDIC in the same run, over the metrics window; the numbers
in the comments are what this machine measured (README, "The robust term").
"""

from __future__ import annotations

import numpy as np
import pytest

import rtdic
from rtdic.controllers import StaGains
from rtdic.controllers.gains import TABLE_I_STA
from tests.helpers import CONFIGS, PAPER_CONTACT, PAPER_TUNED

TABLE_I = "{gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}"


def _metrics(exp, log):
    a = log.arrays
    w = a["t"] >= exp.steady_from
    dev = a["e"][w] - a["e_ideal"][w]
    return (float(np.sqrt(np.mean(a["eta"][w] ** 2, axis=0)).max()),
            float(np.abs(a["eta"][w]).max()), float(np.sqrt(np.mean(dev ** 2, axis=0)).max()))


@pytest.fixture(scope="module")
def tuned():
    """The tuned contact study (implicit, auto gains) and its Table I explicit variant, 10 s."""
    cfg = PAPER_TUNED
    auto = rtdic.load_experiment(cfg)
    explicit = rtdic.load_experiment(cfg, [f"controllers.proposed.sta={TABLE_I}"])
    return auto, auto.run(["proposed", "tdic"]), explicit, explicit.run(["proposed"])


def test_auto_gains_follow_the_lag(tuned):
    """sta.gains: auto resolves Table I's gains x 0.1 at the study's 54 ms lag, into the summary."""
    auto = tuned[0]
    sta = auto.controllers["proposed"].sta
    assert sta.discretization == "implicit"
    tau = auto.tde_check()["proposed"]["lag_time_constant_s"]
    assert tau == pytest.approx(0.0543, rel=0.01)
    assert sta == StaGains.for_lag(tau, "implicit")
    assert sta.gamma01 == pytest.approx(15 * 0.1 * (0.055 / tau) ** 1.7)
    resolved = auto.resolved["controllers"][0]["sta"]
    assert resolved["gains"] == "auto" and resolved["gamma01"] == sta.gamma01
    assert StaGains.for_lag(1e-3).gamma01 == TABLE_I_STA[0]  # short lags keep Table I


def test_implicit_auto_beats_tdic_and_the_explicit_law(tuned):
    """Contact, 1 ms, M̄ = 0.1: η 13x below TDIC's, 100x below the explicit law's (measured)."""
    auto, res, explicit, res_e = tuned
    eta_a, max_a, dev_a = _metrics(auto, res["proposed"])
    eta_t, max_t, dev_t = _metrics(auto, res["tdic"])
    eta_e, max_e, _ = _metrics(explicit, res_e["proposed"])
    assert eta_a < eta_t / 5 and max_a < max_t / 3  # measured 0.0056 vs 0.086; 0.02 vs 0.15
    assert dev_a < dev_t / 5  # 2.6e-5 vs 6.1e-4 m
    assert eta_a < eta_e / 30 and max_a < max_e / 30  # explicit Table I: 0.54, max 2.6


def test_implicit_law_on_the_panda_is_no_worse_than_explicit():
    """Panda pose task pressing a wall, 2 s: the implicit law's η is below the explicit one's."""
    cfg = CONFIGS / "panda_wall.yaml"
    over = ["duration=2.0", "metrics.steady_from=1.0"]
    imp = rtdic.load_experiment(cfg, over)
    exp_ = rtdic.load_experiment(cfg, [*over, "controllers.proposed.sta.discretization=explicit"])
    a, b = imp.run(["proposed", "tdic"]), exp_.run(["proposed"])
    eta_i, max_i, _ = _metrics(imp, a["proposed"])
    eta_e, max_e, _ = _metrics(exp_, b["proposed"])
    eta_t, max_t, _ = _metrics(imp, a["tdic"])
    assert eta_i < eta_e and max_i < max_e
    assert max_i < max_t


@pytest.mark.parametrize(("sta", "message"), [
    ("{gains: auto, gamma01: 3}",
     r"controllers\[proposed\]\.sta\.gamma01: sta\.gains: auto chooses"),
    ("{gains: manual}",
     r"controllers\[proposed\]\.sta\.gains: 'manual' is not one of explicit, auto"),
    ("{discretization: implict, gains: auto}",
     r"sta\.discretization: 'implict' is not one of explicit, implicit; did you mean 'implicit'"),
])
def test_sta_keys_are_checked(sta, message):
    """Contradictory or misspelt sta keys are ConfigErrors naming the key."""
    with pytest.raises(rtdic.ConfigError, match=message):
        rtdic.load_experiment(PAPER_TUNED,
                              [f"controllers.proposed.sta={sta}"])


def test_explicit_discretization_is_bit_for_bit_the_default():
    """Writing discretization: explicit changes nothing: the Table I configs stay literal."""
    cfg = PAPER_CONTACT
    over = ["duration=1.0", "metrics.steady_from=0.5"]
    a = rtdic.load_experiment(cfg, over).run(["proposed"])["proposed"].arrays
    b = rtdic.load_experiment(cfg, [*over, "controllers.proposed.sta.discretization=explicit"]
                              ).run(["proposed"])["proposed"].arrays
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
