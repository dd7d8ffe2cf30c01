"""Tests of rtdic.experiments.plots: every figure is a PNG, headless, without pyplot state.

The logs are synthetic (no robot): a well-behaved run and a diverging one whose arrays grow
to huge values and end in NaN, as a truncated diverged run does.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rtdic.experiments.plots import save_figures
from rtdic.experiments.plots.common import limits as _limits
from rtdic.sim.loop import LOG_FIELDS, RunLog

N, M, NV = 200, 2, 2
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
NAMES = [
    "impedance_error.png",
    "position_error.png",
    "trajectory.png",
    "force.png",
    "torques.png",
    "ideal_deviation.png",
]


def _arrays(n: int, m: int, nv: int, p: int, scale: float = 1.0) -> dict[str, np.ndarray]:
    """Smooth synthetic signals of every logged field (``p`` position axes)."""
    t = np.linspace(0.0, 2.0, n)
    wave = np.sin(2.0 * t)[:, None] * np.arange(1, m + 1)
    x_d = np.column_stack([0.1 - 0.1 * np.cos(2.0 * t)] * m)
    e = 0.01 * scale * wave
    e_ideal = 0.009 * wave
    joint = np.cos(t)[:, None] * np.arange(1, nv + 1)
    return {
        "t": t,
        "q": joint,
        "v": -joint,
        "tau": 5.0 * scale * joint,
        "x": x_d - e,
        "x_d": x_d,
        "x_ideal": x_d - e_ideal,
        "e": e,
        "e_dot": 0.02 * wave,
        "e_ideal": e_ideal,
        "xddot": -0.04 * wave,
        "eta": 0.3 * scale * wave,
        "F_e": 2.0 * scale * wave,
        "F_e_measured": 2.0 * scale * wave,
        "d_x": 0.5 * np.column_stack([np.sin(t)] * m),
        "s": 0.1 * wave,
        "x_e": x_d[:, :p] - 0.05,
    }


def _diverging(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The same signals blowing up after t = 1 s and NaN over the last 20 samples."""
    out = {}
    growth = np.exp(np.clip(arrays["t"] - 1.0, 0.0, None) * 40.0)
    for key, a in arrays.items():
        if key in ("t", "x_d", "x_e"):
            out[key] = a.copy()
            continue
        b = a * (growth if a.ndim == 1 else growth[:, None])
        b[-20:] = np.nan
        out[key] = b
    return out


@pytest.fixture
def logs():
    """A well-behaved run and a diverging run with big values and a NaN tail."""
    good = _arrays(N, M, NV, M)
    return {
        "TDE": RunLog("TDE", good),
        "robust TDE": RunLog("robust TDE", _diverging(good), diverged=True, reason="test"),
    }


def _check_pngs(paths, tmp_path):
    """Every path is a non-trivial PNG in tmp_path, and pyplot holds no figure."""
    assert [p.name for p in paths] == NAMES
    for path in paths:
        assert path.parent == tmp_path
        assert path.is_file()
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC
        assert len(data) > 5_000
    assert plt.get_fignums() == []


def test_synthetic_logs_cover_every_field():
    """The synthetic logs hold exactly the fields a simulation logs."""
    assert set(_arrays(N, M, NV, M)) == set(LOG_FIELDS)


def test_save_figures_writes_pngs(logs, tmp_path):
    """The six figures are written as PNG files and no pyplot figure is left behind."""
    plt.close("all")
    paths = save_figures(
        logs, tmp_path, axis_names=("x", "y"), n_position=2, steady_from=1.0, title="test"
    )
    _check_pngs(paths, tmp_path)


def test_save_figures_single_position_axis_no_wall(tmp_path):
    """A one-position-axis task with an orientation axis is drawn versus time."""
    logs = {"TDE": RunLog("TDE", _arrays(N, 2, 3, 1))}
    paths = save_figures(logs, tmp_path, axis_names=("x", "rz"), n_position=1, has_wall=False)
    _check_pngs(paths, tmp_path)


def test_save_figures_empty_and_all_nan(tmp_path):
    """Empty and all-NaN logs give placeholder figures instead of errors or warnings."""
    full = _arrays(N, M, NV, M)
    empty = {key: a[:0] for key, a in full.items()}
    nan = {key: np.full_like(a, np.nan) if key != "t" else a for key, a in full.items()}
    logs = {"empty": RunLog("empty", empty, diverged=True), "nan": RunLog("nan", nan)}
    paths = save_figures(logs, tmp_path, axis_names=("x", "y"), n_position=2, steady_from=1.0)
    _check_pngs(paths, tmp_path)
    assert save_figures({}, tmp_path / "none", axis_names=("x", "y"), n_position=2)


def test_limits_ignore_diverged_run():
    """The y-range comes from the run that did not diverge, padded by 8 % of its span."""
    t = np.linspace(0.0, 1.0, 101)
    good = np.sin(2.0 * np.pi * t)
    bad = 1e9 * t
    lo, hi = _limits([(t, good, True), (t, bad, False)], 0.0, (0.0, 100.0))
    assert lo == pytest.approx(-1.0 - 0.16, abs=1e-3)
    assert hi == pytest.approx(1.0 + 0.16, abs=1e-3)
