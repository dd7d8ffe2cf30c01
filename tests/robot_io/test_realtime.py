"""``rtdic drive`` at 1 kHz against ``rtdic robot --clock realtime``: it tracks as offline does.

Generous bounds (a loaded 2-core machine); the benchmark (``benchmarks/drive_bench.py``) has
the exact figures.
"""

from __future__ import annotations

import resource
import time

import numpy as np
import pytest

from rtdic.experiments import load_experiment, load_run
from rtdic.robot_io.timing import cpu_busy_ms
from rtdic.sim.loop import simulate
from tests.helpers import PAPER_TUNED
from tests.robot_io.helpers import run_drive

TEN_S: list[str] = []  # the tuned study as written: 10 s, 1 ms period, metrics from 5 s


def _offline_rms(name: str) -> np.ndarray:
    exp = load_experiment(PAPER_TUNED, TEN_S)
    log = simulate(exp.plant, exp.controllers[name], exp.trajectory, exp.impedance,
                   exp.duration, exp.q0, exp.v0)
    w = log.arrays["t"] >= exp.steady_from
    d = log.arrays["x"][w] - log.arrays["x_ideal"][w]
    return np.sqrt(np.mean(d**2, axis=0))


def _own_cpu_ms() -> float:
    """CPU time of this process and of its waited-for children (the robot, the drive) [ms]."""
    t = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        r = resource.getrusage(who)
        t += (r.ru_utime + r.ru_stime) * 1e3
    return t


#: Another process's CPU time during an attempt, as a fraction of its wall time, above which
#: the machine counts as loaded: an idle machine measured 0.1 % here over 10 s (kernel
#: threads, 10 ms ticks); one other busy process on this 2-core machine, ~100 %.
LOADED = 0.10


def test_realtime_1khz_tracks_as_offline(robot_factory, tmp_path):
    """10 s at 1 kHz: rms(x − x_ideal) within 2× of offline, misses < 5 %, no safety trip.

    Two causes outside the program trip the 3-period watchdog as they would on a robot, and
    neither can be prevented from inside: this machine is a virtual one, whose hypervisor at
    times takes its CPUs away for tens of milliseconds (``steal`` in ``/proc/stat``; seen
    here: 0 to 580 ms in a 10 s run), and another process may keep a core busy (the suite
    must pass with one core loaded) while the drive and the robot each need one. Each attempt
    measures both; one with neither must pass; a failed attempt with either is retried (up to
    three attempts), and if every attempt had one the test is skipped with the figures.
    """
    offline = _offline_rms("proposed")
    tried = []
    for attempt in range(3):
        busy0, own0, wall0 = cpu_busy_ms(), _own_cpu_ms(), time.monotonic()
        robot = robot_factory(PAPER_TUNED, TEN_S, "--clock", "realtime")
        out = tmp_path / f"d{attempt}"
        done = run_drive(PAPER_TUNED, robot, out, TEN_S, "--controller", "proposed", timeout=300)
        robot.finish()
        busy1, own1, wall = cpu_busy_ms(), _own_cpu_ms(), time.monotonic() - wall0
        others = (None if busy0 is None or busy1 is None
                  else max(0.0, (busy1 - busy0) - (own1 - own0)) / (1e3 * wall))
        c = load_run(out).summary["controllers"]["proposed"]
        timing, drive = c["timing"], np.asarray(c["rms_x_minus_ideal"], float)
        ok = (done.returncode == 0 and timing["miss_rate"] < 0.05
              and bool(np.all(drive <= 2.0 * offline)))
        steal = timing.get("steal_ms")
        outside = bool(steal) or (others is not None and others > LOADED)
        tried.append({"returncode": done.returncode, "steal_ms": steal,
                      "others_cpu_fraction": others, "misses": timing.get("misses"),
                      "rms": drive.tolist(), "tripped": c["safety"]["tripped"]})
        if ok or not outside:  # a pass, or a failure that nothing outside explains
            break
    if not ok and outside:
        pytest.skip("the hypervisor (steal) or another process (load) took CPU time in each "
                    f"failed attempt: {tried}")
    assert ok, ("an attempt with neither steal nor another process's load failed", tried,
                timing, c["driver"], offline.tolist(), done.stderr[-2000:])
    assert timing["clock"] == "realtime" and timing["cycles"] == 10001
    assert c["driver"]["robot"]["cycles"] == 10001
    assert np.all(drive >= 0.5 * offline), (drive, offline)  # the same study, not a frozen arm
