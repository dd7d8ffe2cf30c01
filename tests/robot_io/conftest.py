"""Fixtures of the robot tests: simulated robot processes (``rtdic robot``).

Every wait is on a line the program prints (``rtdic robot: ready``), with a timeout; nothing
sleeps for a guessed duration. ``rtdic drive`` and the shared names are in ``helpers.py``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rtdic.errors import RobotIOError
from rtdic.robot_io.process import RobotProcess, start_robot
from tests.robot_io.helpers import child_env


@pytest.fixture
def robot_factory(tmp_path):
    """Start robots for a test (each writes its token file); killed at the end if running."""
    started: list[RobotProcess] = []

    def start(config: Path, overrides: list[str], *extra: str) -> RobotProcess:
        token_file = tmp_path / f"token-{len(started)}"
        try:
            r = start_robot(config, overrides, "--token-file", str(token_file), *extra,
                            env=child_env())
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
