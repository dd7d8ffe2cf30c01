"""The files a study point reads, and their contents' digests (what its key must cover).

A point is its experiment file with overrides; what it computes also depends on every file
that file names: the robot's URDF (``robot.urdf``, or the example robot's URDF in
example-robot-data). Meshes are not read by a point (no viewer; the MuJoCo engine strips
them), so they are not inputs. Editing any input changes the point's key
(:meth:`rtdic.experiments.studies.study.Point.key`), and a rerun says which inputs changed.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rtdic.errors import RtdicError
from rtdic.experiments.config.document import read_experiment_file, resolve_path
from rtdic.experiments.experiment import load_experiment


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes (hex), or ``"missing"`` for one that cannot be read."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return "missing"
    return h.hexdigest()


class InputFiles:
    """The input files of the points of one experiment file, by their overrides.

    Points whose robot section is the same (after overrides) share the files, found once.

    Args:
        config: the experiment file.
    """

    def __init__(self, config: str | os.PathLike[str]):
        self.config = Path(config).resolve()
        self._robots: dict[str, list[Path]] = {}
        self._digests: dict[Path, str] = {}

    def __call__(self, overrides: Sequence[str]) -> dict[str, str]:
        """``{path: sha256}`` of the files a point with ``overrides`` reads (the file first)."""
        files = [self.config, *self._robot_files(overrides)]
        out = {}
        for f in files:
            if f not in self._digests:
                self._digests[f] = file_digest(f)
            out[str(f)] = self._digests[f]
        return out

    def _robot_files(self, overrides: Sequence[str]) -> list[Path]:
        try:
            ef = read_experiment_file(self.config, overrides)
        except RtdicError:
            return []  # the point fails to load; its error is its result
        robot: Any = ef.doc.get("robot")
        sig = json.dumps(robot, sort_keys=True, default=str)
        if sig in self._robots:
            return self._robots[sig]
        files: list[Path] = []
        try:
            if isinstance(robot, dict) and isinstance(robot.get("urdf"), str):
                files = [resolve_path(robot["urdf"], ef.base, "robot.urdf")]
            elif isinstance(robot, dict) and robot.get("example") is not None:
                src = load_experiment(self.config, overrides).robot.source
                files = [Path(src.path).resolve()] if src is not None and src.path else []
        except RtdicError:
            files = []
        self._robots[sig] = files
        return files
