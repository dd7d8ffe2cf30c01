"""``rtdic drive`` at 1 kHz against ``rtdic robot --clock realtime``: it tracks as offline does.

Generous bounds (a loaded 2-core machine); the benchmark (``benchmarks/drive_bench.py``) has
the exact figures.
"""

from __future__ import annotations

import numpy as np

from rtdic.experiments import load_experiment, load_run
from rtdic.sim.loop import simulate
from tests.robot_io.conftest import TUNED, run_drive

TEN_S: list[str] = []  # the tuned study as written: 10 s, 1 ms period, metrics from 5 s


def _offline_rms(name: str) -> np.ndarray:
    exp = load_experiment(TUNED, TEN_S)
    log = simulate(exp.plant, exp.controllers[name], exp.trajectory, exp.impedance,
                   exp.duration, exp.q0, exp.v0)
    w = log.arrays["t"] >= exp.steady_from
    d = log.arrays["x"][w] - log.arrays["x_ideal"][w]
    return np.sqrt(np.mean(d**2, axis=0))


def test_realtime_1khz_tracks_as_offline(robot_factory, tmp_path):
    """10 s at 1 kHz: rms(x − x_ideal) within 2× of offline, misses < 5 %, no safety trip."""
    for attempt in range(2):
        robot = robot_factory(TUNED, TEN_S, "--clock", "realtime")
        out = tmp_path / f"d{attempt}"
        done = run_drive(TUNED, robot, out, TEN_S, "--controller", "proposed", timeout=300)
        robot.finish()
        c = load_run(out).summary["controllers"]["proposed"]
        if done.returncode == 0:
            break
        # a trip of the watchdog (3 stale cycles or 3 consecutive misses) is the OS holding a
        # process for 3 ms on this loaded machine: once, a retry; twice, a failure
    assert done.returncode == 0, (done.stderr, c["safety"]["tripped"])
    timing = c["timing"]
    assert timing["clock"] == "realtime" and timing["cycles"] == 10001
    assert timing["miss_rate"] < 0.05, timing
    assert c["driver"]["robot"]["cycles"] == 10001
    offline = _offline_rms("proposed")
    drive = np.asarray(c["rms_x_minus_ideal"], float)
    assert np.all(drive <= 2.0 * offline), (drive, offline, timing, c["driver"])
    assert np.all(drive >= 0.5 * offline), (drive, offline)  # the same study, not a frozen arm
