"""Faults between ``rtdic drive`` and the robot: each ends in a safe stop or is dropped, counted.

Every case saves the run folder with the reason; nothing hangs (every wait has a timeout).
Real-time cases run on a loaded 2-core machine: where the OS can delay a process for three
periods (and so trip the watchdog before the fault), the test retries once and says why.
"""

from __future__ import annotations

import signal

import numpy as np
import pytest

from rtdic.experiments import load_experiment, load_run
from rtdic.sim.loop import simulate
from tests.helpers import PAPER_TUNED
from tests.robot_io.helpers import SHORT, run_drive, start_drive

LONG = ["duration=3.0", "metrics.steady_from=1.0"]
T = 0.001  # the tuned study's period [s]


def _summary(out):
    run = load_run(out)
    (name,) = run.logs
    return run, run.summary["controllers"][name]


def _realtime_fault(robot_factory, tmp_path, fault: str, tries: int = 2):
    """Drive the tuned study against a realtime robot that injects ``fault``; the summary."""
    for attempt in range(tries):
        out = tmp_path / f"drive{attempt}"
        robot = robot_factory(PAPER_TUNED, LONG, "--clock", "realtime", "--fault", fault)
        done = run_drive(PAPER_TUNED, robot, out, LONG, "--controller", "tdic")
        robot.finish()
        run, c = _summary(out)
        t_fault = float(fault.split("@")[1])
        if c["safety"]["tripped"] and c["safety"]["tripped"]["t"] >= t_fault:
            return done, run, c
        # the OS held a process for three periods before the fault: a scheduling delay of
        # this loaded machine, not the fault under test
    pytest.fail(f"tripped before the fault in {tries} tries: {c['safety']['tripped']}")


def test_robot_killed_midrun_the_watchdog_stops_within_three_periods(robot_factory, tmp_path):
    """SIGKILL of the robot: stale after 3 periods, safe stop, folder saved with the reason."""
    done, run, c = _realtime_fault(robot_factory, tmp_path, "die@0.3")
    assert done.returncode == 3, done.stderr
    trip = c["safety"]["tripped"]
    assert trip["reason"].startswith("stale state: no new state for 3 cycle(s)"), trip
    log = run.logs["tdic"]
    fresh = log["fresh"] == 1
    # the robot died sending its cycle at 0.3 s: the last state it sent is stamped 0.299 s
    assert log["stamp"][fresh].max() == pytest.approx(0.3 - T, abs=1e-9)
    last_fresh = log["t"][fresh].max()  # on the drive's own grid
    assert trip["t"] == pytest.approx(last_fresh + 3 * T, abs=1e-9)  # three stale cycles
    assert "safety stop" in c["reason"] and "stale state" in c["reason"]


def test_stale_sequence_trips_the_watchdog(robot_factory, tmp_path):
    """A robot whose sequence stops advancing: dropped as stale, the watchdog trips."""
    done, run, c = _realtime_fault(robot_factory, tmp_path, "stale@0.2")
    assert done.returncode == 3, done.stderr
    assert c["safety"]["tripped"]["reason"].startswith("stale state")
    assert c["driver"]["client"]["dropped_stale"] >= 3


def test_nan_state_trips_and_holds(robot_factory, tmp_path):
    """A NaN in the state: trip at that sample, safe stop (zero torque: no trustworthy state)."""
    robot = robot_factory(PAPER_TUNED, SHORT, "--fault", "nan@0.1")
    done = run_drive(PAPER_TUNED, robot, tmp_path / "d", SHORT, "--controller", "tdic")
    robot.finish()
    assert done.returncode == 3, done.stderr
    run, c = _summary(tmp_path / "d")
    trip = c["safety"]["tripped"]
    assert trip["reason"] == "non-finite state" and trip["t"] == pytest.approx(0.1)
    assert np.all(np.isfinite(run.logs["tdic"]["tau"]))  # never a NaN command
    assert "SAFETY STOP" in done.stdout


@pytest.mark.parametrize("fault", ["reorder@0.1", "garbage@0.1"])
def test_out_of_order_and_garbage_are_dropped_and_counted(robot_factory, tmp_path, fault):
    """An old state again, or garbage bytes: dropped, counted, the run goes on to the end."""
    robot = robot_factory(PAPER_TUNED, SHORT, "--fault", fault)
    done = run_drive(PAPER_TUNED, robot, tmp_path / "d", SHORT, "--controller", "tdic")
    robot.finish()
    assert done.returncode == 0, done.stderr
    run, c = _summary(tmp_path / "d")
    client = c["driver"]["client"]
    if fault.startswith("reorder"):
        assert client["dropped_stale"] == 1
    else:
        assert client["dropped_garbage"] == 2  # random bytes, then a short "RTDC..." datagram
    assert c["safety"]["tripped"] is None and len(run.logs["tdic"]["t"]) == 401


def test_joint_approaching_its_limit_trips_the_position_limit(robot_factory, tmp_path):
    """A joint reaching limit − margin: position-limit trip naming it, then the hold stop."""
    exp = load_experiment(PAPER_TUNED, SHORT)
    q = simulate(exp.plant, exp.controllers["tdic"], exp.trajectory, exp.impedance,
                 exp.duration, exp.q0, exp.v0).arrays["q"]
    j = int(np.argmax(np.abs(q - q[0]).max(axis=0)))  # the joint that moves most
    limit = 6.2832  # the two-link URDF's ± limit
    reached = q[0, j] + 0.5 * (q[:, j] - q[0, j])[np.argmax(np.abs(q[:, j] - q[0, j]))]
    margin = [float(limit - abs(reached)) if i == j else 0.05 for i in range(2)]
    sets = [*SHORT, f"safety.position_margin={margin}"]
    robot = robot_factory(PAPER_TUNED, sets)
    done = run_drive(PAPER_TUNED, robot, tmp_path / "d", sets, "--controller", "tdic")
    robot.finish()
    assert done.returncode == 3, done.stderr
    _, c = _summary(tmp_path / "d")
    trip = c["safety"]["tripped"]
    assert trip["reason"] == f"joint position limit (joint{j + 1})" and trip["values"]["joint"] == j
    assert abs(trip["values"]["q"]) >= abs(reached) - 1e-12


def test_torque_rate_limit_holds_in_the_log(robot_factory, tmp_path):
    """A rate limit below what the law asks: every logged |Δτ|/T ≤ the limit."""
    rate = 20.0  # [N·m/s]: 0.02 N·m per 1 ms sample, far below the law's steps
    sets = [*SHORT, f"safety.torque_rate={rate}"]
    robot = robot_factory(PAPER_TUNED, sets)
    done = run_drive(PAPER_TUNED, robot, tmp_path / "d", sets, "--controller", "tdic")
    robot.finish()
    run, c = _summary(tmp_path / "d")
    log = run.logs["tdic"]
    dtau = np.abs(np.diff(log["tau"], axis=0)) / T
    # τ_k = τ_{k-1} + clip(Δ): one rounding of |τ| per sample, |τ| of a few N·m
    assert dtau.max() <= rate * (1 + 1e-9) + 4 * np.finfo(float).eps * np.abs(log["tau"]).max() / T
    assert c["safety"]["rate_limited_samples"] > 100
    assert np.abs(log["tau_law"] - log["tau"]).max() > 0.1  # the law did ask for more
    assert done.returncode in (0, 3), done.stderr  # may trip: the law cannot act


def test_ctrl_c_during_drive_stops_safely_saves_and_exits_130(robot_factory, tmp_path):
    """SIGINT in the loop: the safe stop runs for its duration, the folder is saved, exit 130."""
    robot = robot_factory(PAPER_TUNED, LONG, "--clock", "realtime")
    out = tmp_path / "d"
    proc, err = start_drive(PAPER_TUNED, robot, out, LONG, "--controller", "tdic")
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=60)
    robot.finish()
    assert proc.returncode == 130, "".join(err) + stdout
    run, c = _summary(out)
    trip = c["safety"]["tripped"]
    assert trip["reason"] == "interrupted (Ctrl-C or SIGTERM)"
    assert c["interrupted"] and c["stopped"]
    t = run.logs["tdic"]["t"]
    assert t[-1] - trip["t"] == pytest.approx(0.5 - T, abs=1.5 * T)  # stop_duration, then end
