"""Fixtures of the robot tests: a simulated robot process (``rtdic robot``) and ``rtdic drive``.

Every wait is on a line the programs print (``rtdic robot: ready``, the session's end), with a
timeout; nothing sleeps for a guessed duration.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
#: The paper's tuned contact study (1 ms period, 0.5 ms plant step), shortened.
TUNED = CONFIGS / "paper_contact_tuned.yaml"
SHORT = ["duration=0.4", "metrics.steady_from=0.2"]


def _env() -> dict[str, str]:
    return {**{k: v for k, v in os.environ.items() if not k.startswith("RTDIC_HOLD")},
            "PYTHONUNBUFFERED": "1"}


def sets(overrides: list[str]) -> list[str]:
    """``--set`` arguments."""
    return [a for kv in overrides for a in ("--set", kv)]


@dataclass
class RobotProcess:
    """A running ``rtdic robot`` and what it printed."""

    proc: subprocess.Popen
    port: int
    token: str
    lines: list[str] = field(default_factory=list)
    _reader: threading.Thread | None = None

    @property
    def address(self) -> str:
        """``127.0.0.1:PORT``."""
        return f"127.0.0.1:{self.port}"

    def finish(self, timeout: float = 60) -> str:
        """Wait for the process to exit; all its stderr."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        if self._reader is not None:
            self._reader.join(timeout=10)
        if self.proc.stderr is not None:
            self.proc.stderr.close()
        return "".join(self.lines)


def start_robot(config: Path, overrides: list[str], *extra: str, tmp: Path,
                timeout: float = 240) -> RobotProcess:
    """Start ``rtdic robot`` and wait for its ``ready`` line; its port and token."""
    token_file = tmp / f"token-{len(list(tmp.glob('token-*')))}"
    cmd = [sys.executable, "-m", "rtdic.cli", "robot", str(config), *sets(overrides),
           "--token-file", str(token_file), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=_env())
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line)
            if line.startswith("rtdic robot: ready"):
                ready.set()
        ready.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    if not ready.wait(timeout) or not any(x.startswith("rtdic robot: ready") for x in lines):
        proc.kill()
        pytest.fail("rtdic robot did not get ready:\n" + "".join(lines))
    text = "".join(lines)
    port = int(re.search(r"udp://127\.0\.0\.1:(\d+)", text).group(1))  # type: ignore[union-attr]
    token = re.search(r"token ([0-9a-f]{32})", text).group(1)  # type: ignore[union-attr]
    assert token_file.read_text().strip() == token
    return RobotProcess(proc, port, token, lines, reader)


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


@pytest.fixture
def robot_factory(tmp_path):
    """Start robots for a test; each is killed at the end if still running."""
    started: list[RobotProcess] = []

    def start(config: Path, overrides: list[str], *extra: str) -> RobotProcess:
        r = start_robot(config, overrides, *extra, tmp=tmp_path)
        started.append(r)
        return r

    yield start
    for r in started:
        if r.proc.poll() is None:
            r.proc.kill()
        r.finish(timeout=10)
