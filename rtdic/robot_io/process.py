"""Start ``rtdic robot`` as a process and wait for it to be ready (tests, benchmarks, notebooks).

The robot prints ``rtdic robot: ready`` once it listens; :func:`start_robot` waits for that
line (never a sleep), with a timeout, and reads the port and the token from what it printed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

from rtdic.errors import RobotIOError


@dataclass
class RobotProcess:
    """A running ``rtdic robot``: its process, port, token and what it printed on stderr."""

    proc: subprocess.Popen
    port: int
    token: str
    lines: list[str] = field(default_factory=list)
    reader: threading.Thread | None = None

    @property
    def address(self) -> str:
        """``127.0.0.1:PORT``."""
        return f"127.0.0.1:{self.port}"

    def finish(self, timeout: float = 60) -> str:
        """Wait for the process to end (kill it after ``timeout`` s); all it printed."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        if self.reader is not None:
            self.reader.join(timeout=10)
        if self.proc.stderr is not None:
            self.proc.stderr.close()
        return "".join(self.lines)


def set_args(overrides: Sequence[str]) -> list[str]:
    """``--set KEY=VALUE`` arguments for ``overrides``."""
    return [a for kv in overrides for a in ("--set", kv)]


def start_robot(config: str | os.PathLike[str], overrides: Sequence[str] = (),
                *extra: str, timeout: float = 240,
                env: dict[str, str] | None = None) -> RobotProcess:
    """``python -m rtdic robot CONFIG --set ... EXTRA``, returned once it is ready.

    Raises:
        RobotIOError: it exited or did not print ``ready`` within ``timeout`` seconds (with
            what it printed).
    """
    cmd = [sys.executable, "-m", "rtdic", "robot", str(config), *set_args(list(overrides)),
           *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env=env)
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
    text = ""
    if ready.wait(timeout):
        text = "".join(lines)
    port = re.search(r"udp://[^:\s]+:(\d+)", text)
    token = re.search(r"token ([0-9a-f]{32})", text)
    if "rtdic robot: ready" not in text or port is None or token is None:
        proc.kill()
        proc.wait(timeout=10)
        raise RobotIOError("rtdic robot did not get ready:\n" + "".join(lines)[-2000:])
    return RobotProcess(proc, int(port.group(1)), token.group(1), lines, reader)


def read_until(proc: subprocess.Popen, marker: str, lines: list[str]) -> threading.Event:
    """A thread that appends ``proc``'s stderr lines to ``lines``; the event of ``marker``."""
    seen = threading.Event()

    def read() -> None:
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line)
            if marker in line:
                seen.set()

    threading.Thread(target=read, daemon=True).start()
    return seen


__all__ = ["RobotProcess", "read_until", "set_args", "start_robot"]
