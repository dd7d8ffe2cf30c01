"""Tests of rtdic.experiments.plots: every figure is a PNG, headless, without pyplot state.

The logs are synthetic (no robot): a well-behaved run and a diverging one whose arrays grow
to huge values and end in NaN, as a truncated diverged run does.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rtdic.controllers.registry import CONTROLLER_TYPES
from rtdic.experiments.plots import make_figures, predicted_force, save_figures
from rtdic.experiments.plots.common import limits as _limits
from rtdic.experiments.plots.common import prepare
from rtdic.experiments.plots.style import TYPE_STYLES, controller_styles
from rtdic.experiments.plots.time_series import PREDICTED_FORCE
from rtdic.sim.contact import SPRING_WALL, ContactParams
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


# ----------------------------------------------------------------------------- informative
K_E, K_M, INSIDE = 50.0, 60.0, 0.05  # wall [N/m], impedance [N/m], reference inside [m]


def _spring_wall(p: int = 2) -> ContactParams:
    """A unilateral spring wall on every position axis, filling x > x_e."""
    return ContactParams(SPRING_WALL, np.arange(p), False, np.full(p, K_E), np.zeros(p),
                         np.ones(p), False, True, np.zeros(3), 0.0, 0.0)


def _contact_logs() -> dict[str, RunLog]:
    """Three runs against a wall: two tracking (0.5 mm and 2 mm off the ideal), one lost."""
    t = np.linspace(0.0, 4.0, 401)
    x_d = np.column_stack([0.1 - 0.1 * np.cos(2.0 * t)] * 2)
    x_e = x_d - INSIDE
    offset = K_E * INSIDE / (K_M + K_E)  # the ideal response's static compliance [m]
    x_ideal = x_d - offset * (1.0 - np.exp(-5.0 * t))[:, None]
    wobble = np.column_stack([np.sin(3.0 * t), np.cos(3.0 * t)])
    logs = {}
    for name, amp in (("proposed", 5e-4), ("tdic", 2e-3), ("lost", 0.3)):
        x = x_ideal + amp * wobble
        arrays = _arrays(len(t), 2, 2, 2)
        arrays.update(t=t, x=x, x_d=x_d, x_ideal=x_ideal, e=x_d - x, e_ideal=x_d - x_ideal,
                      x_e=x_e, F_e=np.minimum(K_E * (x_e - x), 0.0))
        logs[name] = RunLog(name, arrays)
    return logs


TYPES = {"proposed": "rtdic", "tdic": "tdic", "lost": "tdic"}


def _contact_figures():
    return make_figures(_contact_logs(), axis_names=("x", "y"), n_position=2, steady_from=2.0,
                        controller_types=TYPES, contact=_spring_wall())


def test_contact_path_figure_zooms_to_the_tracking_controllers():
    """The tracking-error panel spans the tracking runs' window data, not the lost run's."""
    fig = _contact_figures()["trajectory"]
    [err] = [ax for ax in fig.axes if ax.get_title() == "tracking error in the plane"]
    assert err.get_xlabel() == "x − x_d [mm]"
    logs = _contact_logs()
    window = logs["tdic"].arrays["t"] >= 2.0
    d = 1e3 * (logs["tdic"].arrays["x"] - logs["tdic"].arrays["x_d"])[window]
    lo, hi = err.get_xlim()
    assert lo <= d[:, 0].min() and hi >= d[:, 0].max()
    assert hi - lo < 2.0 * (d[:, 0].max() - d[:, 0].min()) + 1.0  # zoomed: mm, not the 0.3 m
    notes = " ".join(t.get_text() for t in err.texts)
    assert "not in the zoom: lost (TDIC)" in notes
    penetration = [ax for ax in fig.axes if ax.get_ylabel().startswith("into wall")]
    assert [ax.get_ylabel() for ax in penetration] == ["into wall x [mm]", "into wall y [mm]"]


def test_predicted_force_is_the_wall_on_the_ideal_response():
    """force.png's dashed line is K_e (x_e − x_ideal) where the wall pushes, zero elsewhere."""
    logs = _contact_logs()
    fig = _contact_figures()["force"]
    a = logs["proposed"].arrays
    expected = np.where(a["x_e"] - a["x_ideal"] < 0.0, K_E * (a["x_e"] - a["x_ideal"]), 0.0)
    for col, ax in enumerate(fig.axes):
        [line] = [ln for ln in ax.get_lines() if ln.get_label() == PREDICTED_FORCE]
        np.testing.assert_allclose(line.get_ydata(), expected[:, col], atol=1e-12)


def test_predicted_force_at_rest_is_the_series_spring():
    """At the ideal response's rest point the prediction is −K_m K_e / (K_m + K_e) · p."""
    t = np.linspace(0.0, 1.0, 11)
    x_d, x_e = np.zeros((11, 2)), np.full((11, 2), -INSIDE)
    x_rest = (K_M * x_d + K_E * x_e) / (K_M + K_E)  # K_m (x − x_d) = K_e (x_e − x)
    f = predicted_force(_spring_wall(), t, x_rest, x_e)
    np.testing.assert_allclose(f, -K_M * K_E / (K_M + K_E) * INSIDE, rtol=1e-12)


def test_legends_sit_outside_the_axes():
    """Every figure has one legend, and its box overlaps no axes' box."""
    for stem, fig in _contact_figures().items():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        assert len(fig.legends) == 1, stem
        box = fig.legends[0].get_window_extent(renderer)
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent(renderer)), stem


def test_one_colour_and_name_per_controller_type():
    """Runs of one type share its colour (next line style); names come from the type."""
    runs = prepare(_contact_logs(), TYPES)
    style = {run.style.label.split(" (")[0]: run.style for run in runs}
    assert [run.label for run in runs] == ["proposed (TDE + STA)", "TDIC", "lost (TDIC)"]
    assert runs[1].style.color == runs[2].style.color == TYPE_STYLES["tdic"].color
    assert (runs[1].style.linestyle, runs[2].style.linestyle) == ("-", "--")
    assert style["proposed"].color == TYPE_STYLES["rtdic"].color
    assert controller_styles({"impedance": "impedance"})["impedance"].label == \
        "model-based impedance"
    assert set(TYPE_STYLES) == set(CONTROLLER_TYPES)


def test_rotational_axes_are_labelled_in_rad():
    """For a pose task the orientation axes' labels say rad (and rad/s² for η)."""
    logs = {"TDE": RunLog("TDE", _arrays(N, 6, 7, 3))}
    figs = make_figures(logs, axis_names=("x", "y", "z", "rx", "ry", "rz"), n_position=3,
                        has_wall=False)
    e_labels = [ax.get_ylabel() for ax in figs["position_error"].axes]
    eta_labels = [ax.get_ylabel() for ax in figs["impedance_error"].axes]
    assert e_labels == ["e_x [m]", "e_y [m]", "e_z [m]", "e_rx [rad]", "e_ry [rad]",
                        "e_rz [rad]"]
    assert all(lab.endswith("[rad/s²]") for lab in eta_labels[3:])
    assert all(lab.endswith("[m/s²]") for lab in eta_labels[:3])


def test_nullspace_drift_figure_only_for_redundant_arms(tmp_path):
    """A log with nullspace_drift adds nullspace_drift.png (log scale when drifts differ)."""
    plain = _arrays(N, 3, 7, 3)
    drift = dict(plain, nullspace_drift=np.linspace(0.0, 2.0, N))
    held = dict(plain, nullspace_drift=np.linspace(0.0, 1e-3, N))
    logs = {"free": RunLog("free", drift), "held": RunLog("held", held)}
    paths = save_figures(logs, tmp_path, axis_names=("x", "y", "z"), n_position=3)
    assert [p.name for p in paths] == [*NAMES, "nullspace_drift.png"]
    fig = make_figures(logs, axis_names=("x", "y", "z"), n_position=3)["nullspace_drift"]
    assert fig.axes[0].get_yscale() == "log"
    assert fig.axes[0].get_ylabel() == "‖(I − J⁺J)(q − q0)‖ [rad]"
    none = save_figures({"a": RunLog("a", plain)}, tmp_path / "b", axis_names=("x", "y", "z"),
                        n_position=3)
    assert "nullspace_drift.png" not in [p.name for p in none]
