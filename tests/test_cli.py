"""Tests of rtdic.cli: ``rtdic run`` writes the run folder of the contract, ``check`` reports."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from rtdic.cli import main
from rtdic.experiments.output.results import load_run
from tests.helpers import PAPER_CONTACT, TWO_LINK_URDF

SHORT = ["--set", "duration=0.5", "--set", "metrics.steady_from=0.25"]
CONTROLLERS = ["proposed", "tdic", "impedance"]
M, NQ, NV = 2, 2, 2  # task axes, joint positions, joint velocities of the two-link arm
N_SAMPLES = 101  # 0.5 s at the 5 ms control period, both ends included
LOG_SHAPES = {
    "t": (N_SAMPLES,), "q": (N_SAMPLES, NQ), "v": (N_SAMPLES, NV), "tau": (N_SAMPLES, NV),
    "x": (N_SAMPLES, M), "x_d": (N_SAMPLES, M), "e": (N_SAMPLES, M), "e_dot": (N_SAMPLES, M),
    "eta": (N_SAMPLES, M), "F_e": (N_SAMPLES, M), "s": (N_SAMPLES, M),
}
FIGURES = ["impedance_error.png", "position_error.png", "trajectory.png", "force.png",
           "torques.png", "ideal_deviation.png"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """``rtdic run configs/paper_contact.yaml`` for 0.5 s without figures."""
    out = tmp_path_factory.mktemp("cli") / "paper"
    code = main(["run", str(PAPER_CONTACT), "--out", str(out), "--no-plots", "--quiet", *SHORT])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def summary(run_folder):
    return json.loads((run_folder / "summary.json").read_text())


@pytest.fixture(scope="module")
def logs(run_folder):
    out = {}
    for name in CONTROLLERS:
        with np.load(run_folder / name / "log.npz") as data:
            out[name] = {k: data[k] for k in data.files}
    return out


@pytest.fixture(scope="module")
def check_output():
    """Stdout of ``rtdic check configs/paper_contact.yaml`` and its exit code."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["check", str(PAPER_CONTACT)])
    return code, buf.getvalue()


# ----------------------------------------------------------------------------- run folder
def test_summary_has_the_contract_keys(summary):
    """summary.json has experiment, config and per-controller metrics of per-axis length."""
    assert summary["experiment"] == "paper-contact"
    assert list(summary["controllers"]) == CONTROLLERS
    for name, entry in summary["controllers"].items():
        for key in ("rms_eta", "rms_e", "max_abs_e", "mean_F_e"):
            assert isinstance(entry[key], list) and len(entry[key]) == M, (name, key)
            assert all(isinstance(v, float) for v in entry[key]), (name, key)
        assert len(entry["max_abs_tau"]) == NV
        assert entry["diverged"] is False


def test_summary_config_is_the_resolved_config_with_overrides(summary):
    """``config`` is the resolved document: overrides applied, paths absolute, defaults explicit."""
    config = summary["config"]
    assert config["duration"] == 0.5
    assert config["metrics"]["steady_from"] == 0.25
    assert config["robot"]["urdf"] == str(TWO_LINK_URDF.resolve())
    assert config["plant"]["integrator"] == "rk4"
    assert [c["name"] for c in config["controllers"]] == CONTROLLERS


def test_log_arrays_have_the_contract_names_and_shapes(logs):
    """Each NAME/log.npz has t, q, v, tau, x, x_d, e, e_dot, eta, F_e, s, time along axis 0."""
    for name, arrays in logs.items():
        for key, shape in LOG_SHAPES.items():
            assert arrays[key].shape == shape, (name, key, arrays[key].shape)
        np.testing.assert_allclose(arrays["t"], 0.005 * np.arange(N_SAMPLES), atol=1e-12)
        assert np.all(np.isfinite(arrays["eta"]))


def test_summary_metrics_are_taken_over_the_steady_window(summary, logs):
    """rms_eta, rms_e, max_abs_e, mean_F_e and max_abs_tau are computed over t >= steady_from."""
    for name, arrays in logs.items():
        entry = summary["controllers"][name]
        w = arrays["t"] >= 0.25
        np.testing.assert_allclose(entry["rms_eta"], np.sqrt(np.mean(arrays["eta"][w] ** 2, 0)))
        np.testing.assert_allclose(entry["rms_e"], np.sqrt(np.mean(arrays["e"][w] ** 2, 0)))
        np.testing.assert_allclose(entry["max_abs_e"], np.abs(arrays["e"][w]).max(0))
        np.testing.assert_allclose(entry["mean_F_e"], arrays["F_e"][w].mean(0))
        np.testing.assert_allclose(entry["max_abs_tau"], np.abs(arrays["tau"][w]).max(0))


def test_run_without_plots_writes_no_figures(run_folder):
    """``--no-plots`` leaves no PNG in the run folder."""
    assert list(run_folder.glob("*.png")) == []


def test_run_folder_loads_back(run_folder, summary, logs):
    """load_run returns the same summary and arrays."""
    back = load_run(run_folder)
    assert back.summary == summary
    np.testing.assert_array_equal(back.logs["tdic"]["eta"], logs["tdic"]["eta"])


def test_run_with_plots_writes_the_figures_in_the_default_folder(tmp_path, monkeypatch, capsys):
    """Without --out and --no-plots, runs/<name>/ holds the figures as PNG files."""
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(PAPER_CONTACT), "--quiet", "--controller", "impedance", *SHORT])
    assert code == 0
    out = tmp_path / "runs" / "paper-contact"
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC, name
    assert [p.name for p in out.iterdir() if p.is_dir()] == ["impedance"]
    assert f"run folder: {Path('runs') / 'paper-contact'}" in capsys.readouterr().out


# ----------------------------------------------------------------------------- check
def test_check_reports_max_omega(check_output):
    """``rtdic check`` prints max Ω of both TDE controllers, satisfied, = 1 − 0.01/λ_max(M_x)."""
    code, out = check_output
    assert code == 0 and out.rstrip().endswith("config OK")
    found = re.findall(
        r"max rho = [0-9.]+ over 60 states: the TDE converges; the paper's condition "
        r"\|\|M_x\^-1 M_bar - I\|\| < 1 satisfied: max Omega = ([0-9.]+) \(Omega >= rho; .*?\) "
        r"\(M_x eigenvalues in \[([0-9.]+), ([0-9.]+)\]\)", out)
    assert len(found) == 2
    omega, _, lam_max = map(float, found[0])
    assert omega == pytest.approx(1.0 - 0.01 / lam_max, abs=1e-4)
    assert 0.99 < omega < 1.0


def test_check_reports_the_table1_gain_mismatch(check_output):
    """Table I's Γ1 = Γ2 = 10 imply K_m = 100, D_m = 20 while the impedance says 60, 35."""
    _, out = check_output
    notes = [line for line in out.splitlines() if line.strip().startswith("NOTE")]
    assert [n.split()[1] for n in notes] == ["proposed:", "tdic:"]
    for note in notes:
        assert "K_m = [100.0, 100.0] (impedance says [60.0, 60.0])" in note
        assert "D_m = [20.0, 20.0] (impedance says [35.0, 35.0])" in note
    implied = re.findall(r"implied K_m = \[100(?:\.0)?, 100(?:\.0)?\], D_m = \[20(?:\.0)?, "
                         r"20(?:\.0)?\]", out)
    assert len(implied) == 2


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["check", str(PAPER_CONTACT), "--set", "plant.dtt=0.001"],
         "plant.dtt: unknown key; did you mean 'dt'? (valid keys: dt, "),
        (["check", str(PAPER_CONTACT), "--set", "controllers.proposed.delay=0.007"],
         "controllers[proposed].delay: delay 0.007 s is not a whole multiple of the period 0.005 s "
         "(nearest: 0.005 s)"),
        (["check", str(PAPER_CONTACT), "--set", "plant.dt=0.01"],
         "controllers[proposed].period: the plant step plant.dt = 0.01 s is larger than the "
         "control period 0.005 s"),
        (["check", str(PAPER_CONTACT), "--set", "impedance.K_m=[60, 60, 60]"],
         "impedance.K_m: must have 2 entries (one per axis), got 3"),
        (["check", str(PAPER_CONTACT), "--set", "duration=ten"],
         "duration: must be a number, got str 'ten'"),
        (["check", str(PAPER_CONTACT), "--set", "controllers.pid.period=0.001"],
         "controllers.pid: no item named 'pid'; items are ['proposed', 'tdic', 'impedance']"),
        (["check", "no_such_file.yaml"], "experiment file not found: no_such_file.yaml"),
        (["run", str(PAPER_CONTACT), "--controller", "nope", "--no-plots", *SHORT],
         "unknown controller(s) ['nope']; the file has ['proposed', 'tdic', 'impedance']"),
    ],
)
def test_errors_exit_2_with_one_message(argv, message, capsys, tmp_path, monkeypatch):
    """An rtdic error prints ``rtdic: error: <message>`` to stderr and exits with 2."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.err.startswith(f"rtdic: error: {message}")
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert "config OK" not in captured.out
    assert not (tmp_path / "runs").exists()


def test_missing_command_is_a_usage_error(capsys):
    """``rtdic`` without a command exits 2 through argparse with a usage line."""
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2
    assert capsys.readouterr().err.startswith("usage: rtdic")


def test_version_and_a_suggestion_for_a_mistyped_command(capsys):
    """``--version`` prints the installed version; ``rn`` suggests ``run`` and exits 2."""
    import importlib.metadata

    import rtdic

    assert rtdic.__version__ == importlib.metadata.version("rtdic")
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"rtdic {rtdic.__version__}"
    assert main(["rn", "configs/paper_contact.yaml"]) == 2
    assert ("unknown command 'rn' (commands: run, check, view, sweep, montecarlo, report, "
            "keys, robots, robot, drive); did you mean 'run'?") in capsys.readouterr().err


def test_run_exits_1_on_divergence_naming_the_joint(tmp_path, capsys):
    """A divergence exits 1 and names the joint, its value and the limit; the flag allows it."""
    cfg = "configs/paper_contact.yaml"
    sets = ["--set", "duration=0.3", "--set", "metrics.steady_from=0.1",
            "--set", "plant.max_velocity=2", "--controller", "tdic", "--quiet", "--no-plots"]
    assert main(["run", cfg, *sets, "--out", str(tmp_path / "a")]) == 1
    captured = capsys.readouterr()
    assert re.search(r"joint speed exceeds the limit \(joint 'joint\d': v = -?\d\.\d+ rad/s, "
                     r"limit 2 rad/s\)", captured.out)
    assert "1 controller(s) diverged: tdic" in captured.err
    assert main(["run", cfg, *sets, "--out", str(tmp_path / "b"), "--allow-divergence"]) == 0



def test_check_fails_when_the_tde_cannot_converge(capsys):
    """M̄_x = 30 exceeds 2 M_x on the path: check names the controllers and exits 1."""
    code = main(["check", "configs/paper_contact.yaml", "--set", "controllers.proposed.m_bar=30",
                 "--set", "controllers.tdic.m_bar=30"])
    out = capsys.readouterr().out
    assert code == 1
    assert "the TDE CANNOT CONVERGE (rho >= 1: lower m_bar below 2 M_x)" in out
    assert out.rstrip().endswith("cannot converge (max rho >= 1): proposed, tdic")


def test_keys_prints_the_reference_and_one_section(capsys):
    """``rtdic keys`` prints docs/config.md's text; ``rtdic keys plant`` one table; a typo hints."""
    from rtdic.experiments.config.reference import render_reference, render_section

    assert main(["keys"]) == 0
    assert capsys.readouterr().out == render_reference()
    assert main(["keys", "controllers[].sta"]) == 0
    assert capsys.readouterr().out == render_section("controllers[].sta")
    assert main(["keys", "plnt"]) == 2
    assert "did you mean 'plant'?" in capsys.readouterr().err


def test_summary_prints_rad_for_rotational_axes():
    """The run summary's per-axis values carry m for positions and rad for orientations."""
    from rtdic.experiments.output.terminal import fmt_units as _fmt_units

    assert _fmt_units([0.001, 0.002, 0.003, 1e-4, 2e-4, 3e-4], 3, "m", "rad") == \
        "[0.001, 0.002, 0.003] m, [0.0001, 0.0002, 0.0003] rad"
    assert _fmt_units([1.0, 2.0], 2, "m/s²", "rad/s²") == "[1, 2] m/s²"


def test_robots_lists_the_example_robots(capsys):
    """``rtdic robots``: each zoo robot with its DOF, task, frame and status; the floating ones."""
    from example_robot_data.robots_loader import ROBOTS

    from rtdic.model.zoo import CANNOT_WORK, ZOO, floating

    assert main(["robots"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {ln.split()[0]: ln for ln in lines[1:] if ln and not ln.startswith(("floating",
                                                                               "task:"))}
    for name, (dof, task, frame) in ZOO.items():
        cells = rows[name].split()
        spec = task if isinstance(task, str) else "[" + ", ".join(task) + "]"
        assert cells[1] == str(dof) and frame in cells and spec in rows[name], rows[name]
        assert rows[name].endswith("holds its pose (tests/model/test_zoo.py)")
    for name, (error, _) in CANNOT_WORK.items():
        assert f"{error.__name__}: " in rows[name]
    n_floating = sum(floating(n) for n in ROBOTS)
    assert any(ln.startswith(f"floating base (rtdic is fixed-base), {n_floating}: ")
               for ln in lines)
    assert set(rows) | {n for n in ROBOTS if floating(n)} == set(ROBOTS)
    assert main(["robots", "so101"]) == 0
    assert "so101  5    5 revolute" in capsys.readouterr().out
    assert main(["robots", "nope"]) == 2
    assert "unknown example robot(s) ['nope']" in capsys.readouterr().err
