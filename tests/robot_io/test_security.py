"""Nobody else drives the robot: loopback by default, a per-run token, one client per session."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from rtdic.errors import RobotIOError
from rtdic.experiments import load_run
from rtdic.robot_io import UdpDriver
from tests.helpers import PAPER_TUNED
from tests.robot_io.helpers import SHORT, child_env, run_drive, sets, start_drive


def test_wrong_token_is_dropped_and_the_right_one_served(robot_factory, tmp_path):
    """A HELLO with a wrong token is dropped and logged; the robot then serves the right one."""
    robot = robot_factory(PAPER_TUNED, SHORT)
    bad = type(robot)(robot.proc, robot.port, "0" * 32, robot.lines)
    done = run_drive(PAPER_TUNED, bad, tmp_path / "bad", SHORT, "--controller", "tdic",
                     "--connect-timeout", "1")
    assert done.returncode == 2
    assert "did not answer the handshake within 1 s" in done.stderr
    ok = run_drive(PAPER_TUNED, robot, tmp_path / "ok", SHORT, "--controller", "tdic")
    text = robot.finish()
    assert ok.returncode == 0, ok.stderr
    assert "wrong token" in text
    robot_counts = load_run(tmp_path / "ok").summary["controllers"]["tdic"]["driver"]["robot"]
    assert robot_counts["dropped_token"] >= 1


#: A realtime session long enough to outlast the second client's handshake (1 s) whatever the
#: load; its watchdogs relaxed, since this test is about who is served, not about deadlines.
HELD = ["duration=10.0", "metrics.steady_from=1.0", "safety.stale_periods=1000",
        "safety.max_misses=1000"]


def test_a_second_drive_is_refused_while_one_runs(robot_factory, tmp_path):
    """A second client with the right token mid-session is never served; the first finishes."""
    # realtime, so that the first session lasts its 10 s of wall time: in lockstep it ended
    # (8 s simulated in < 1 s) before the second client's HELLO on a fast machine
    robot = robot_factory(PAPER_TUNED, HELD, "--clock", "realtime")
    first, err = start_drive(PAPER_TUNED, robot, tmp_path / "one", HELD, "--controller", "tdic")
    second = run_drive(PAPER_TUNED, robot, tmp_path / "two", HELD, "--controller", "tdic",
                       "--connect-timeout", "1")
    assert first.poll() is None, ("the first session ended before the second client was "
                                  "refused: the test did not test", "".join(err))
    # a stray datagram from yet another socket, mid-session
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b"RTDC" + bytes(40), ("127.0.0.1", robot.port))
    out, _ = first.communicate(timeout=120)
    robot.finish()
    assert second.returncode == 2 and "did not answer the handshake" in second.stderr
    assert first.returncode == 0, "".join(err) + out
    counts = load_run(tmp_path / "one").summary["controllers"]["tdic"]["driver"]["robot"]
    assert counts["dropped_source"] >= 2  # the second client's HELLOs and the stray datagram


def test_robot_refuses_a_non_loopback_address_without_allow_remote(tmp_path):
    """``rtdic robot --host 0.0.0.0`` is refused unless --allow-remote (then warned)."""
    done = subprocess.run([sys.executable, "-m", "rtdic.cli", "robot", str(PAPER_TUNED),
                           *sets(SHORT), "--host", "0.0.0.0"], capture_output=True, text=True,
                          timeout=120, env=child_env())
    assert done.returncode == 2
    assert "not the loopback" in done.stderr and "--allow-remote" in done.stderr


def test_driver_refuses_a_remote_robot_and_a_bad_token():
    """The UDP driver: a non-loopback address needs allow_remote; a token is 32 hex digits."""
    with pytest.raises(RobotIOError, match="not the loopback"):
        UdpDriver("192.0.2.1", 5000, "0" * 32)
    with pytest.raises(RobotIOError, match="32 lower-case hex digits"):
        UdpDriver("127.0.0.1", 5000, "secret")
