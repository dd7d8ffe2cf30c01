"""Fixtures of the robot tests: a simulated robot process (``rtdic robot``) and ``rtdic drive``.

Every wait is on a line the programs print (``rtdic robot: ready``, ``rtdic drive: driving``),
with a timeout; nothing sleeps for a guessed duration.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from rtdic.errors import RobotIOError
from rtdic.robot_io.process import RobotProcess, read_until, set_args, start_robot

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
#: The paper's tuned contact study (1 ms period, 0.5 ms plant step), shortened.
TUNED = CONFIGS / "paper_contact_tuned.yaml"
SHORT = ["duration=0.4", "metrics.steady_from=0.2"]
sets = set_args


def _env() -> dict[str, str]:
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
                          capture_output=True, text=True, timeout=timeout, env=_env())


def start_drive(config: Path, robot: RobotProcess, out: Path, overrides: list[str],
                *extra: str) -> tuple[subprocess.Popen, list[str]]:
    """Start ``rtdic drive`` and wait until its loop runs (its ``driving`` line)."""
    proc = subprocess.Popen(drive_command(config, robot, out, overrides, *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env())
    lines: list[str] = []
    driving: threading.Event = read_until(proc, "rtdic drive: driving", lines)
    if not driving.wait(120):
        proc.kill()
        pytest.fail("rtdic drive did not start its loop:\n" + "".join(lines))
    return proc, lines


@pytest.fixture
def robot_factory(tmp_path):
    """Start robots for a test (each writes its token file); killed at the end if running."""
    started: list[RobotProcess] = []

    def start(config: Path, overrides: list[str], *extra: str) -> RobotProcess:
        token_file = tmp_path / f"token-{len(started)}"
        try:
            r = start_robot(config, overrides, "--token-file", str(token_file), *extra,
                            env=_env())
        except RobotIOError as e:
            pytest.fail(str(e))
        assert token_file.read_text().strip() == r.token
        started.append(r)
        return r

    yield start
    for r in started:
        if r.proc.poll() is None:
            r.proc.kill()
        r.finish(timeout=10)
