"""What the robot tests share: ``rtdic drive`` against a simulated robot process.

Every wait is on a line the programs print (``rtdic drive: driving``), with a timeout; nothing
sleeps for a guessed duration. The fixture that starts robots (``robot_factory``) is in
``conftest.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from rtdic.robot_io.process import RobotProcess, read_until, set_args

SHORT = ["duration=0.4", "metrics.steady_from=0.2"]
"""Overrides that shorten a study to 0.4 s (metrics from 0.2 s)."""
sets = set_args


def child_env() -> dict[str, str]:
    """The environment of a child program: ours, unbuffered, without ``RTDIC_HOLD*`` variables."""
    return {**{k: v for k, v in os.environ.items() if not k.startswith("RTDIC_HOLD")},
            "PYTHONUNBUFFERED": "1"}


def drive_command(config: Path, robot: RobotProcess, out: Path, overrides: list[str],
                  *extra: str) -> list[str]:
    """The ``rtdic drive`` command line against ``robot``."""
    return [sys.executable, "-m", "rtdic.cli", "drive", str(config), *sets(overrides),
            "--robot", robot.address, "--token", robot.token, "--out", str(out), "--no-plots",
            *extra]


def run_drive(config: Path, robot: RobotProcess, out: Path, overrides: list[str],
              *extra: str, timeout: float = 240) -> subprocess.CompletedProcess:
    """Run ``rtdic drive`` to its end."""
    return subprocess.run(drive_command(config, robot, out, overrides, *extra),
                          capture_output=True, text=True, timeout=timeout, env=child_env())


def start_drive(config: Path, robot: RobotProcess, out: Path, overrides: list[str],
                *extra: str) -> tuple[subprocess.Popen, list[str]]:
    """Start ``rtdic drive`` and wait until its loop runs (its ``driving`` line)."""
    proc = subprocess.Popen(drive_command(config, robot, out, overrides, *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=child_env())
    lines: list[str] = []
    driving: threading.Event = read_until(proc, "rtdic drive: driving", lines)
    if not driving.wait(120):
        proc.kill()
        pytest.fail("rtdic drive did not start its loop:\n" + "".join(lines))
    return proc, lines
