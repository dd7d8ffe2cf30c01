"""``rtdic drive`` at 1 kHz against ``rtdic robot --clock realtime``: it tracks as offline does.

Generous bounds (a loaded 2-core machine); the benchmark (``benchmarks/drive_bench.py``) has
the exact figures.
"""

from __future__ import annotations

import numpy as np
import pytest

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
    """10 s at 1 kHz: rms(x − x_ideal) within 2× of offline, misses < 5 %, no safety trip.

    This machine is a virtual one: the hypervisor at times takes its CPUs away for tens of
    milliseconds (``steal`` in ``/proc/stat``; seen here: 0 to 580 ms in a 10 s run), which no
    setting inside it can prevent and which trips the 3-period watchdog as it would on a
    robot. An attempt with no steal must pass; one with steal that fails is retried (up to
    three attempts), and if every attempt had steal the test is skipped with the figures.
    """
    offline = _offline_rms("proposed")
    tried = []
    for attempt in range(3):
        robot = robot_factory(TUNED, TEN_S, "--clock", "realtime")
        out = tmp_path / f"d{attempt}"
        done = run_drive(TUNED, robot, out, TEN_S, "--controller", "proposed", timeout=300)
        robot.finish()
        c = load_run(out).summary["controllers"]["proposed"]
        timing, drive = c["timing"], np.asarray(c["rms_x_minus_ideal"], float)
        ok = (done.returncode == 0 and timing["miss_rate"] < 0.05
              and bool(np.all(drive <= 2.0 * offline)))
        steal = timing.get("steal_ms")
        tried.append({"returncode": done.returncode, "steal_ms": steal,
                      "misses": timing.get("misses"), "rms": drive.tolist(),
                      "tripped": c["safety"]["tripped"]})
        if ok or not steal:  # a pass, or a failure the host does not explain
            break
    if not ok and steal:
        pytest.skip(f"the hypervisor took CPU time in each of 3 failed attempts: {tried}")
    assert ok, ("an attempt with no steal by the host failed", tried, timing, c["driver"],
                offline.tolist(), done.stderr[-2000:])
    assert timing["clock"] == "realtime" and timing["cycles"] == 10001
    assert c["driver"]["robot"]["cycles"] == 10001
    assert np.all(drive >= 0.5 * offline), (drive, offline)  # the same study, not a frozen arm
